"""Polytope algebra: unit tests, error paths and hypothesis properties.

Independent references: brute-force vertex enumeration and scipy's linprog (tests/lpcheck.py),
closed-form volumes of boxes and simplices."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import linprog

from icmpc import DimensionError, EmptySetError, IcmpcError, Polytope, UnboundedSetError
from tests.lpcheck import brute_vertices, lp_max

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ---------------------------------------------------------------- strategies
@st.composite
def point_clouds(draw, dim: int | None = None, min_points: int | None = None):
    n = draw(st.integers(2, 4)) if dim is None else dim
    k = draw(st.integers(n + 1 if min_points is None else min_points, 12))
    pts = draw(arrays(np.float64, (k, n), elements=st.integers(-20, 20).map(lambda v: v / 4)))
    # full dimensional: add a small simplex around a random centre
    simplex = np.vstack([np.zeros(n), np.eye(n)]) * draw(st.sampled_from([0.5, 1.0, 3.0]))
    return np.vstack([pts, simplex + pts[0]])


@st.composite
def h_polytopes(draw, dim: int = 2):
    """Random halfspaces around the origin inside a box: bounded, origin interior."""
    m = draw(st.integers(1, 10))
    normals = draw(arrays(np.float64, (m, dim), elements=st.integers(-9, 9)))
    normals = normals[np.linalg.norm(normals, axis=1) > 0]
    offs = draw(arrays(np.float64, (normals.shape[0],), elements=st.integers(1, 9)))
    box = Polytope.from_box(-10 * np.ones(dim), 10 * np.ones(dim))
    if normals.shape[0] == 0:
        return box
    return box.intersect(Polytope(normals, offs))


def in_hull(p, V) -> bool:
    """p in conv(V), by linprog over the convex weights."""
    k = V.shape[0]
    A_eq = np.vstack([V.T, np.ones((1, k))])
    b_eq = np.concatenate([p, [1.0]])
    res = linprog(np.zeros(k), A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    return res.status == 0


# ---------------------------------------------------------------- unit tests
def test_box_basics():
    P = Polytope.from_box([-1, -2], [3, 2])
    assert P.volume == pytest.approx(16.0)
    assert P.is_bounded and not P.is_empty and P.is_full_dimensional
    np.testing.assert_allclose(
        P.vertices, [[-1, -2], [3, -2], [3, 2], [-1, 2]], atol=1e-12
    )  # counter-clockwise from angle -pi
    c, r = P.chebyshev_center()
    assert r == pytest.approx(2.0)
    assert P.contains(c)
    assert P.support([1, 1]) == pytest.approx(5.0)
    np.testing.assert_allclose(P.support(np.array([[1, 0], [0, -1]])), [3, 2])


def test_immutable():
    P = Polytope.from_box([0], [1])
    with pytest.raises(ValueError):
        P.F[0, 0] = 5.0
    with pytest.raises(AttributeError):
        P.F = np.eye(1)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("F", "g", "match"),
    [
        (np.zeros((0, 2)), np.zeros(0), "nonempty"),
        ([[1.0, np.nan]], [1.0], "NaN"),
        ([[1.0, 0.0]], [np.inf], "NaN or inf"),
        ([[1.0, 0.0], [0.0, 1.0]], [1.0], "rows"),
    ],
)
def test_bad_input_raises_dimension_error(F, g, match):
    with pytest.raises(DimensionError, match=match):
        Polytope(F, g)


def test_dimension_error_is_value_error():
    assert issubclass(DimensionError, ValueError)
    with pytest.raises(ValueError):
        Polytope.from_box([1, 0], [0, 1])


def test_contains_shape_errors():
    P = Polytope.from_box([0, 0], [1, 1])
    with pytest.raises(DimensionError, match=r"length 2"):
        P.contains([0.5, 0.5, 0.5])
    with pytest.raises(DimensionError):
        P.intersect(Polytope.from_box([0], [1]))
    np.testing.assert_array_equal(P.contains(np.array([[0.5, 0.5], [2, 0]])), [True, False])


def test_empty_and_unbounded_errors():
    E = Polytope(np.array([[1.0], [-1.0]]), np.array([0.0, -1.0]))  # x <= 0 and x >= 1
    assert E.is_empty
    with pytest.raises(EmptySetError, match="empty"):
        _ = E.vertices
    with pytest.raises(EmptySetError):
        E.chebyshev_center()
    H = Polytope(np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([1.0, 1.0]))  # a quadrant
    assert not H.is_bounded
    with pytest.raises(UnboundedSetError, match="bounded"):
        _ = H.vertices
    with pytest.raises(UnboundedSetError):
        _ = H.volume
    assert H.support([1.0, 0.0]) == pytest.approx(1.0)
    assert H.support([-1.0, 0.0]) == math.inf
    assert issubclass(UnboundedSetError, IcmpcError)


def test_gauge_needs_origin_inside():
    P = Polytope.from_box([0.5, 0.5], [1, 1])
    with pytest.raises(IcmpcError, match="origin"):
        P.gauge([1.0, 1.0])


def test_unbounded_minimal_and_projection_by_fm():
    # the slab |x1 - x2| <= 1 with a redundant row: unbounded, LP route
    F = np.array([[1.0, -1.0], [-1.0, 1.0], [2.0, -2.0]])
    P = Polytope(F, np.array([1.0, 1.0, 5.0]))
    M = P.minimal()
    assert M.n_constraints == 2
    with pytest.raises(UnboundedSetError, match="whole space"):
        P.project([0])


def test_flat_polytopes_are_exact():
    seg = Polytope.from_vertices([[0, 0], [1, 1], [2, 2], [0.5, 0.5]])
    assert not seg.is_full_dimensional
    assert seg.volume == 0.0
    np.testing.assert_allclose(sorted(seg.vertices.tolist()), [[0, 0], [2, 2]], atol=1e-9)
    assert seg.contains([1.5, 1.5]) and not seg.contains([1.5, 1.4])
    # a triangle in 3-D
    tri = Polytope.from_vertices([[0, 0, 1], [1, 0, 1], [0, 1, 1]])
    assert tri.vertices.shape == (3, 3)
    assert tri.project([0, 1]).volume == pytest.approx(0.5)


def test_affine_map_scale_preimage():
    P = Polytope.from_box([-1, -1], [1, 1])
    M = np.array([[2.0, 0.0], [1.0, 1.0]])
    Q = P.affine_map(M, [1.0, 0.0])
    assert Q.volume == pytest.approx(4.0 * abs(np.linalg.det(M)))
    np.testing.assert_allclose(
        np.sort(Q.vertices, axis=0), np.sort(P.vertices @ M.T + [1.0, 0.0], axis=0), atol=1e-9
    )
    assert P.scale(3).volume == pytest.approx(36.0)
    with pytest.raises(DimensionError):
        P.scale(0)
    with pytest.raises(IcmpcError, match="invertible"):
        P.affine_map(np.array([[1.0, 1.0], [1.0, 1.0]]))
    R = P.preimage(np.array([[1.0], [2.0]]))  # {t : |t| <= 1, |2t| <= 1}
    np.testing.assert_allclose(np.sort(R.vertices.ravel()), [-0.5, 0.5])


def test_pontryagin_difference_box():
    P = Polytope.from_box([-2, -3], [2, 3])
    W = Polytope.from_box([-0.5], [0.5])
    Q = P.pontryagin_difference(W, np.array([[1.0], [2.0]]))
    assert Q.equals(Polytope.from_box([-1.5, -2], [1.5, 2]))


def test_projection_methods_agree_on_cube():
    C = Polytope.from_box([-1, -2, -3], [1, 2, 3]).intersect(
        Polytope(np.array([[1.0, 1.0, 1.0]]), [2.0])
    )
    for dims in ([0, 1], [2, 0], [1]):
        assert C.project(dims, "vertex").equals(C.project(dims, "fm"))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_exact_volume_box_and_simplex(n):
    lo = -np.arange(1, n + 1) / 2
    hi = np.arange(1, n + 1)
    assert Polytope.from_box(lo, hi).volume == pytest.approx(np.prod(hi - lo), rel=1e-12)
    rng = np.random.default_rng(n)
    S = rng.normal(size=(n + 1, n))
    vol = abs(np.linalg.det(S[1:] - S[0])) / math.factorial(n)
    P = Polytope.from_vertices(S)
    assert P.volume == pytest.approx(vol, rel=1e-9)
    assert P.minimal().n_constraints == n + 1  # a simplex has n + 1 facets


def test_from_vertices_single_point_and_1d():
    P = Polytope.from_vertices([[2.0, 3.0]])
    assert P.contains([2, 3]) and not P.contains([2, 3.01])
    I = Polytope.from_vertices([[1.0], [4.0], [2.0]])
    assert I.volume == pytest.approx(3.0)


# ---------------------------------------------------------------- properties
@SETTINGS
@given(h_polytopes(), h_polytopes(), arrays(np.float64, (20, 2), elements=st.floats(-12, 12)))
def test_intersection_membership(P, Q, X):
    both = P.intersect(Q)
    np.testing.assert_array_equal(both.contains(X), P.contains(X) & Q.contains(X))
    np.testing.assert_array_equal(
        both.minimal().contains(X, tol=1e-7) | ~both.contains(X, 1e-6), True
    )


@SETTINGS
@given(h_polytopes())
def test_vertices_match_brute_force(P):
    V = P.vertices
    F, g = P.F, P.g
    assert np.all(g + 1e-9 >= V @ F.T)
    B = brute_vertices(np.asarray(F), np.asarray(g))
    assert len(B) == len(V)
    for b in B:
        assert np.min(np.linalg.norm(V - b, axis=1)) < 1e-7


@SETTINGS
@given(point_clouds())
def test_vertices_are_extreme(pts):
    P = Polytope.from_vertices(pts)
    V = P.vertices
    assert np.all(P.contains(pts, tol=1e-8))
    for i in range(len(V)):
        others = np.delete(V, i, axis=0)
        assert not in_hull(V[i], others), f"vertex {V[i]} is not extreme"
    # every input point in the hull of the vertices
    for p in pts[:5]:
        assert in_hull(p, V)


@SETTINGS
@given(point_clouds(), st.data())
def test_projection_equals_hull_of_projected_vertices(pts, data):
    P = Polytope.from_vertices(pts)
    n = P.dim
    k = data.draw(st.integers(1, n - 1))
    dims = data.draw(st.permutations(range(n)))[:k]
    ref = Polytope.from_vertices(P.vertices[:, dims])
    proj = P.project(dims)
    assert proj.equals(ref, tol=1e-7)
    assert proj.equals(P.project(dims, method="fm"), tol=1e-6)
    # support functions of the projection match LPs over P (linprog)
    for d in np.eye(k):
        full = np.zeros(n)
        full[dims] = d
        assert proj.support(d) == pytest.approx(
            lp_max(full, np.asarray(P.F), np.asarray(P.g)), abs=1e-7
        )


@SETTINGS
@given(h_polytopes(), arrays(np.float64, (30, 2), elements=st.floats(-15, 15)))
def test_gauge_le_one_iff_member(P, X):
    gam = P.gauge(X)
    inside = P.contains(X)
    clear = np.abs(gam - 1) > 1e-9
    np.testing.assert_array_equal((gam <= 1)[clear], inside[clear])
    # positive homogeneity
    np.testing.assert_allclose(P.gauge(2.5 * X), 2.5 * gam, rtol=1e-12, atol=1e-12)


@SETTINGS
@given(h_polytopes(), st.integers(1, 4), st.floats(1e-6, 1e-3))
def test_degenerate_input(P, copies, eps):
    F, g = np.asarray(P.F), np.asarray(P.g)
    # duplicate rows, scaled copies and nearly parallel facets pushed slightly outward
    tilt = F + eps * np.roll(F, 1, axis=1)
    Fd = np.vstack([F] * copies + [3.0 * F, tilt])
    gd = np.concatenate([g] * copies + [3.0 * g, g + 10 * eps * np.linalg.norm(tilt, axis=1) * 20])
    Q = Polytope(Fd, gd)
    assert Q.equals(P, tol=1e-6)
    assert Q.minimal().n_constraints <= P.minimal().n_constraints + 2 * F.shape[0]
    assert Q.minimal().equals(P, tol=1e-6)
    # a tiny copy around a far-away point
    tiny = P.scale(1e-6).affine_map(np.eye(2), [100.0, -50.0])
    assert tiny.volume == pytest.approx(P.volume * 1e-12, rel=1e-6)


@SETTINGS
@given(point_clouds(dim=3))
def test_minimal_form_equal_and_irredundant(pts):
    P = Polytope.from_vertices(pts)
    # add redundant rows: the facets shifted outward, and a big box
    box = Polytope.from_box(-100 * np.ones(3), 100 * np.ones(3))
    R = Polytope(np.vstack([P.F, P.F, box.F]), np.concatenate([P.g, P.g + 1.0, box.g]))
    M = R.minimal()
    assert M.equals(P)
    # irredundant: dropping any row makes the set strictly larger (linprog)
    F, g = np.asarray(M.F), np.asarray(M.g)
    for i in range(len(g)):
        rest = np.delete(np.arange(len(g)), i)
        assert lp_max(F[i], F[rest], g[rest]) > g[i] + 1e-9


@SETTINGS
@given(h_polytopes(), st.floats(0.05, 1.5))
def test_pontryagin_difference_property(P, r):
    """(P ⊖ W) + W ⊆ P (vertex sums), and P ⊖ W is the largest such set: its support in
    each facet normal of P is h_P - h_W."""
    W = Polytope.from_box([-r, -r / 2], [r, r / 2])
    E = P.pontryagin_difference(W)
    if E.is_empty:
        return
    for v in E.vertices:
        assert np.all(P.contains(v + W.vertices, tol=1e-8))
    F = np.asarray(P.minimal().F)
    for f in F:
        if E.is_full_dimensional:
            assert E.support(f) <= P.support(f) - W.support(f) + 1e-8


@SETTINGS
@given(h_polytopes(), h_polytopes(), arrays(np.float64, (8, 2), elements=st.floats(-1, 1)))
def test_support_of_intersection_and_maps(P, Q, D):
    D = D[np.linalg.norm(D, axis=1) > 1e-3]
    I = P.intersect(Q)
    M = np.array([[1.5, 0.3], [-0.2, 0.8]])
    for d in D:
        assert I.support(d) <= min(P.support(d), Q.support(d)) + 1e-8
        # affine image: h_{MP + t}(d) = h_P(M^T d) + d.t
        assert P.affine_map(M, [0.5, -1.0]).support(d) == pytest.approx(
            P.support(M.T @ d) + d @ np.array([0.5, -1.0]), abs=1e-7
        )
    # preimage of the image is the set itself
    assert P.affine_map(M).preimage(M).equals(P, tol=1e-7)


# ---------------------------------------------------------------- scale invariance (issue 10)
def _unit_shape(kind: str, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(F0, g0, V0, volume0) of the unit box [-1, 1]^n or of a simplex with the origin inside
    (conv{0, e_1, .., e_n} shifted by its centroid)."""
    if kind == "box":
        F0 = np.vstack([np.eye(n), -np.eye(n)])
        g0 = np.ones(2 * n)
        V0 = np.array(np.meshgrid(*[[-1.0, 1.0]] * n)).reshape(n, -1).T
        return F0, g0, V0, 2.0**n
    V0 = np.vstack([np.zeros(n), np.eye(n)])
    V0 = V0 - V0.mean(axis=0)
    F0 = np.vstack([-np.eye(n), np.ones((1, n))])
    c = np.full(n, 1.0 / (n + 1))  # the centroid that was subtracted
    g0 = np.concatenate([c, [1.0 - n / (n + 1)]])
    return F0, g0, V0, 1.0 / math.factorial(n)


