"""The set core's newer operations and fixes (issue 20): rows of rounding noise, Minkowski sums,
bounding boxes, the empty and the whole space, projection of a point, general affine images,
bounded memory, the JSON round trip.

Independent references: scipy's linprog (tests/lpcheck.py), brute-force vertex enumeration,
closed forms (boxes), scipy's SLSQP-free QP check by the KKT conditions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from icmpc import DimensionError, EmptySetError, IcmpcError, Polytope, UnboundedSetError
from tests.lpcheck import lp_max, min_slack

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ---------------------------------------------------------------- far rows, rows of noise
BOX = ([-1.0, -2.0], [3.0, 1.0])


def _box_with_rows(rows: list[list[float]], offs: list[float]) -> Polytope:
    B = Polytope.from_box(*BOX)
    return Polytope(np.vstack([B.F, np.array(rows)]), np.concatenate([B.g, offs]))


@pytest.mark.parametrize(
    ("row", "off"),
    [([1.7e-15, 0.0], 1.0), ([1.7e-15, 2e-16], 3.0), ([1.0, 0.0], 1e14), ([0.0, 1.0], 1e250)],
)
def test_a_far_row_does_not_flatten_the_set(row, off):
    """A row of rounding noise with a positive offset, [1.7e-15, 0] <= 1, is the halfspace
    x_1 <= 5.9e14: redundant. It set the LP frame's scale, the box's Chebyshev ball came out
    with radius 0, and the box was taken as flat (volume 0, no vertices of its own)."""
    P = _box_with_rows([row], [off])
    B = Polytope.from_box(*BOX)
    assert P.is_full_dimensional
    M = P.minimal()
    assert M.n_constraints == 4
    assert M.volume == pytest.approx(12.0, rel=1e-12)
    assert P.equals(B) and B.equals(P)
    for d in np.random.default_rng(0).normal(size=(8, 2)):
        assert P.support(d) == pytest.approx(lp_max(d, B.F, B.g), abs=1e-9)


@pytest.mark.parametrize("off", [-0.5, -1e-3, -1e3])
def test_a_far_row_with_negative_offset_empties_the_set(off):
    P = _box_with_rows([[1.7e-15, -3e-16]], [off])
    assert P.is_empty
    assert P.minimal().is_empty
    assert not np.any(P.contains(np.array([[0.0, 0.0], [1.0, -1.0]])))


@SETTINGS
@given(
    scale=st.sampled_from([1e-200, 1e-6, 1.0, 1e8, 1e200]),
    noise=st.lists(st.floats(-1e-13, 1e-13), min_size=3, max_size=3).filter(
        lambda v: max(map(abs, v)) > 1e-20
    ),
    off=st.floats(1e-3, 2.0),
)
def test_far_rows_at_any_scale(scale, noise, off):
    """The same rows scaled together by any factor: the 3-D unit box and a noise row of
    positive offset (a far halfspace) are the unit box."""
    B = Polytope.from_box(-np.ones(3), np.ones(3))
    F = np.vstack([B.F, np.array(noise)]) * scale
    g = np.concatenate([B.g, [off]]) * scale
    P = Polytope(F, g)
    assert P.minimal().n_constraints == 6
    assert P.volume == pytest.approx(8.0, rel=1e-9)


def _noisy_box() -> tuple[Polytope, Polytope]:
    B = Polytope.from_box([-1.0, -2.0, -1.0], [1.0, 2.0, 1.0])
    F = B.F.copy()
    F[np.abs(F[:, 2]) > 0.5, 0] = 1.7e-15  # the e3 facets, with noise in e1
    F[np.abs(F[:, 2]) > 0.5, 1] = -4e-16
    return B, Polytope(F, B.g)


@pytest.mark.parametrize("value", [0.0, 0.3, 1.0, -1.0])
def test_slice_drops_rows_of_rounding_noise(value):
    """The e3 facets leave rows [1.7e-15, -4e-16] <= 1 -/+ value in the e1-e2 slice; on the
    facet (value = +-1) the offset is 0 and, normalized, the row would cut the slice along a
    random direction through the origin."""
    _, P = _noisy_box()
    S = P.slice(2, value)
    R = Polytope.from_box([-1.0, -2.0], [1.0, 2.0])
    assert S.n_constraints == 4
    assert S.equals(R, tol=1e-12)
    assert S.volume == pytest.approx(8.0, rel=1e-12)


@pytest.mark.parametrize("value", [1.5, -1.0 - 1e-6])
def test_slice_beyond_the_set_is_empty(value):
    _, P = _noisy_box()
    assert P.slice(2, value).is_empty
    assert P.slice([2], [value]).minimal().is_empty


def test_slice_of_a_rotated_set_against_linprog():
    """A generic slice: the support of the section, {(x0, x2) : x in P, x1 = 0.2}, against
    scipy's linprog on P with x1 fixed (an equality row pair)."""
    rng = np.random.default_rng(3)
    P = Polytope.from_vertices(rng.normal(size=(40, 3)))
    S = P.slice(1, 0.2)
    Fe = np.vstack([P.F, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]])
    ge = np.concatenate([P.g, [0.2, -0.2]])
    for d in rng.normal(size=(12, 2)):
        assert S.support(d) == pytest.approx(lp_max(np.array([d[0], 0.0, d[1]]), Fe, ge), abs=1e-9)


