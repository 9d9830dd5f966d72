"""The peers' own test cases, re-expressed for icmpc (issue 20, item 6).

The portable cases of the test suites of the ``polytope`` package (tulip-control/polytope,
``tests/polytope_test.py`` and ``tests/projection_test.py``, read at commit 811f566) and of
pypoman (stephane-caron/pypoman, ``tests/``, read at commit b6eb1e3), each with the expected
values of the peer's test (cited per case) and written anew for icmpc's API. Where a peer
only bounds a count (pypoman's "more than 3 and fewer than 20 vertices"), the case also checks
the exact answer by an independent computation (brute force, or geometry by hand).

Not portable, so left out: regions (unions of polytopes), integral-point grids of regions,
the peers' LP-solver selection and string formats, cone face matrices, line/polygon
intersections and plotting.

Where icmpc deliberately answers differently, the case asserts icmpc's answer and says why
(``DIFFERS``); the peer's behaviour there was checked with ``polytope`` 0.2.5 where it is
installed (the segment it calls empty, the unbounded set it calls equal to a triangle).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from icmpc import Polytope
from icmpc.errors import EmptySetError

from .lpcheck import brute_vertices

# the unit squares of polytope_test.py's ``operations_test.setUp``, rows [a1, a2, b]
Q1 = np.array([[0.0, 1.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
Q2 = np.array([[-1.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, -1.0, 0.0]])
Q3 = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 1.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 1.0]])
Q4 = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 1.0], [1.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])


def square(Ab: np.ndarray) -> Polytope:
    return Polytope(Ab[:, :2], Ab[:, 2])


def rotation(theta: float) -> np.ndarray:
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


def same_points(V: np.ndarray, W: np.ndarray, tol: float = 1e-9) -> bool:
    V, W = np.asarray(V), np.asarray(W)
    if V.shape != W.shape:
        return False
    return all(float(np.min(np.max(np.abs(W - v), axis=1))) <= tol for v in V)


# ------------------------------------------------------ tulip-control/polytope: polytope_test.py
def test_comparison() -> None:
    """polytope_test.py, operations_test.comparison_test: p = [0, 1]^2 is inside p2 = (A, 2 b)
    = [0, 2]^2, not the other way round, and they differ; H -> V -> H gives p back."""
    p, p2 = square(Q1), Polytope(Q1[:, :2], 2 * Q1[:, 2])
    assert p2.contains_set(p)
    assert not p.contains_set(p2)
    assert not p2.equals(p)
    assert Polytope.from_vertices(p.vertices).equals(p)


def test_comparison_d_plus_one_points() -> None:
    """polytope_test.py, operations_test.comparison_test, "V-rep -> H-rep with d+1 points":
    the peer asserts that the hull of (0, 0), (1, 0), (0, 1) equals the polytope with rows
    [1, 1], [0, -1], [0, -1] and offsets 1, 0, 0.

    DIFFERS: that polytope {x1 + x2 <= 1, x2 >= 0} is unbounded (its row [0, -1] is written
    twice where [-1, 0] was meant), so it is not the triangle; ``polytope`` 0.2.5 calls them
    equal. icmpc says they differ, and the triangle equals the set with the intended row."""
    T = Polytope.from_vertices([[0, 0], [1, 0], [0, 1]])
    written = Polytope(np.array([[1, 1], [0, -1], [0, -1]]), np.array([1, 0, 0]))
    intended = Polytope(np.array([[1, 1], [0, -1], [-1, 0]]), np.array([1, 0, 0]))
    assert not written.is_bounded
    assert written.contains_set(T)
    assert not T.equals(written)
    assert T.equals(intended)
    assert T.n_constraints == 3


def test_rotation() -> None:
    """polytope_test.py, operations_test.polytope_rotation_test (and region_rotation_test):
    the square of the first quadrant turned by pi/2 four times visits the second, third and
    fourth quadrants' squares (and no other) and comes back; Chebyshev centres (-0.5, 0.5),
    (-0.5, -0.5), (0.5, -0.5), (0.5, 0.5)."""
    squares = [square(Q) for Q in (Q2, Q3, Q4, Q1)]
    centres = [[-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5], [0.5, 0.5]]
    p = square(Q1)
    for k in range(4):
        p = p.affine_map(rotation(np.pi / 2))
        for j, S in enumerate(squares):
            assert p.equals(S) == (j == k)
        c, r = p.chebyshev_center()
        np.testing.assert_allclose(c, centres[k], atol=1e-12)
        assert r == pytest.approx(0.5)


def test_translation() -> None:
    """polytope_test.py, operations_test.polytope_translation_test: the first quadrant's
    square moved by (-1, 0) is the second quadrant's; moved back, the first's."""
    p = square(Q1).affine_map(np.eye(2), [-1.0, 0.0])
    assert p.equals(square(Q2))
    assert not p.equals(square(Q1))
    assert p.affine_map(np.eye(2), [1.0, 0.0]).equals(square(Q1))


def test_full_dimensional() -> None:
    """polytope_test.py, operations_test.polytope_full_dim_test: both squares are
    full-dimensional; the empty polytope and (A, b - 1e3) are not (the latter is empty)."""
    assert square(Q1).is_full_dimensional
    assert square(Q2).is_full_dimensional
    assert not Polytope.empty(2).is_full_dimensional
    shifted = Polytope(Q1[:, :2], Q1[:, 2] - 1e3)
    assert shifted.is_empty
    assert not shifted.is_full_dimensional


def test_intersect() -> None:
    """polytope_test.py, operations_test.polytope_intersect_test: the first two quadrants'
    squares meet in a set that is not full-dimensional; the second's with the centred square
    of half-width 0.5 is full-dimensional.

    DIFFERS (in part): ``polytope`` 0.2.5 also calls the first intersection empty
    (``is_empty`` true); it is the segment from (0, 0) to (0, 1), and icmpc says so."""
    p3 = square(Q1).intersect(square(Q2))
    assert not p3.is_full_dimensional
    assert not p3.is_empty
    assert same_points(p3.vertices, np.array([[0.0, 0.0], [0.0, 1.0]]))
    p4 = Polytope.from_box([-0.5, -0.5], [0.5, 0.5])
    p5 = square(Q2).intersect(p4)
    assert p4.is_full_dimensional and p5.is_full_dimensional
    assert p5.equals(Polytope.from_box([-0.5, 0.0], [0.0, 0.5]))


def test_contains_points() -> None:
    """polytope_test.py, operations_test.polytope_contains_test: (0.1, 0.3) is in the unit
    square, (2, 0) is not; of 16 points, 8 drawn in the square and 8 shifted down by 1 (x2 in
    [-1, 0)), exactly the first 8 are in."""
    p = square(Q1)
    assert p.contains([0.1, 0.3])
    assert not p.contains([2.0, 0.0])
    rng = np.random.default_rng(5)
    inside = rng.uniform(0.0, 1.0, size=(8, 2))
    below = rng.uniform(0.0, 1.0, size=(8, 2)) - [0.0, 1.0]
    below[:, 1] = np.minimum(below[:, 1], -1e-3)  # strictly below the square
    got = p.contains(np.vstack([below, inside]))
    np.testing.assert_array_equal(got, [False] * 8 + [True] * 8)


def test_contains_interval_closed_at_zero_tolerance() -> None:
    """polytope_test.py, operations_test.region_contains_test: of -1, 0, 0.5, 1, 2 the
    interval [0, 1] holds 0, 0.5 and 1 at the default tolerance, and the peer expects only
    0.5 at ``abs_tol=0``.

    DIFFERS: the peer tests A x < b at zero tolerance, an open set; icmpc's polytope is the
    closed set {x : F x <= g}, and at ``tol=0`` its boundary points 0 and 1 are in it."""
    P = Polytope(np.array([[1.0], [-1.0]]), np.array([1.0, 0.0]))
    x = np.array([[-1.0], [0.0], [0.5], [1.0], [2.0]])
    np.testing.assert_array_equal(P.contains(x), [False, True, True, True, False])
    np.testing.assert_array_equal(P.contains(x, tol=0.0), [False, True, True, True, False])
    assert not P.contains([1.0 + 1e-12], tol=0.0)


def test_is_inside_with_tolerance() -> None:
    """polytope_test.py, operations_test.is_inside_test: in the box [0, 1] x [0, 2], the
    boundary point (0, 1) is inside (also at tolerance 0.01); (2, 0) is outside at 0.01 and
    inside at 1.2 (the rows are unit rows, so the peer's ``abs_tol`` on b is icmpc's
    distance ``tol``)."""
    p = Polytope.from_box([0.0, 0.0], [1.0, 2.0])
    assert p.contains([0.0, 1.0])
    assert p.contains([0.0, 1.0], tol=0.01)
    assert not p.contains([2.0, 0.0])
    assert not p.contains([2.0, 0.0], tol=0.01)
    assert p.contains([2.0, 0.0], tol=1.2)


@pytest.mark.parametrize(
    "intervals", [[[0, 1]], [[0, 1], [0, 2]], [[-1, 2], [3, 5], [-5, -3]]], ids=["1d", "2d", "3d"]
)
def test_bounding_box_of_a_box(intervals: list[list[float]]) -> None:
    """polytope_test.py, test_bounding_box_to_polytope: the bounding box of a box is that
    box, for the peer's three boxes."""
    lo, hi = np.array(intervals, dtype=float).T
    B = Polytope.from_box(lo, hi)
    bb = B.bounding_box()
    assert bb.equals(B)
    np.testing.assert_allclose(bb.g[: len(lo)], hi, atol=1e-12)  # from qhull's vertices
    np.testing.assert_allclose(-bb.g[len(lo) :], lo, atol=1e-12)