@st.composite
def scaled_shapes(draw):
    """A box or simplex t + s P0 with s in [1e-8, 1e8] and |t| up to 1e10, given by rows scaled
    by random factors in [1e-100, 1e100]. The offset is capped at 1e6 s: beyond that the data
    itself (F x <= g with g ~ |t|) has fewer than ~10 digits left for the set's shape."""
    kind = draw(st.sampled_from(["box", "simplex"]))
    n = draw(st.integers(2, 3))
    s = 10.0 ** draw(st.floats(-8, 8))
    tmax = min(1e10, 1e6 * s)
    t = (
        np.array([draw(st.floats(-1, 1)) for _ in range(n)])
        * tmax
        * draw(st.sampled_from([0.0, 1e-3, 1.0]))
    )
    F0, g0, V0, vol0 = _unit_shape(kind, n)
    k = 10.0 ** np.array([draw(st.floats(-100, 100)) for _ in range(F0.shape[0])])
    F = F0 * k[:, None]
    g = (s * g0 + F0 @ t) * k
    return Polytope(F, g), (kind, n, s, t, F0, g0, V0, vol0)


def _assert_same_points(V: np.ndarray, W: np.ndarray, atol: float) -> None:
    """The rows of V and W are the same points (a one-to-one match within atol)."""
    assert V.shape == W.shape
    dist = np.max(np.abs(V[:, None, :] - W[None, :, :]), axis=2)
    assert np.all(dist.min(axis=1) <= atol), dist.min(axis=1)
    assert np.all(dist.min(axis=0) <= atol), dist.min(axis=0)
    assert len(set(np.argmin(dist, axis=1).tolist())) == V.shape[0]