@pytest.mark.parametrize(
    ("fixed", "value", "match"),
    [([0, 1, 2], [0, 0, 0], "at most 2"), ([3], [0.0], "indices"), ([0], [0.0, 1.0], "one entry")],
)
def test_slice_bad_input(fixed, value, match):
    _, P = _noisy_box()
    with pytest.raises(DimensionError, match=match):
        P.slice(fixed, value)


# ---------------------------------------------------------------- the empty set, the whole space
@pytest.mark.parametrize("n", [1, 2, 4])
def test_empty_and_whole_through_the_api(n):
    E, W = Polytope.empty(n), Polytope.whole(n)
    B = Polytope.from_box(-np.ones(n), 2 * np.ones(n))
    pts = np.random.default_rng(n).normal(size=(5, n)) * 1e6
    assert E.is_empty and not W.is_empty
    assert W.is_whole and not E.is_whole and not B.is_whole
    assert not W.is_bounded and W.is_full_dimensional and E.is_bounded
    assert np.all(W.contains(pts)) and not np.any(E.contains(pts))
    assert E.minimal().is_empty and W.minimal().is_whole
    assert W.intersect(B).equals(B) and B.intersect(W).minimal().n_constraints == 2 * n
    assert E.intersect(B).is_empty and B.intersect(E).minimal().is_empty
    assert B.contains_set(E) and W.contains_set(B) and W.contains_set(W)
    assert not B.contains_set(W) and not E.contains_set(B)
    assert W.equals(Polytope.whole(n)) and E.equals(Polytope.empty(n)) and not W.equals(B)
    d = np.eye(n)[0]
    assert W.support(d) == np.inf and W.support(0 * d) == 0.0
    with pytest.raises(EmptySetError):
        E.support(d)
    assert E.slice(0, 0.0).is_empty if n > 1 else True
    assert W.slice(0, 3.0).is_whole if n > 1 else True


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2", True])
def test_empty_and_whole_need_a_positive_dimension(bad):
    with pytest.raises(DimensionError):
        Polytope.empty(bad)
    with pytest.raises(DimensionError):
        Polytope.whole(bad)


# ---------------------------------------------------------------- bounded memory
def _sphere_hull(k: int, seed: int = 0) -> Polytope:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(k, 3))
    return Polytope.from_vertices(X / np.linalg.norm(X, axis=1)[:, None])


def test_equals_on_ten_thousand_vertices_within_a_small_bound():
    """A polygon of 10^4 vertices (and 10^4 edges) on a circle against its rebuilt H-form:
    unblocked, each containment forms a 10^4 x 10^4 array (0.8 GB, twice with the max's
    temporary); with a 16 MiB bound the numpy allocations of the call stay within about that
    (tracemalloc traces numpy's buffers)."""
    import tracemalloc

    from icmpc.polytope import memory_limit

    t = np.linspace(0.0, 2 * np.pi, 10_000, endpoint=False)
    P = Polytope.from_vertices(np.column_stack([np.cos(t), np.sin(t)]))
    Q = Polytope(P.F, P.g)
    Q.vertices  # noqa: B018  (the vertices of the rebuilt form: outside the measured call)
    assert P.vertices.shape[0] == 10_000 and Q.vertices.shape[0] == 10_000
    bound = 16 * 2**20
    tracemalloc.start()
    try:
        with memory_limit(bound):
            same = P.equals(Q)
            grown = P.equals(Q.scale(1.0 + 1e-4))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert same and not grown
    # blocks of <= bound, plus the support values, rows and vertices (a few MB)
    assert peak <= bound + 8 * 2**20, peak