def test_integral_points_of_convex_sets() -> None:
    """polytope_test.py, test_enumerate_integral_points (its convex cases, with icmpc's
    ``contains`` on the integer grid of the bounding box): the box [0.5, 1.5]^2 holds only
    (1, 1); the simplex conv{0, e1, e2, e3} holds exactly its four vertices."""

    def integral_points(P: Polytope) -> set[tuple[int, ...]]:
        bb = P.bounding_box()
        n = P.dim
        hi, lo = bb.g[:n], -bb.g[n:]
        # the box from qhull's vertices is exact to rounding: widen it by 1e-9 before rounding
        axes = [
            range(int(np.ceil(a - 1e-9)), int(np.floor(b + 1e-9)) + 1)
            for a, b in zip(lo, hi, strict=True)
        ]
        return {p for p in itertools.product(*axes) if P.contains(np.array(p, dtype=float))}

    assert integral_points(Polytope.from_box([0.5, 0.5], [1.5, 1.5])) == {(1, 1)}
    simplex = Polytope.from_vertices(np.vstack([np.zeros(3), np.eye(3)]))
    assert integral_points(simplex) == {(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)}


def test_reduce() -> None:
    """polytope_test.py, test_reduce: {x1 + 0.1 x2 <= 50, x1 + 0.1 x2 <= 50.5, x1 >= 40,
    0 <= x2 <= 1} reduced has the bounding box [40, 50] x [0, 1]; icmpc's minimal form also
    drops the looser parallel row (4 rows)."""
    a = np.array([[1.0, 0.1], [1.0, 0.1], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    b = np.array([50.0, 50.5, -40.0, 1.0, 0.0])
    M = Polytope(a, b).minimal()
    assert M.n_constraints == 4
    bb = M.bounding_box()
    np.testing.assert_allclose(bb.g[:2], [50.0, 1.0], atol=1e-7)
    np.testing.assert_allclose(-bb.g[2:], [40.0, 0.0], atol=1e-7)


def test_lp_of_an_unbounded_set() -> None:
    """polytope_test.py, test_lpsolve_solver_selection_scipy (example_1d): min x s.t.
    -x <= 1 is x = -1, so the support of {x >= -1} in the direction -1 is 1; in +1 it is
    infinite."""
    P = Polytope(np.array([[-1.0]]), np.array([1.0]))
    assert P.support([-1.0]) == pytest.approx(1.0)
    assert P.support([1.0]) == float("inf")


# --------------------------------------------------- tulip-control/polytope: projection_test.py
@pytest.mark.parametrize("method", ["fm", "vertex", "lp", "auto"])
def test_fourier_motzkin_square(method: str) -> None:
    """projection_test.py, test_fourier_motzkin_square: the square [1, 2]^2 projects onto
    either axis as [1, 2] (rows [-1], [1], offsets -1, 2)."""
    P = Polytope(np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]]), [-1, 2, -1, 2])
    for dims in ([0], [1]):
        Q = P.project(dims, method=method)  # type: ignore[arg-type]
        order = np.argsort(Q.F[:, 0])
        np.testing.assert_allclose(Q.F[order], [[-1.0], [1.0]], atol=1e-12)
        np.testing.assert_allclose(Q.g[order], [-1.0, 2.0], atol=1e-12)