@SETTINGS
@given(scaled_shapes())
def test_scaled_translated_shapes_transform_exactly(case):
    P, (kind, n, s, t, F0, g0, V0, vol0) = case
    # tolerance: relative to the size, plus the rounding of the offset
    atol = 1e-9 * s + 1e-14 * float(np.max(np.abs(t)))
    V = P.vertices
    assert V.shape == V0.shape, (kind, n, s, t)
    _assert_same_points(V, t + s * V0, atol)
    assert P.volume == pytest.approx(vol0 * s**n, rel=1e-7)
    M = P.minimal()
    assert M.n_constraints == F0.shape[0]
    assert M.is_full_dimensional and P.is_bounded
    # support: h_{t + sP0}(d) = d.t + s h_{P0}(d)
    rng = np.random.default_rng(0)
    D = rng.normal(size=(5, n))
    hs = np.asarray(P.support(D))
    np.testing.assert_allclose(
        hs, D @ t + s * np.max(D @ V0.T, axis=1), rtol=0, atol=atol * 10 * np.max(np.abs(D))
    )
    # contains: a point inside and one outside by 1e-3 of the size
    inner = t + s * 0.5 * V0[0]
    assert P.contains(inner)
    f = F0[0] / np.linalg.norm(F0[0])
    outer = t + s * (V0 @ f).max() * f + 1e-3 * s * f
    assert not P.contains(outer)
    # equals: the same set from unit rows, but not a set grown by 1e-4 of the size
    Q = Polytope(F0, s * g0 + F0 @ t)
    assert P.equals(Q) and Q.equals(P)
    bigger = Polytope(F0, s * g0 * (1 + 1e-4) + F0 @ t)
    assert not P.equals(bigger)
    assert bigger.contains_set(P)
    # a redundant row pushed out by 1e-3 of the size is dropped by the minimal form
    R = Polytope(np.vstack([P.F, F0[:1]]), np.concatenate([P.g, [s * g0[0] * 1.001 + F0[0] @ t]]))
    assert R.minimal().n_constraints == F0.shape[0]