@SETTINGS
@given(
    k=st.integers(1, 60),
    nv=st.integers(1, 90),
    limit=st.sampled_from([1024, 3000, 10_000, 1 << 30]),
    seed=st.integers(0, 1000),
)
def test_blocked_support_is_the_dense_one(k, nv, limit, seed):
    from icmpc.polytope import _all_within, _max_products

    rng = np.random.default_rng(seed)
    D, V = rng.normal(size=(k, 3)), rng.normal(size=(nv, 3))
    # the same maxima (a block may round a product in its last bit differently)
    np.testing.assert_allclose(
        _max_products(D, V, limit), np.max(D @ V.T, axis=1), rtol=1e-14, atol=1e-14
    )
    b = np.max(D @ V.T, axis=1) + 1e-9
    assert _all_within(D, b, V, limit)
    b[seed % k] -= 1e-6
    assert not _all_within(D, b, V, limit)


def test_memory_limit_is_checked_and_restored():
    import icmpc.polytope as pm

    before = pm.MEMORY_LIMIT
    with pytest.raises(DimensionError), pm.memory_limit(10):
        pass
    with pm.memory_limit(4096):
        assert pm.MEMORY_LIMIT == 4096
    assert before == pm.MEMORY_LIMIT


# ---------------------------------------------------------------- Minkowski sum
@st.composite
def point_sets(draw, dim: int, flat: bool = False):
    k = draw(st.integers(1 if flat else dim + 1, 9))
    pts = np.array(
        draw(
            st.lists(
                st.lists(st.integers(-12, 12), min_size=dim, max_size=dim),
                min_size=k,
                max_size=k,
            )
        ),
        dtype=float,
    ) / draw(st.sampled_from([1.0, 4.0, 1e3]))
    if not flat:  # full-dimensional: a simplex at the first point
        pts = np.vstack([pts, pts[0] + np.vstack([np.zeros(dim), np.eye(dim)]) * 0.5])
    return pts


def _irredundant_rows(F: np.ndarray, g: np.ndarray, tol: float) -> bool:
    """Every row is a facet: relaxing it by 1 lets max F_i x over the others exceed g_i + tol
    (scipy's linprog); and no two rows are the same halfspace."""
    for i in range(len(g)):
        others = np.delete(np.arange(len(g)), i)
        A = np.vstack([F[others], F[i : i + 1]])
        b = np.concatenate([g[others], [g[i] + 1.0]])
        if lp_max(F[i], A, b) <= g[i] + tol:
            return False
    H = np.hstack([F / np.linalg.norm(F, axis=1)[:, None], g[:, None]])
    d = np.max(np.abs(H[:, None, :] - H[None, :, :]), axis=2) + np.eye(len(g))
    return bool(np.all(d > 1e-9))


def _sum_contains(w: np.ndarray, P: Polytope, Q: Polytope, tol: float = 1e-9) -> bool:
    """w = p + q with p in P and q in Q, within ``tol``: the least slack t of
    F_P p <= g_P + t, F_Q (w - p) <= g_Q + t (scipy's linprog) is at most ``tol``. A vertex of
    the sum is often the only such p (the two sets touch in one point), where a plain
    feasibility LP with a 1e-9 pad was called infeasible by HiGHS' presolve (a hypothesis
    example: w = (0, 1.5, 0), its nearest p + q 7e-16 away)."""
    A = np.vstack([P.F, -Q.F])
    b = np.concatenate([P.g, Q.g - Q.F @ w])
    return min_slack(A, b) <= tol


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), dim=st.integers(2, 4))
def test_minkowski_sum_support_additivity_and_vertices(data, dim):
    """h_{P+Q}(d) = h_P(d) + h_Q(d) on 40 directions, each by scipy's linprog on P and on Q
    (not on the sum); every vertex of the sum is some p + q; the sum's rows are all facets."""
    P = Polytope.from_vertices(data.draw(point_sets(dim)))
    Q = Polytope.from_vertices(data.draw(point_sets(dim, flat=data.draw(st.booleans()))))
    S = P.minkowski_sum(Q)
    D = np.random.default_rng(dim).normal(size=(40, dim))
    scale = float(np.max(np.abs(S.vertices))) + 1.0
    for d in D:
        ref = lp_max(d, P.F, P.g) + lp_max(d, Q.F, Q.g)
        assert S.support(d) == pytest.approx(ref, abs=1e-9 * scale * np.linalg.norm(d))
    for w in S.vertices:
        assert _sum_contains(w, P, Q, 1e-9 * scale)
    if S.is_full_dimensional:
        Fm, gm = np.asarray(S.F), np.asarray(S.g)
        assert _irredundant_rows(Fm, gm, 1e-9 * scale)