@pytest.mark.parametrize("method", ["fm", "vertex", "lp", "auto"])
def test_fourier_motzkin_triangle(method: str) -> None:
    """projection_test.py, test_fourier_motzkin_triangle: the triangle {x2 >= 1, x1 + x2 <= 4,
    x2 <= x1} (vertices (1, 1), (3, 1), (2, 2)) projects onto x1 as [1, 3] and onto x2 as
    [1, 2]."""
    P = Polytope(np.array([[0.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]), [-1.0, 4.0, 0.0])
    for dims, want in (([0], [-1.0, 3.0]), ([1], [-1.0, 2.0])):
        Q = P.project(dims, method=method)  # type: ignore[arg-type]
        order = np.argsort(Q.F[:, 0])
        np.testing.assert_allclose(Q.F[order], [[-1.0], [1.0]], atol=1e-12)
        np.testing.assert_allclose(Q.g[order], want, atol=1e-12)


@pytest.mark.parametrize("method", ["fm", "vertex", "lp", "auto"])
def test_projection_of_a_cube_with_repeated_rows(method: str) -> None:
    """projection_test.py, test_projection_iterhull: the unit cube written with 12 rows (each
    facet twice, some with -0.0 entries) projects onto coordinates (2, 3) as the unit square
    with exactly 4 rows: [1, 0] <= 1, [0, -1] <= 0, [0, 1] <= 1, [-1, 0] <= 0."""
    A = np.array(
        [
            [1.0, -0.0, 0.0],
            [-0.0, -0.0, -1.0],
            [-0.0, 1.0, 0.0],
            [1.0, 0.0, -0.0],
            [-0.0, -1.0, -0.0],
            [-0.0, -0.0, 1.0],
            [-0.0, 0.0, -1.0],
            [-1.0, 0.0, 0.0],
            [-0.0, -1.0, 0.0],
            [-0.0, 1.0, -0.0],
            [-0.0, -0.0, 1.0],
            [-1.0, -0.0, -0.0],
        ]
    )
    b = np.array([1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0])
    Q = Polytope(A, b).project([1, 2], method=method)  # type: ignore[arg-type]
    want = {(1.0, 0.0, 1.0), (0.0, -1.0, 0.0), (0.0, 1.0, 1.0), (-1.0, 0.0, 0.0)}
    got = {tuple(np.round(np.append(f, h), 12) + 0.0) for f, h in zip(Q.F, Q.g, strict=True)}
    assert Q.n_constraints == 4
    assert got == want


# ----------------------------------------------------------------------------- pypoman
def test_halfspace_enumeration() -> None:
    """pypoman tests/test_duality.py, TestDuality.test_halfspace_enumeration: the hull of
    (1,0,0), (0,1,0), (1,1,0), (0,0,1), (0,1,1) has more than 4 and fewer than 10 facets;
    exactly the 5 facets found by brute force (each plane through three of the points with
    all points on one side), and its vertices are all five points."""
    pts = np.array([[1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [0, 1, 1]], dtype=float)
    planes = set()
    for i, j, k in itertools.combinations(range(5), 3):
        nrm = np.cross(pts[j] - pts[i], pts[k] - pts[i])
        if np.linalg.norm(nrm) < 1e-12:
            continue
        nrm = nrm / np.linalg.norm(nrm)
        s = (pts - pts[i]) @ nrm
        if np.all(s <= 1e-12) or np.all(s >= -1e-12):
            nrm = nrm if np.all(s <= 1e-12) else -nrm
            planes.add(tuple(np.round(np.append(nrm, nrm @ pts[i]), 9) + 0.0))
    P = Polytope.from_vertices(pts)
    assert 4 < P.n_constraints < 10
    assert P.n_constraints == len(planes) == 5
    got = {tuple(np.round(np.append(f, h), 9) + 0.0) for f, h in zip(P.F, P.g, strict=True)}
    assert got == planes
    assert same_points(P.vertices, pts)


def test_vertex_enumeration_12d() -> None:
    """pypoman tests/test_duality.py, TestDuality.test_vertex_enumeration: the 12-D
    polytope x >= 0 with four row sums <= 2, 1, 2, 2 and three column sums <= 1, 2, 3 has
    more than 50 and fewer than 500 vertices; exactly the 388 that brute force finds (all
    50,388 choices of 12 of the 19 rows, solved)."""
    A = np.vstack(
        [-np.eye(12), np.kron(np.eye(4), np.ones((1, 3))), np.kron(np.ones((1, 4)), np.eye(3))]
    )
    b = np.array([0.0] * 12 + [2, 1, 2, 2, 1, 2, 3])
    V = Polytope(A, b).vertices
    assert 50 < len(V) < 500
    W = brute_vertices(A, b)
    assert len(W) == 388
    assert same_points(V, W)


def test_convex_hull_drops_an_interior_point() -> None:
    """pypoman tests/test_duality.py, TestDuality.test_convex_hull: the unit square's corners
    and its centre have a hull of 4 vertices, the corners."""
    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]])
    P = Polytope.from_vertices(pts)
    assert len(P.vertices) == 4
    assert same_points(P.vertices, pts[:4])


