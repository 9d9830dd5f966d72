"""Interpolation control on the boundary of C_N (issue: reliability, part 1).

Every state of C_N, its boundary included, must be accepted by every IC variant; the input
must lie in U exactly (no excess beyond 1e-12); the successor's c must not exceed c (1e-9,
nominal); and the same state must give the same input whatever the controller solved before.
The boundary points are computed here, independently of the set code: vertices by brute-force
enumeration of the facet rows (tests/lpcheck.py), edge midpoints from the vertices on each
facet, random boundary points by scaling random directions with the facet rows."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from icmpc.control import ImprovedInterpolationControl, InterpolationControl, design_ic
from icmpc.models import polytopic_error_model, seed_constraints, straight_line_error_model

from .lpcheck import brute_vertices, normalized

X, U = seed_constraints()
A, B = straight_line_error_model(1.0, 0.1)
U_MAX = 1.0


@pytest.fixture(scope="module")
def nominal():
    return design_ic(A, B, X, U, N=60)


@pytest.fixture(scope="module")
def robust():
    As, Bs = polytopic_error_model(0.8, 1.0, 0.1)
    return design_ic(As, Bs, X, U, N=30)


@pytest.fixture(scope="module")
def nominal10():
    return design_ic(A, B, X, U, N=10)


def boundary_points(F: np.ndarray, g: np.ndarray, k: int, seed: int) -> dict[str, np.ndarray]:
    """Vertices, edge midpoints and k random points of the boundary of {F x <= g} (2-D)."""
    Fn, gn = normalized(F, g)
    V = brute_vertices(Fn, gn)
    mids = []
    for j in range(len(gn)):
        on = V[np.abs(V @ Fn[j] - gn[j]) <= 1e-7 * gn[j]]
        if len(on) >= 2:
            # the two extreme vertices of facet j (along the facet's direction)
            t = on @ np.array([-Fn[j, 1], Fn[j, 0]])
            mids.append(0.5 * (on[np.argmin(t)] + on[np.argmax(t)]))
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(k, 2))
    rand = d / np.max(d @ (Fn / gn[:, None]).T, axis=1)[:, None]  # gauge exactly 1
    return {"vertices": V, "midpoints": np.array(mids), "random": rand}


def ic_c_linprog(x: np.ndarray, FN, gN, Fo, go) -> float:
    """c* of Algorithm 1's LP, written here and solved by scipy's linprog."""
    Fo_, go_ = normalized(Fo, go)
    if np.all(Fo_ @ x <= go_ * (1 + 1e-9)):
        return 0.0
    A_ub = np.vstack([np.hstack([FN, -gN[:, None]]), np.hstack([-Fo_, go_[:, None]])])
    b_ub = np.concatenate([np.zeros(len(gN)), go_ - Fo_ @ x])
    res = linprog([0, 0, 1], A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * 2 + [(0, 1)])
    assert res.status == 0, res.message
    return float(res.fun)


def _controllers(d, which: str):
    if which == "nominal":
        return InterpolationControl.from_design(d)
    return ImprovedInterpolationControl.from_design(d, variant=which)  # lifted | minkowski


CASES = [("nominal", "nominal"), ("robust", "nominal"), ("nominal10", "lifted")]
CASES += [("nominal10", "minkowski")]


@pytest.mark.parametrize(("design", "variant"), CASES)
def test_every_boundary_state_is_accepted_and_inputs_stay_in_U(design, variant, request):
    d = request.getfixturevalue(design)
    F, g = np.asarray(d.C_N.F), np.asarray(d.C_N.g)
    pts = boundary_points(F, g, 200, seed=11)
    assert len(pts["vertices"]) == len(d.C_N.vertices)  # brute force finds the same count
    ctrl = _controllers(d, variant)
    for kind, P in pts.items():
        for x in P:
            r = ctrl.control(x)  # raises InfeasibleError on a rejection
            assert np.all(np.isfinite(r.u)), (kind, x)
            assert np.max(np.abs(r.u)) <= U_MAX + 1e-12, (kind, x, r.u)
            assert 0.0 <= r.c <= 1.0 + 1e-12, (kind, x, r.c)


def test_nominal_successor_c_never_exceeds_c_on_the_boundary(nominal):
    d = nominal
    F, g = np.asarray(d.C_N.F), np.asarray(d.C_N.g)
    FN, gN = normalized(F, g)
    Fo, go = np.asarray(d.Omega.F), np.asarray(d.Omega.g)
    ctrl = InterpolationControl.from_design(d)
    pts = boundary_points(F, g, 100, seed=12)
    worst = -np.inf
    for P in pts.values():
        for x in P:
            r = ctrl.control(x)
            xp = A @ x + B @ r.u
            c_next = InterpolationControl.from_design(d).control(xp).c  # a fresh controller
            worst = max(worst, c_next - r.c)
    assert worst <= 1e-9, worst
    # the controller's c is the LP's c*, cross-checked with linprog on a subset
    for x in pts["random"][:25]:
        assert ctrl.control(x).c == pytest.approx(ic_c_linprog(x, FN, gN, Fo, go), abs=1e-8)


@pytest.mark.parametrize(("design", "variant"), CASES)
def test_same_state_same_input_whatever_was_solved_before(design, variant, request):
    d = request.getfixturevalue(design)
    F, g = np.asarray(d.C_N.F), np.asarray(d.C_N.g)
    pts = boundary_points(F, g, 60, seed=13)
    states = np.vstack([pts["vertices"], pts["midpoints"], pts["random"]])
    rng = np.random.default_rng(14)
    inner = states * rng.uniform(0.3, 1.0, size=(len(states), 1))  # states inside, to mix in
    states = np.vstack([states, inner])
    first = _controllers(d, variant)
    ref = np.array([first.control(x).u for x in states])
    other = _controllers(d, variant)
    order = rng.permutation(len(states))
    for i in order:
        other.control(inner[rng.integers(len(inner))])  # some other history in between
        u = other.control(states[i]).u
        np.testing.assert_allclose(u, ref[i], atol=1e-9, rtol=0)


@pytest.mark.parametrize(("design", "variant"), [("nominal", "nominal"), ("nominal10", "lifted")])
def test_closed_loops_from_just_inside_the_boundary(design, variant, request):
    """Starts at gauge 1 - 1e-9: u in U exactly, c never increases (1e-9), X never left."""
    d = request.getfixturevalue(design)
    F, g = np.asarray(d.C_N.F), np.asarray(d.C_N.g)
    starts = boundary_points(F, g, 120, seed=15)["random"] * (1 - 1e-9)
    ctrl = _controllers(d, variant)
    rng = np.random.default_rng(16)
    for i in rng.permutation(len(starts)):
        x = starts[i]
        c_prev = np.inf
        for _ in range(25):
            r = ctrl.control(x)
            assert np.max(np.abs(r.u)) <= U_MAX + 1e-12
            assert r.c <= c_prev + 1e-9, (starts[i], r.c, c_prev)
            c_prev = r.c
            x = A @ x + B @ r.u
            assert np.all(np.abs(x) <= 5.0 + 1e-9)


def test_minkowski_control_lqr_tie_break_is_history_free(nominal10):
    """Minkowski control's 'lqr' tie-break (a strictly convex QP) gives a unique input."""
    from icmpc.control import MinkowskiControl

    d = nominal10
    mk1 = MinkowskiControl(A, B, d.C_N, U, K=d.K)
    mk2 = MinkowskiControl(A, B, d.C_N, U, K=d.K)
    pts = boundary_points(np.asarray(d.C_N.F), np.asarray(d.C_N.g), 80, seed=17)["random"]
    pts = np.vstack([pts, 0.5 * pts])
    ref = np.array([mk1.control(x).u for x in pts])
    for i in np.random.default_rng(18).permutation(len(pts)):
        u = mk2.control(pts[i]).u
        assert np.max(np.abs(u)) <= U_MAX + 1e-12
        np.testing.assert_allclose(u, ref[i], atol=1e-9, rtol=0)


def test_the_boundary_fallbacks_of_the_improved_ic(nominal10):
    """The points used when both solvers fail on the boundary: the gauge of a vertex of C_N
    in the implicit C_N is 1, and some admissible input keeps it in C_N (successor gauge
    <= 1), both by HiGHS LPs; outside, the gauge names the excess."""
    d = nominal10
    lifted = ImprovedInterpolationControl.from_design(d, variant="lifted")
    mink = ImprovedInterpolationControl.from_design(d, variant="minkowski")
    for v in d.C_N.vertices:
        gam, V = lifted._gauge(v)
        assert gam == pytest.approx(1.0, abs=1e-7) and V.shape == (d.N,)
        gs, zz = mink._successor_gauge(v)
        assert gs <= 1.0 + 1e-7 and abs(zz[0]) <= 1.0 + 1e-9
    gam, _ = lifted._gauge(1.5 * d.C_N.vertices[0])
    assert gam == pytest.approx(1.5, rel=1e-6)