def test_minkowski_sum_closed_forms():
    B1 = Polytope.from_box([-1, -2], [1, 2])
    B2 = Polytope.from_box([0, -1], [3, 1])
    assert B1.minkowski_sum(B2).equals(Polytope.from_box([-1, -3], [4, 3]), tol=1e-12)
    seg = Polytope.from_vertices([[0.0, 0.0], [1.0, 1.0]])
    par = seg.minkowski_sum(Polytope.from_vertices([[0.0, 0.0], [1.0, -1.0]]))
    assert par.volume == pytest.approx(2.0, rel=1e-12) and par.n_constraints == 4
    pt = Polytope.from_vertices([[2.0, -1.0]])
    assert B1.minkowski_sum(pt).equals(Polytope.from_box([1, -3], [3, 1]), tol=1e-12)
    assert B1.minkowski_sum(Polytope.empty(2)).is_empty
    assert B1.minkowski_sum(Polytope.whole(2)).is_whole
    with pytest.raises(UnboundedSetError):
        B1.minkowski_sum(Polytope(np.array([[1.0, 0.0]]), np.array([1.0])))
    with pytest.raises(DimensionError):
        B1.minkowski_sum(Polytope.from_box([0], [1]))


def test_minkowski_sum_in_blocks_is_the_same_set():
    """Under a small memory bound the pairwise sums go in blocks; the result is the same."""
    from icmpc.polytope import memory_limit

    P, Q = _sphere_hull(300, 1), _sphere_hull(200, 2).scale(0.3)
    full = P.minkowski_sum(Q)
    with memory_limit(64 * 1024):
        blocked = P.minkowski_sum(Q)
    assert blocked.equals(full, tol=1e-12)
    assert blocked.vertices.shape == full.vertices.shape


# ---------------------------------------------------------------- bounding box, affine images
@SETTINGS
@given(data=st.data(), dim=st.integers(2, 4))
def test_bounding_box_against_linprog(data, dim):
    P = Polytope.from_vertices(data.draw(point_sets(dim)))
    B = P.bounding_box()
    for j in range(dim):
        e = np.eye(dim)[j]
        assert B.g[j] == pytest.approx(lp_max(e, P.F, P.g), abs=1e-9)
        assert -B.g[dim + j] == pytest.approx(-lp_max(-e, P.F, P.g), abs=1e-9)
    assert B.contains_set(P)


def test_bounding_box_in_high_dimension_by_lps():
    n = 9
    box = Polytope.from_box(-np.ones(n), np.ones(n))
    P = box.intersect(Polytope(np.ones((1, n)), np.array([1.0])))  # |x_i| <= 1, sum x <= 1
    B = P.bounding_box()
    np.testing.assert_allclose(B.g, np.ones(2 * n), atol=1e-9)
    with pytest.raises(UnboundedSetError):
        Polytope(np.eye(2), np.ones(2)).bounding_box()
    with pytest.raises(EmptySetError):
        Polytope.empty(2).bounding_box()