def test_intersect_polygons() -> None:
    """pypoman tests/test_intersection.py, test_intersect_polygons and
    test_empty_polygon_intersection: unit squares offset by (0.5, 0.5) meet in a square of 4
    vertices ([0.5, 1]^2); offset by (10.5, 10.5), in nothing."""
    S = Polytope.from_box([0, 0], [1, 1])
    I1 = S.intersect(Polytope.from_box([0.5, 0.5], [1.5, 1.5]))
    assert len(I1.vertices) == 4
    assert I1.equals(Polytope.from_box([0.5, 0.5], [1.0, 1.0]))
    assert S.intersect(Polytope.from_box([10.5, 10.5], [11.5, 11.5])).is_empty


def test_lp_unbounded() -> None:
    """pypoman tests/test_lp.py, TestLP.test_solve_lp and test_unfeasible_lp: over
    {x1 <= 0, x2 <= 0}, max x1 is 0 (an optimum of shape (2,)); min x1 has no optimum.

    DIFFERS: pypoman raises ValueError for the unbounded LP; icmpc's support is +inf there
    (a value, not an error, so that unbounded sets can be reasoned about)."""
    P = Polytope(np.eye(2), np.zeros(2))
    assert P.support([1.0, 0.0]) == pytest.approx(0.0, abs=1e-12)
    assert P.support([-1.0, 0.0]) == float("inf")


