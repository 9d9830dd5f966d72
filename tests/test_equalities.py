"""Equality constraints in a set (issue 20, item 5): ``Polytope.from_equalities`` and
``Polytope.affine_coordinates``, checked against computations that share no code with the set
core: scipy's ``linprog`` with the equalities as its own ``A_eq``, scipy's null space, the
cube's edges cut by a plane, and the area of a regular hexagon."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from icmpc import Polytope
from icmpc.errors import DimensionError, EmptySetError

CUBE = Polytope.from_box([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])


def support_eq(F, g, A_eq, b_eq, d):  # type: ignore[no-untyped-def]
    """max d^T x s.t. F x <= g, A_eq x = b_eq, by scipy's linprog (inf when unbounded)."""
    n = len(d)
    res = linprog(-np.asarray(d, dtype=float), A_ub=F, b_ub=g, A_eq=A_eq, b_eq=b_eq,
                  bounds=[(None, None)] * n, method="highs")  # fmt: skip
    if res.status == 3:
        return float("inf")
    assert res.status == 0, res.message
    return float(-res.fun)


def hexagon_by_edges() -> np.ndarray:
    """Where the plane x + y + z = 1.5 cuts the 12 edges of the unit cube."""
    pts = []
    for axis in range(3):
        for a, b in itertools.product((0.0, 1.0), repeat=2):
            fixed = [a, b]
            s = 1.5 - a - b  # the free coordinate
            if 0.0 <= s <= 1.0:
                p = [*fixed[:axis], s, *fixed[axis:]]
                pts.append(p)
    return np.unique(np.array(pts), axis=0)


def same_points(V: np.ndarray, W: np.ndarray, tol: float = 1e-9) -> bool:
    return V.shape == W.shape and all(
        float(np.min(np.max(np.abs(W - v), axis=1))) <= tol for v in V
    )


def test_hexagon_section_of_the_cube() -> None:
    """The cube cut by x + y + z = 1.5: the six points where the plane cuts its edges, flat
    (volume 0), holding its centre and not a point just off the plane; in its affine
    coordinates a regular hexagon of side sqrt(2)/2, area 3 sqrt(3) / 4."""
    P = Polytope.from_equalities([[1.0, 1.0, 1.0]], [1.5], CUBE.F, CUBE.g)
    H = hexagon_by_edges()
    assert len(H) == 6
    assert same_points(P.vertices, H)
    assert not P.is_full_dimensional and not P.is_empty
    assert P.volume == 0.0
    assert P.contains([0.5, 0.5, 0.5])
    assert not P.contains([0.5, 0.5, 0.5 + 1e-6])
    x0, N, Q = P.affine_coordinates()
    assert N.shape == (3, 2)
    np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(np.ones(3) @ N, 0.0, atol=1e-12)
    assert float(np.sum(x0)) == pytest.approx(1.5)
    assert Q.is_full_dimensional
    assert Q.volume == pytest.approx(3 * np.sqrt(3) / 4, rel=1e-12)
    assert same_points(x0 + Q.vertices @ N.T, H)


@pytest.mark.parametrize("method", ["fm", "vertex", "lp", "auto"])
def test_projection_of_a_set_with_an_equality(method: str) -> None:
    """The hexagon projected onto (x, y): the hull of its projected edge points (scipy's
    ConvexHull), i.e. 0 <= x, y <= 1 and 0.5 <= x + y <= 1.5, six vertices."""
    P = Polytope.from_equalities([[1.0, 1.0, 1.0]], [1.5], CUBE.F, CUBE.g)
    Q = P.project([0, 1], method=method)  # type: ignore[arg-type]
    H = hexagon_by_edges()[:, :2]
    assert same_points(Q.vertices, H[ConvexHull(H).vertices])
    assert Q.n_constraints == 6


@pytest.mark.parametrize("method", ["fm", "auto"])
def test_projection_with_equality_against_linprog(method: str) -> None:
    """|x_i| <= 1 and x_1 + ... + x_4 = 0 projected onto (x_1, x_2, x_3) is
    {|x_i| <= 1, |x_1 + x_2 + x_3| <= 1}: the same support as linprog's with the equality as
    its A_eq, in 30 random directions."""
    n = 4
    B = Polytope.from_box(-np.ones(n), np.ones(n))
    P = Polytope.from_equalities(np.ones((1, n)), [0.0], B.F, B.g)
    Q = P.project([0, 1, 2], method=method)  # type: ignore[arg-type]
    want = Polytope(
        np.vstack([np.eye(3), -np.eye(3), np.ones((1, 3)), -np.ones((1, 3))]), np.ones(8)
    )
    assert Q.equals(want, tol=1e-9)
    rng = np.random.default_rng(1)
    for d in rng.normal(size=(30, 3)):
        dx = np.concatenate([d, [0.0]])
        h = support_eq(np.asarray(B.F), np.asarray(B.g), np.ones((1, n)), [0.0], dx)
        assert float(Q.support(d)) == pytest.approx(h, abs=1e-9)


