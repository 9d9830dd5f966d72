"""Polytope.project_bounds: an inner and an outer polytope of a projection from a budget of
support LPs, checked against scipy's linprog (tests/lpcheck.py) and brute-force vertex
enumeration, never against the set core's own projection.

- inner: each of its vertices has a nonempty fiber (an LP with the kept coordinates fixed);
- outer: each of its rows bounds the set's support along its normal (an LP over the set);
- the exact projection's volume (the hull of the brute-force vertices' images, scipy's
  qhull) lies between the two volumes, and equals them when ``exact`` is claimed;
- error paths: a budget below the axis directions, bad dims, an unbounded set.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

from icmpc import DimensionError, Polytope, UnboundedSetError
from icmpc.polytope import ProjectionBounds
from tests.lpcheck import brute_vertices, lp_max


def fiber_nonempty(F: np.ndarray, g: np.ndarray, keep: list[int], y: np.ndarray) -> bool:
    n = F.shape[1]
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    lo[keep] = hi[keep] = y
    tol = 1e-7 * np.maximum(1.0, np.abs(g))
    res = linprog(
        np.zeros(n),
        A_ub=F,
        b_ub=g + tol,
        bounds=list(zip(lo, hi, strict=True)),
        method="highs",
    )
    return bool(res.status == 0)


def check(
    P: Polytope, keep: list[int], b: ProjectionBounds, points: np.ndarray | None = None
) -> None:
    """The claims above; ``points``: the set's vertices when known (else brute force)."""
    F, g = np.asarray(P.F), np.asarray(P.g)
    for y in b.inner.vertices:
        assert fiber_nonempty(F, g, keep, y), y
    V = brute_vertices(F, g) if points is None else points
    ext = float(np.max(np.abs(V)))
    for d, h in zip(b.outer.F, b.outer.g, strict=True):
        c = np.zeros(F.shape[1])
        c[keep] = d
        assert lp_max(c, F, g) <= h + 1e-9 * max(1.0, ext), d
    v_in, v_out = b.volume
    v = float(ConvexHull(V[:, keep]).volume)
    assert v_in <= v * (1 + 1e-9) and v <= v_out * (1 + 1e-9), (v_in, v, v_out)
    if b.exact:
        assert v_in == pytest.approx(v, rel=1e-6) and v_out == pytest.approx(v, rel=1e-6)


def random_polytope(seed: int, n: int, m: int, scale: float) -> Polytope:
    """m random halfspaces around the origin, boxed in [-scale, scale]^n (bounded)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(m, n))
    A /= np.linalg.norm(A, axis=1)[:, None]
    g = rng.uniform(0.3, 1.0, m) * scale
    box = np.vstack([np.eye(n), -np.eye(n)])
    return Polytope(np.vstack([A, box]), np.r_[g, np.full(2 * n, scale)])


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(3, 5),
    m=st.integers(4, 9),
    k=st.integers(2, 3),
    budget=st.integers(6, 80),
    scale=st.sampled_from([1e-3, 1.0, 1e3]),
)
def test_bounds_enclose_the_projection(seed, n, m, k, budget, scale):
    P = random_polytope(seed, n, m, scale)
    keep = sorted(np.random.default_rng(seed + 1).choice(n, size=k, replace=False).tolist())
    if budget < 2 * k:
        budget = 2 * k
    b = P.project_bounds(keep, max_lps=budget)
    assert b.lps <= budget
    check(P, keep, b)


@pytest.mark.parametrize("keep", [[0, 1], [0, 2, 3], [3, 1]])
def test_a_large_budget_gives_the_exact_projection(keep):
    """A set with few projected vertices: the convex-hull method finishes and says so."""
    n = 4
    F = np.vstack([np.eye(n), -np.eye(n), np.ones((1, n)), -np.ones((1, n))])
    g = np.r_[np.ones(2 * n), 1.5, 1.5]
    P = Polytope(F, g)
    b = P.project_bounds(keep, max_lps=500)
    assert b.exact and b.lps < 500
    assert b.outer is b.inner
    check(P, keep, b)


def test_more_lps_narrow_the_interval():
    """The hull of 150 points on the sphere in R^5: its projection is the hull of the
    projected points (scipy's qhull gives the exact volume; 45 vertices): the interval
    narrows with the budget, and the largest budget finishes the exact projection."""
    rng = np.random.default_rng(7)
    pts = rng.normal(size=(150, 5))
    pts /= np.linalg.norm(pts, axis=1)[:, None]
    P = Polytope.from_vertices(pts)
    gaps = []
    for budget in (10, 20, 40, 80, 400):
        b = P.project_bounds([0, 3, 4], max_lps=budget)
        v_in, v_out = b.volume
        gaps.append(v_out - v_in)
        check(P, [0, 3, 4], b, points=pts)
    assert gaps[0] > gaps[1] > gaps[2] > gaps[3] > 0
    assert b.exact and b.lps < 400 and gaps[4] == 0


def test_error_paths():
    P = Polytope.from_box([-1, -1, -1], [1, 1, 1])
    with pytest.raises(DimensionError, match="at least 4"):
        P.project_bounds([0, 1], max_lps=3)
    with pytest.raises(DimensionError, match="distinct indices"):
        P.project_bounds([0, 0], max_lps=10)
    with pytest.raises(DimensionError, match="sequence"):
        P.project_bounds("01", max_lps=10)  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match="max_lps"):
        P.project_bounds([0, 1], max_lps=0)
    half = Polytope(np.array([[1.0, 0.0, 0.0]]), np.array([1.0]))
    with pytest.raises(UnboundedSetError):
        half.project_bounds([0, 1], max_lps=10)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(2, 5),
    m=st.integers(8, 30),
    scale=st.sampled_from([1e-3, 1.0, 1e3]),
)
def test_cold_support_lps_are_solve_lps_whatever_the_order(seed, n, m, scale):
    """SupportLP(warm=False), as inner_controllable_sets uses it: each direction's point is
    the one solve_lp returns on the same LP, bit for bit, and the order of the directions
    does not matter (each is solved from scratch); its value agrees with scipy's linprog
    (an independent solver) to a tolerance relative to the scale."""
    from icmpc._lp import SupportLP, solve_lp

    P = random_polytope(seed, n, m, scale)
    keep = list(range(n - 1)) if n > 2 else [0, 1]
    dirs = np.random.default_rng(seed).normal(size=(12, len(keep)))
    a = SupportLP(P.F, P.g, keep, warm=False)
    b = SupportLP(P.F, P.g, keep, warm=False)
    forward = [a(d) for d in dirs]
    backward = [b(d) for d in dirs[::-1]][::-1]
    for d, (x, h), (xb, hb) in zip(dirs, forward, backward, strict=True):
        c = np.zeros(n)
        c[keep] = d
        ref = solve_lp(-c, P.F, P.g)
        assert ref.x is not None
        assert np.array_equal(x, ref.x[keep]) and np.array_equal(x, xb) and h == hb
        scipy = linprog(-c, A_ub=P.F, b_ub=P.g, bounds=(None, None), method="highs")
        assert abs(h - (-scipy.fun)) <= 1e-7 * scale * (1 + np.abs(d).sum())