def test_polygon_hull() -> None:
    """pypoman tests/test_polygon.py, test_compute_polygon_hull and
    test_compute_polygon_hull_offset: {B x <= c} with B = [[1, 0], [0, 1], [-1, 0],
    [0, -2]] has more than 3 and fewer than 30 vertices: for c = 1, the box
    [-1, 1] x [-0.5, 1]; for c = (1, 1, -0.1, 2), the box [0.1, 1] x [-1, 1]."""
    B = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -2.0]])
    for c, lo, hi in (
        (np.ones(4), [-1.0, -0.5], [1.0, 1.0]),
        (np.array([1.0, 1.0, -0.1, 2.0]), [0.1, -1.0], [1.0, 1.0]),
    ):
        P = Polytope(B, c)
        assert 3 < len(P.vertices) < 30
        assert P.equals(Polytope.from_box(lo, hi))


def test_polygon_hull_of_a_segment() -> None:
    """pypoman tests/test_polygon.py, test_compute_polygon_hull_empty: c = (1, 1, -1, 2), for
    which pypoman raises ValueError.

    DIFFERS: the set is not empty: x1 <= 1 and -x1 <= -1 make x1 = 1, with -1 <= x2 <= 1, the
    segment from (1, -1) to (1, 1). icmpc says so (nonempty, flat, two vertices); pypoman's
    polygon routine needs an interior point and reports the flat set as empty."""
    B = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -2.0]])
    P = Polytope(B, np.array([1.0, 1.0, -1.0, 2.0]))
    assert not P.is_empty
    assert not P.is_full_dimensional
    assert same_points(P.vertices, np.array([[1.0, -1.0], [1.0, 1.0]]))
    assert P.volume == 0.0