def test_two_equalities_in_4d_against_linprog() -> None:
    """Two equalities on the box [-1, 2]^4: a 2-D set; its affine coordinates have 2
    orthonormal directions spanning scipy's null space of A_eq, and its support equals
    linprog's (with A_eq) in 30 random directions."""
    A_eq = np.array([[1.0, -1.0, 0.5, 0.0], [0.0, 1.0, 1.0, -1.0]])
    b_eq = np.array([0.3, 0.2])
    B = Polytope.from_box(-np.ones(4), 2 * np.ones(4))
    P = Polytope.from_equalities(A_eq, b_eq, B.F, B.g)
    x0, N, Q = P.affine_coordinates()
    assert N.shape == (4, 2)
    Z = null_space(A_eq)
    np.testing.assert_allclose(N @ N.T, Z @ Z.T, atol=1e-10)  # the same subspace
    np.testing.assert_allclose(A_eq @ x0, b_eq, atol=1e-12)
    rng = np.random.default_rng(2)
    for d in rng.normal(size=(30, 4)):
        h = support_eq(np.asarray(B.F), np.asarray(B.g), A_eq, b_eq, d)
        assert float(P.support(d)) == pytest.approx(h, abs=1e-9)
        # and in its coordinates: h_P(d) = d^T x0 + h_Q(N^T d)
        assert float(d @ x0 + Q.support(N.T @ d)) == pytest.approx(h, abs=1e-9)


def test_affine_subspace() -> None:
    """Equalities alone: the plane x + y + z = 1.5 is nonempty and unbounded; its affine
    coordinates are a point on it, a basis of scipy's null space and the whole plane."""
    P = Polytope.from_equalities([[1.0, 1.0, 1.0]], [1.5])
    assert not P.is_empty and not P.is_bounded
    assert P.contains([1.5, 0.0, 0.0]) and not P.contains([1.0, 0.0, 0.0])
    x0, N, Q = P.affine_coordinates()
    assert float(np.sum(x0)) == pytest.approx(1.5)
    Z = null_space(np.ones((1, 3)))
    np.testing.assert_allclose(N @ N.T, Z @ Z.T, atol=1e-10)
    assert Q.dim == 2 and Q.is_whole


def test_inconsistent_equalities_give_the_empty_set() -> None:
    """x + y = 1 and 2 x + 2 y = 3 have no common point: the set is empty (also with a
    box), and affine_coordinates says so."""
    A_eq, b_eq = [[1.0, 1.0], [2.0, 2.0]], [1.0, 3.0]
    assert Polytope.from_equalities(A_eq, b_eq).is_empty
    box = Polytope.from_box([-5, -5], [5, 5])
    P = Polytope.from_equalities(A_eq, b_eq, box.F, box.g)
    assert P.is_empty
    with pytest.raises(EmptySetError):
        P.affine_coordinates()


def test_full_dimensional_affine_coordinates() -> None:
    """A full-dimensional set: N = I, and Q is the set moved by -x0."""
    x0, N, Q = CUBE.affine_coordinates()
    np.testing.assert_array_equal(N, np.eye(3))
    assert Q.affine_map(np.eye(3), x0).equals(CUBE)


@pytest.mark.parametrize(
    "args, match",
    [
        (([[1.0, 1.0]], [1.0, 2.0]), "b_eq has 2 entries"),
        (([[1.0, 1.0]], [1.0], [[1.0, 0.0]], None), "F and g together"),
        (([[1.0, 1.0]], [1.0], [[1.0, 0.0, 0.0]], [1.0]), "F has 3 columns"),
        (([[1.0, 1.0]], [1.0], [[1.0, 0.0]], [1.0, 2.0]), "g has 2 entries"),
        (([[np.nan, 1.0]], [1.0]), "NaN"),
    ],
)
def test_bad_inputs(args: tuple[object, ...], match: str) -> None:
    with pytest.raises(DimensionError, match=match):
        Polytope.from_equalities(*args)  # type: ignore[arg-type]


def test_single_point_affine_coordinates() -> None:
    """Two equalities in the plane meeting in (1, 2): k = 0, N without columns, x0 the point,
    and Q the set itself (a polytope needs a coordinate)."""
    box = Polytope.from_box([-5, -5], [5, 5])
    P = Polytope.from_equalities([[1.0, 1.0], [1.0, -1.0]], [3.0, -1.0], box.F, box.g)
    x0, N, Q = P.affine_coordinates()
    assert N.shape == (2, 0)
    np.testing.assert_allclose(x0, [1.0, 2.0], atol=1e-9)
    assert Q is P
    assert same_points(P.vertices, np.array([[1.0, 2.0]]))
