"""The explicit IC's plain-float fast path (grid point location) against its reference path
(the max over the simplices' planes and the barycentric check, reached with a list input):
the same c, u and split on random states of C_N, on the vertices and edges of the regions
and on the boundaries of C_N and Omega; the fast path is really taken in the interior, and
it hands the states it cannot certify (outside the grid, outside C_N, NaN) to the
reference path, whose errors are unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from icmpc import DimensionError, InfeasibleError
from icmpc.control import (
    ExplicitInterpolationControl,
    InterpolationControl,
    design_ic,
    design_tracking_ic,
)
from icmpc.models import (
    polytopic_error_model,
    reference_range,
    seed_constraints,
    straight_line_error_model,
    tracking_model,
)
from icmpc.references import StraightLine

from .test_explicit_ic import states

X, U = seed_constraints()
A, B = straight_line_error_model(1.0, 0.1)


@pytest.fixture(scope="module", params=["nominal", "robust", "tracking"])
def explicit(request):
    if request.param == "nominal":
        d = design_ic(A, B, X, U, N=60)
    elif request.param == "robust":
        As, Bs = polytopic_error_model(0.8, 1.0, 0.1)
        d = design_ic(As, Bs, X, U, N=60)
    else:
        m = tracking_model(reference_range(StraightLine(speed=1.0)), omega_bounds=(-0.5, 0.5))
        d = design_tracking_ic(m, N=8, directions=80)
    return d, ExplicitInterpolationControl.from_design(d)


def same(r_fast, r_ref, tol: float = 1e-12) -> None:
    """The same result. ``tol``: for u and the split; in 3-D the reference path may take a
    neighbouring simplex whose barycentrics are >= -1e-9 (not >= 0) at a region's boundary,
    whose plane and split differ by ~1e-8 (the caller then checks c against the LP)."""
    assert r_fast.c == pytest.approx(r_ref.c, abs=tol)
    np.testing.assert_allclose(r_fast.u, r_ref.u, atol=tol, rtol=0)
    np.testing.assert_allclose(r_fast.r_v, r_ref.r_v, atol=tol, rtol=0)
    np.testing.assert_allclose(r_fast.r_o, r_ref.r_o, atol=tol, rtol=0)
    np.testing.assert_allclose(r_fast.r_v + r_fast.r_o, r_ref.r_v + r_ref.r_o, atol=1e-12)
    assert r_fast.status == r_ref.status == "optimal"
    assert r_fast.u.dtype == np.float64 and r_fast.u.shape == r_ref.u.shape


def test_fast_path_equals_the_reference_path(explicit):
    d, ex = explicit
    assert ex._fast is not None
    pts = states(d, 3000, seed=11)
    # the regions' own vertices and edge midpoints (ties between regions, to rounding)
    P = np.vstack([ex.C_N.vertices, ex.Omega.vertices])
    simp = ex._part.simplices[:: max(1, ex.n_regions // 60)]
    edges = [(P[s[0]] + P[s[1]]) / 2 for s in simp] + [P[s].mean(axis=0) for s in simp]
    fast = checked = 0
    lp = InterpolationControl.from_design(d)
    tol = 1e-12 if ex.n == 2 else 1e-7
    for x in [*pts, *edges, *P]:
        x = np.ascontiguousarray(x, dtype=float)
        fast += ex._fast(x, 0.0) is not None
        r_fast, r_ref = ex.control(x), ex.control(x.tolist())
        same(r_fast, r_ref, tol)
        if abs(r_fast.c - r_ref.c) > 1e-12:  # 3-D, the boundary of a region: the LP decides
            assert r_fast.c == pytest.approx(lp.control(x).c, abs=1e-9)
            checked += 1
    # the interior goes the fast way (the rest: boundaries and edges, by design)
    assert fast >= 0.6 * len(pts), (fast, len(pts))
    assert checked <= 0.05 * len(pts)


def test_fast_path_hands_over_what_it_cannot_certify(explicit):
    _d, ex = explicit
    n = ex.n
    far = np.full(n, 50.0)
    assert ex._fast(far, 0.0) is None
    with pytest.raises(InfeasibleError, match=r"gauge is \d"):
        ex.control(far)
    # just outside C_N, inside the grid: rejected with the gauge, as the reference path does
    v = ex.C_N.vertices[0] * (1 + 1e-6)
    assert ex._fast(v, 0.0) is None
    with pytest.raises(InfeasibleError, match=r"gauge is 1\.0"):
        ex.control(v)
    for bad in (np.full(n, np.nan), np.array([np.inf, *([0.0] * (n - 1))])):
        assert ex._fast(bad, 0.0) is None
        with pytest.raises(DimensionError, match="NaN or inf"):
            ex.control(bad)
    # a state in Omega: u = K x, c = 0, the split (0, x), on both paths
    x = 0.5 * ex.Omega.vertices[0]
    r = ex.control(x)
    assert r.c == 0.0 and np.all(r.r_v == 0.0)
    np.testing.assert_array_equal(r.r_o, x)
    same(r, ex.control(x.tolist()))
    # the result does not alias the input
    r.r_o[0] += 1.0
    assert x[0] == 0.5 * ex.Omega.vertices[0][0]


def test_results_are_fresh_arrays(explicit):
    _d, ex = explicit
    P = np.vstack([ex.C_N.vertices, ex.Omega.vertices])
    x = P[ex._part.simplices[3]].mean(axis=0)
    assert ex._fast(x, 0.0) is not None
    r1, r2 = ex.control(x), ex.control(x)
    assert r1.u is not r2.u and r1.r_v is not r2.r_v
    r1.u[0] += 1.0
    assert r2.u[0] != r1.u[0]