@SETTINGS
@given(st.sampled_from(["box", "simplex"]), st.integers(2, 3), st.floats(-8, 8))
def test_gauge_of_scaled_shapes(kind, n, e):
    """Sets around the origin: the gauge is positively homogeneous of degree -1 in the scale."""
    s = 10.0**e
    F0, g0, V0, _ = _unit_shape(kind, n)
    P0, P = Polytope(F0, g0), Polytope(F0 * 1e-7, s * g0 * 1e-7)
    X = np.random.default_rng(1).normal(size=(20, n))
    np.testing.assert_allclose(P.gauge(s * X), P0.gauge(X), rtol=1e-12)
    assert np.all(P.gauge(s * V0) == pytest.approx(1.0, rel=1e-12))


@pytest.mark.parametrize("h", [1e-9, 1e-12, 1e-15])
def test_tiny_boxes_are_full_dimensional(h):
    P = Polytope.from_box(-h * np.ones(3), h * np.ones(3))
    assert P.is_full_dimensional
    assert P.volume == pytest.approx(8 * h**3, rel=1e-9)
    assert P.vertices.shape == (8, 3)


@pytest.mark.parametrize("offset", [1e6, 1e10, 1e12])
def test_unit_box_far_away(offset):
    P = Polytope.from_box(offset + np.array([-1.0, -1.0]), offset + np.array([1.0, 1.0]))
    assert P.vertices.shape == (4, 2)
    assert P.volume == pytest.approx(4.0, rel=1e-6)
    B3 = Polytope.from_box(offset - np.ones(3), offset + np.ones(3))
    assert B3.vertices.shape == (8, 3)
    assert B3.volume == pytest.approx(8.0, rel=1e-6)