@SETTINGS
@given(
    data=st.data(),
    dim=st.integers(2, 3),
    m=st.integers(1, 4),
    rank=st.integers(0, 3),
)
def test_affine_image_of_any_map(data, dim, m, rank):
    """{M x + c : x in P} for M of shape (m, n) of any rank: its support h(d) is
    h_P(M^T d) + d^T c (scipy's linprog over P), and it is minimal where full-dimensional."""
    P = Polytope.from_vertices(data.draw(point_sets(dim)))
    rng = np.random.default_rng(data.draw(st.integers(0, 1000)))
    r = min(rank, m, dim)
    M = rng.normal(size=(m, r)) @ rng.normal(size=(r, dim)) if r else np.zeros((m, dim))
    c = rng.normal(size=m)
    Y = P.affine_image(M, c)
    assert Y.dim == m
    for d in rng.normal(size=(10, m)):
        ref = lp_max(M.T @ d, P.F, P.g) + d @ c
        assert Y.support(d) == pytest.approx(ref, abs=1e-8 * (1 + abs(ref)))
    if m == dim and r == dim and np.linalg.cond(M) < 1e6:
        assert Y.equals(P.affine_map(M, c))


def test_affine_image_of_an_unbounded_set_and_errors():
    """The quadrant {x <= 1, y <= 1} under (x, y) -> x + y is the ray {s <= 2}; a lift of a
    box into R^3 is the flat box."""
    H = Polytope(np.eye(2), np.ones(2))
    R = H.affine_image([[1.0, 1.0]])
    assert R.contains(np.array([[2.0], [-1e6]])).all() and not R.contains([2.0 + 1e-6])
    box = Polytope.from_box([-1, -1], [1, 1])
    L = box.affine_image([[1, 0], [0, 1], [1, 1]], [0.0, 0.0, 5.0])
    assert not L.is_full_dimensional and L.contains([1.0, 1.0, 7.0])
    assert not L.contains([1.0, 1.0, 6.9])
    assert Polytope.empty(2).affine_image(np.ones((3, 2))).is_empty
    with pytest.raises(DimensionError, match="columns"):
        box.affine_image(np.ones((2, 3)))
    with pytest.raises(DimensionError, match="length"):
        box.affine_image(np.ones((2, 2)), [1.0])


# ---------------------------------------------------------------- projection of a point
@SETTINGS
@given(data=st.data(), dim=st.integers(2, 4))
def test_project_point_is_the_nearest_point(data, dim):
    """y = proj_P(x) iff y in P and (x - y)^T (z - y) <= 0 for all z in P: one LP,
    max_z (x - y)^T z <= (x - y)^T y (scipy's linprog), the variational inequality of the
    projection (Bauschke & Combettes, Thm. 3.16)."""
    P = Polytope.from_vertices(data.draw(point_sets(dim)))
    x = np.array(data.draw(st.lists(st.floats(-20, 20), min_size=dim, max_size=dim)))
    y = P.project_point(x)
    scale = 1.0 + float(np.max(np.abs(P.vertices))) + float(np.max(np.abs(x)))
    assert np.all(P.F @ y <= P.g + 1e-7 * scale)
    r = x - y
    assert lp_max(r, P.F, P.g) <= r @ y + 1e-7 * scale * (1 + np.linalg.norm(r))
    if np.all(P._normalized[0] @ x <= P._normalized[1]):  # inside, exactly: x itself
        np.testing.assert_array_equal(y, x)
    elif P.contains(x):  # on the boundary up to rounding
        np.testing.assert_allclose(y, x, atol=1e-9 * scale)