def test_chebyshev_centres() -> None:
    """pypoman tests/test_polyhedron.py: the centre of {x1 <= 0, x2 <= 0, -x1 <= 0, -2 x2 <=
    0} (the point 0) has shape (2,) (test_compute_chebyshev_center); the unit square's is
    (0.5, 0.5) (test_polygon_chebyshev_center); {x1 <= 0, -x1 <= -1} is empty and raises
    (test_chebyshev_center_empty)."""
    c, r = Polytope(
        np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -2.0]]), np.zeros(4)
    ).chebyshev_center()
    assert c.shape == (2,)
    np.testing.assert_allclose(c, [0.0, 0.0], atol=1e-12)
    assert r == pytest.approx(0.0, abs=1e-12)
    sq = Polytope(
        np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), [1.0, 0.0, 1.0, 0.0]
    )
    c, r = sq.chebyshev_center()
    np.testing.assert_allclose(c, [0.5, 0.5], atol=1e-12)
    assert r == pytest.approx(0.5)
    with pytest.raises(EmptySetError):
        Polytope(np.array([[1.0, 0.0], [-1.0, 0.0]]), [0.0, -1.0]).chebyshev_center()


def test_chebyshev_centre_of_an_unbounded_set() -> None:
    """pypoman tests/test_polyhedron.py, test_chebyshev_center_unbounded: {x1 <= 0, x2 <= 0},
    for which pypoman raises ValueError.

    DIFFERS (a design choice): icmpc returns a point of the set with an infinite radius,
    since balls of any size fit in it."""
    c, r = Polytope(np.eye(2), np.zeros(2)).chebyshev_center()
    assert r == float("inf")
    assert np.all(c <= 0.0)


@pytest.mark.parametrize("method", ["fm", "auto"])
def test_project_polytope_with_equality(method: str) -> None:
    """pypoman tests/test_projection.py, TestProjection.test_project_polytope: |x_i| <= 1 and
    sum x_i = 0 in R^10 (the equality as two inequalities) onto (x_1, x_2) has more than 3
    and fewer than 20 vertices; exactly the square [-1, 1]^2 (the other eight coordinates
    take any sum in [-8, 8], so every (x_1, x_2) of the square is reached)."""
    n = 10
    F = np.vstack([np.eye(n), -np.eye(n), np.ones((1, n)), -np.ones((1, n))])
    P = Polytope(F, np.concatenate([np.ones(2 * n), [0.0, 0.0]]))
    Q = P.project([0, 1], method=method)  # type: ignore[arg-type]
    assert 3 < len(Q.vertices) < 20
    assert Q.n_constraints == 4
    assert Q.equals(Polytope.from_box([-1, -1], [1, 1]), tol=1e-9)


def test_project_point_to_polygon() -> None:
    """pypoman tests/test_projection.py, TestProjection.test_project_point_to_polytope: the
    point (2.1, 1.9) onto the 12-gon inscribed in the unit circle (vertices at multiples of
    30 degrees) gives a point of shape (2,): the foot of the perpendicular on the edge from
    30 to 60 degrees (normal at 45 degrees, offset cos 15 degrees; the foot lies within the
    edge, 0.14 from its middle, whose half-length is sin 15 degrees = 0.26)."""
    th = np.arange(0, 2 * np.pi, np.pi / 6)
    P = Polytope.from_vertices(np.column_stack([np.cos(th), np.sin(th)]))
    p = np.array([2.1, 1.9])
    nrm = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])
    foot = p - (nrm @ p - np.cos(np.pi / 12)) * nrm
    x = P.project_point(p)
    assert x.shape == (2,)
    np.testing.assert_allclose(x, foot, atol=1e-7)