@pytest.mark.parametrize("k", [1e-300, 1e-15, 1e200, 1e300])
def test_row_scaling_does_not_change_the_set(k):
    B = Polytope.from_box(-np.ones(3), np.ones(3))
    P = Polytope(B.F * k, B.g * k)
    assert P.is_bounded
    assert P.volume == pytest.approx(8.0)
    assert P.equals(B)


def test_segment_far_away_is_flat():
    seg = Polytope.from_vertices([[1e8, 1e8], [1e8 + 1, 1e8 + 1]])
    assert not seg.is_full_dimensional
    assert seg.vertices.shape == (2, 2)
    assert seg.volume == 0.0


def test_qhull_failure_falls_back(monkeypatch):
    """When qhull's halfspace intersection and hull both fail (forced here), vertices and the
    projection come from the support-LP route, exactly, and no qhull error escapes."""
    import icmpc.polytope as pm

    cube = Polytope.from_box([-1, -2, -3], [1, 2, 3])
    lifted = cube.intersect(Polytope(np.array([[1.0, 1.0, 1.0]]), np.array([2.0])))
    expected_V = brute_vertices(np.asarray(lifted.F), np.asarray(lifted.g))

    def broken(*args, **kwargs):
        raise pm.QhullError("QH6271 qhull topology error (forced by the test)")

    monkeypatch.setattr(pm, "HalfspaceIntersection", broken)
    fresh = Polytope(lifted.F, lifted.g)
    V = fresh.vertices
    assert V.shape == expected_V.shape
    _assert_same_points(V, expected_V, 1e-7)
    proj = Polytope(lifted.F, lifted.g).project([0, 1])
    for d in np.random.default_rng(2).normal(size=(10, 2)):
        full = np.array([d[0], d[1], 0.0])
        assert proj.support(d) == pytest.approx(
            lp_max(full, np.asarray(lifted.F), np.asarray(lifted.g)), abs=1e-7
        )
    monkeypatch.setattr(pm, "ConvexHull", broken)
    with pytest.raises(pm.SolverError, match="qhull"):
        Polytope(lifted.F, lifted.g).vertices  # noqa: B018