def test_project_point_solvers_and_errors():
    box = Polytope.from_box([-1, -1], [1, 1])
    for solver in ("daqp", "clarabel"):
        np.testing.assert_allclose(
            box.project_point([3.0, 0.5], solver=solver), [1.0, 0.5], atol=1e-7
        )
    far = Polytope.from_box([1e6 - 1e-3, 0], [1e6 + 1e-3, 1e-3])
    np.testing.assert_allclose(far.project_point([0.0, 1.0]), [1e6 - 1e-3, 1e-3], rtol=0, atol=1e-9)
    with pytest.raises(DimensionError, match="solver"):
        box.project_point([0.0, 0.0], solver="nope")
    with pytest.raises(DimensionError):
        box.project_point([[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(EmptySetError):
        Polytope.empty(2).project_point([0.0, 0.0])


# ---------------------------------------------------------------- JSON round trip
def coupled_4d():
    """Issue 20's coupled 4-D example: two double integrators coupled through A and B, the
    LQR gain with Q = I, R = I (u = K x), X = [-10, 10] x [-5, 5] twice, U = [-1, 1]^2."""
    from icmpc.control import dlqr

    Ad = np.array([[1.0, 1.0], [0.0, 1.0]])
    Bd = np.array([[0.5], [1.0]])
    A = np.kron(np.eye(2), Ad)
    A[0, 2] = A[2, 0] = 0.2
    A[1, 3] = -0.1
    A[3, 1] = 0.1
    B = np.kron(np.eye(2), Bd) @ np.array([[1.0, 0.4], [-0.3, 1.0]])
    X = Polytope.from_box([-10, -5, -10, -5], [10, 5, 10, 5])
    U = Polytope.from_box([-1, -1], [1, 1])
    return A, B, X, U, dlqr(A, B, np.eye(4), np.eye(2))


@pytest.fixture(scope="module")
def stepwise_c7() -> Polytope:
    """Issue 20's stepwise C_7 (573 facets, 1,305 vertices, some 4.5e-9 apart): C_k stepped
    by separate calls, as the core before issue 20 returned it. The core now refuses the 7th
    call (the hull of C_6 ∩ X's recomputed vertices has a facet 0.015 off its rows), so the
    set is rebuilt here with that check and the recursion's certification switched off: it is
    the kind of set users saved and load again."""
    import icmpc.polytope as pm
    from icmpc.sets import controllable_set, lqr_invariant_set

    A, B, X, U, K = coupled_4d()
    C = lqr_invariant_set(A, B, K, X, U)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pm, "_check_facets_are_rows", lambda *args: None)
        for _ in range(7):
            C = controllable_set(A, B, X, U, C, N=1, certify=False)
    return C


def _lp_supports(F: np.ndarray, g: np.ndarray, D: np.ndarray) -> np.ndarray:
    return np.array([lp_max(d, F, g) for d in D])


def test_round_trip_of_the_stepwise_c7_is_bit_for_bit(stepwise_c7):
    import json

    C = stepwise_c7
    text = json.dumps(C.to_dict())
    R = Polytope.from_dict(json.loads(text))
    assert C.n_constraints == 573 and C.vertices.shape == (1305, 4)
    np.testing.assert_array_equal(R.F, C.F)
    np.testing.assert_array_equal(R.g, C.g)
    np.testing.assert_array_equal(R.vertices, C.vertices)
    assert R.minimal() is R
    # independent: the saved vertices are in the saved rows, and the rows' supports (scipy's
    # linprog) are the vertices' on 60 directions
    F, g, V = np.asarray(R.F), np.asarray(R.g), np.asarray(R.vertices)
    assert np.max(V @ F.T - g) <= 1e-9
    D = np.random.default_rng(7).normal(size=(60, 4))
    np.testing.assert_allclose(_lp_supports(F, g, D), np.max(D @ V.T, axis=1), atol=1e-8)


def test_round_trip_through_a_rounded_sets_json(stepwise_c7, tmp_path):
    """The project's results files keep 9 significant digits (sections.common.write_json):
    read back, the set has the same 573 rows (each within 1e-8) and vertices (within 1e-8 of
    the extent), and is the same set by scipy's linprog."""
    import json

    from icmpc.sections.common import write_json

    C = stepwise_c7
    path = write_json(tmp_path / "sets.json", {"C_7": C.to_dict()})
    R = Polytope.from_dict(json.loads(path.read_text())["C_7"])
    assert R.n_constraints == C.n_constraints
    assert R.vertices.shape == C.vertices.shape
    assert np.max(np.abs(np.asarray(R.F) - C.F)) <= 1e-8
    assert np.max(np.abs(np.asarray(R.vertices) - C.vertices)) <= 1e-8 * 20
    D = np.random.default_rng(8).normal(size=(40, 4))
    np.testing.assert_allclose(
        _lp_supports(np.asarray(R.F), np.asarray(R.g), D),
        _lp_supports(np.asarray(C.F), np.asarray(C.g), D),
        atol=1e-7,
    )


def test_from_dict_refuses_vertices_that_are_not_the_rows(stepwise_c7):
    d = stepwise_c7.to_dict()
    V = np.array(d["vertices"])
    missing = dict(d, vertices=np.delete(V, 0, axis=0).tolist())
    with pytest.raises(IcmpcError, match="missing"):
        Polytope.from_dict(missing)
    moved = V.copy()
    moved[3] *= 1.01
    with pytest.raises(IcmpcError, match="outside"):
        Polytope.from_dict(dict(d, vertices=moved.tolist()))


def test_round_trip_of_small_sets_and_bad_records():
    import json

    for P in (
        Polytope.from_box([-1, 0], [2, 3]),
        Polytope.from_vertices([[0.0, 0.0], [1.0, 1.0]]),  # flat
        Polytope.from_box([-1], [2]),
        Polytope.empty(3),
        Polytope.whole(2),
        Polytope(np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([1.0, 2.0])),  # unbounded
    ):
        R = Polytope.from_dict(json.loads(json.dumps(P.to_dict())))
        assert R.equals(P) and R.dim == P.dim
    with pytest.raises(DimensionError):
        Polytope.from_dict([1, 2])
    with pytest.raises(DimensionError, match="columns"):
        Polytope.from_dict({"F": [[1.0, 0.0]], "g": [1.0], "dim": 3})
    with pytest.raises(DimensionError, match="coordinates"):
        Polytope.from_dict({"F": [[1.0, 0.0]], "g": [1.0], "vertices": [[0.0]]})


# ---------------------------------------------------------------- the coupled 4-D recursion
def test_coupled_4d_recursion_is_certified_or_stops_clearly():
    """Stepped one N at a time, C_1..C_6 pass the certification (checked again here by scipy's
    linprog, tests/lpcheck.py: every vertex robustly steered into the previous set, inside X);
    at the 7th call the target C_6 ∩ X, re-minimized from its rows, is nearly degenerate
    (vertices 2.6e-9 apart) and qhull's vertices give a hull facet that is none of its rows:
    it stops with a SolverError that names the reason, instead of returning a wrong set."""
    from icmpc.errors import SolverError
    from icmpc.sets import controllable_set, lqr_invariant_set
    from tests.lpcheck import controlled_step_violation

    A, B, X, U, K = coupled_4d()
    C = lqr_invariant_set(A, B, K, X, U)
    for k in range(1, 7):
        C_next = controllable_set(A, B, X, U, C, N=1)
        if k in (1, 6):  # the independent check on the first and the last (1,022 vertices)
            V = np.asarray(C_next.vertices)
            viol = controlled_step_violation(
                V, np.asarray(C.F), np.asarray(C.g), [A], [B], np.asarray(U.F), np.asarray(U.g)
            )
            assert viol <= 1e-7 * 20
            assert np.all(np.asarray(X.g) + 1e-9 >= V @ np.asarray(X.F).T)
        C = C_next
    with pytest.raises(SolverError, match=r"none of its rows.*nearly degenerate.*from_dict"):
        controllable_set(A, B, X, U, C, N=1)
    # in one call, C_9 is the first step that is not minimal at 1e-7
    # (benchmarks/bench_sets.py --coupled-only measures it; about 6 s)


def test_rebuilding_the_stepwise_c7_from_its_rows_stops_clearly(stepwise_c7):
    """From its (F, g) alone, qhull's halfspace intersection gives 2,895 points whose hull has
    8,809 facets, 4,359 of them none of the set's rows (the wrong set the core returned):
    minimal() now raises, naming the reason and the way out (from_dict)."""
    from icmpc.errors import SolverError

    R = Polytope(np.array(stepwise_c7.F), np.array(stepwise_c7.g))
    with pytest.raises(SolverError, match=r"none of its rows.*nearly degenerate.*from_dict"):
        R.minimal()


@SETTINGS
@given(data=st.data(), dim=st.integers(2, 4))
def test_round_trip_of_random_sets_is_bit_for_bit(data, dim):
    """Hulls of random point sets (duplicates, coplanar points, several scales): saved and read
    back, the rows and vertices are the same floats and the set is the same by linprog."""
    import json

    P = Polytope.from_vertices(data.draw(point_sets(dim)))
    R = Polytope.from_dict(json.loads(json.dumps(P.to_dict())))
    M = P.minimal()
    np.testing.assert_array_equal(R.F, M.F)
    np.testing.assert_array_equal(R.g, M.g)
    np.testing.assert_array_equal(R.vertices, M.vertices)
    scale = 1.0 + float(np.max(np.abs(M.vertices)))
    for d in np.random.default_rng(dim).normal(size=(6, dim)):
        assert R.support(d) == pytest.approx(lp_max(d, M.F, M.g), abs=1e-9 * scale)
