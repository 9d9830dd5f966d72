"""The tracking IC (issue 7): robust IC on the robot-frame error model, both inputs, on the
nonlinear unicycle along the line and the circle.

- The sets are certified by LPs written here (tests/lpcheck.py): Omega is robustly invariant
  under u = K x with K x in U, and every vertex of each inner C_k is robustly steered into
  C_{k-1} by one admissible input (the W margin included); the C_k are nested.
- Closed loops from random starts in C_N on the exact unicycle: the error never leaves X,
  v and omega never leave their bounds (1e-9), c never increases (1e-9), and the full error
  (along-track included) ends below 1e-2."""

from __future__ import annotations

import os

import numpy as np
import pytest

from icmpc import InfeasibleError
from icmpc.control import InterpolationControl, design_tracking_ic, dlqr
from icmpc.models import pose_from_error, reference_range, tracking_model
from icmpc.references import Circle, FigureEight, StraightLine
from icmpc.sets import inner_controllable_sets, lqr_invariant_set
from icmpc.simulate import simulate_tracking

from .lpcheck import autonomous_violation, controlled_step_violation, lp_max, normalized

#: random starts per reference (ICMPC_TRACKING_STARTS=1000 for the issue's full check; the
#: default keeps `make test` short)
STARTS = max(21, int(os.environ.get("ICMPC_TRACKING_STARTS", "40")))

#: reference, turn-rate bounds, error box (the figure eight's one robust design needs a
#: smaller box and less turn-rate authority: params.yaml's ic_tracking)
REFS = {
    "line": (StraightLine(speed=1.0), (-0.5, 0.5), (1.0, 1.0, 1.0)),
    "circle": (Circle(radius=2.0, speed=0.5), (-0.25, 0.75), (1.0, 1.0, 1.0)),
    "figure_eight": (FigureEight(size=2.0, period=40.0), (-0.6981, 0.6981), (0.5, 0.5, 0.5)),
}


@pytest.fixture(scope="module", params=list(REFS))
def setup(request):
    ref, wb, em = REFS[request.param]
    m = tracking_model(reference_range(ref), dt=0.1, omega_bounds=wb, e_max=em)
    d = design_tracking_ic(m, N=20)
    return request.param, ref, m, d


def w_margin(F: np.ndarray, w_max: np.ndarray) -> np.ndarray:
    """max over the box W of F_j w (rows F_j)."""
    return np.abs(F) @ w_max


@pytest.mark.parametrize("name", list(REFS))
def test_sets_are_certified_by_lps(name):
    ref, wb, em = REFS[name]
    m = tracking_model(reference_range(ref), dt=0.1, omega_bounds=wb, e_max=em)
    K = dlqr(sum(m.A) / 4, sum(m.B) / 4, np.diag([1.0, 1.0, 0.5]), 0.1 * np.eye(2))
    Om = lqr_invariant_set(m.A, m.B, K, m.X, m.U, m.W, m.D)
    Fo, go = normalized(np.asarray(Om.F), np.asarray(Om.g))
    Acl = [A + B @ K for A, B in zip(m.A, m.B, strict=True)]
    assert autonomous_violation(Fo, go, Acl, w_margin(Fo, m.w_max)) <= 1e-9
    lo, hi = m.U.vertices.min(axis=0), m.U.vertices.max(axis=0)
    for i in range(2):  # K x in U on Omega: max and min of each input by linprog
        assert lp_max(K[i], Fo, go) <= hi[i] + 1e-9
        assert -lp_max(-K[i], Fo, go) >= lo[i] - 1e-9
    Fu = np.vstack([np.eye(2), -np.eye(2)])
    gu = np.concatenate([hi, -lo])
    sets = inner_controllable_sets(m.A, m.B, m.X, m.U, Om, 6, m.W, m.D, directions=60)
    for k in range(1, len(sets)):
        F1, g1 = normalized(np.asarray(sets[k - 1].F), np.asarray(sets[k - 1].g))
        V = sets[k].vertices
        viol = controlled_step_violation(V, F1, g1, m.A, m.B, Fu, gu, w_margin(F1, m.w_max))
        assert viol <= 1e-9, (k, viol)
        Fk, gk = normalized(np.asarray(sets[k].F), np.asarray(sets[k].g))
        assert np.all(sets[k - 1].vertices @ Fk.T <= gk + 1e-9)  # nested
        assert np.all(np.abs(V) <= m.e_max + 1e-9)  # inside X
    assert sets[-1].volume > 1.5 * sets[0].volume  # the approximation does grow


def _pose_from_error(ref, e: np.ndarray) -> np.ndarray:
    return pose_from_error(ref.sample(0.0).pose[0], e)


def test_closed_loops_on_the_unicycle(setup):
    name, ref, m, d = setup
    rng = np.random.default_rng(7)
    C = d.C_N
    V = C.vertices
    starts = []
    k = STARTS - 20
    while len(starts) < k:  # uniform in C_N (rejection), plus near-vertex starts
        x = rng.uniform(-m.e_max, m.e_max)
        if C.contains(x, tol=-1e-9):
            starts.append(x)
    starts += [0.999 * V[i] for i in rng.choice(len(V), 20, replace=False)]
    c0 = []
    for e0 in starts:
        ic = InterpolationControl.from_design(d)  # a fresh controller per start
        tr = simulate_tracking(ic, ref, _pose_from_error(ref, e0), 250, m.dt, model=m)
        assert tr.c is not None
        c0.append(tr.c[0])
        assert np.all(np.abs(tr.error) <= m.e_max + 1e-9), name
        assert np.all(tr.u[:, 0] >= m.v_bounds[0] - 1e-9) and np.all(
            tr.u[:, 0] <= m.v_bounds[1] + 1e-9
        )
        w0, w1 = m.omega_bounds
        assert np.all(tr.u[:, 1] >= w0 - 1e-9) and np.all(tr.u[:, 1] <= w1 + 1e-9)
        assert np.all(np.diff(tr.c) <= 1e-9), (name, e0)
        assert np.max(np.abs(tr.error[-1])) < 1e-2, (name, e0, tr.error[-1])
    assert max(c0) > 0.9  # starts that exercise interpolation


def test_start_outside_cn_raises_with_gauge(setup):
    _, ref, m, d = setup
    ic = InterpolationControl.from_design(d)
    e0 = np.array([0.99, 0.99, 0.99])  # a corner of X
    if d.C_N.contains(e0):
        pytest.skip("this corner is inside C_N")
    with pytest.raises(InfeasibleError, match=r"gauge is \d"):
        simulate_tracking(ic, ref, _pose_from_error(ref, e0), 5, m.dt, model=m)


def test_freeze_option_runs_and_is_never_needed_inside_cn(setup):
    """The robust IC keeps the error in C_N, so on_infeasible='freeze' never holds the
    reference and gives the same run as the default."""
    _, ref, m, d = setup
    e0 = 0.95 * d.C_N.vertices[0]
    runs = [
        simulate_tracking(
            InterpolationControl.from_design(d),
            ref,
            _pose_from_error(ref, e0),
            60,
            m.dt,
            model=m,
            on_infeasible=mode,
        )
        for mode in ("raise", "freeze")
    ]
    assert runs[1].frozen is not None and not runs[1].frozen.any()
    np.testing.assert_array_equal(runs[0].state, runs[1].state)


def test_lp_ic_accepts_every_vertex_of_its_cn(setup):
    """Regression (independent review): HiGHS' status 'Unknown' on a boundary LP used to
    escape as SolverError; every vertex of C_N (and just inside it) must be accepted."""
    _, _, m, d = setup
    lo, hi = m.U.vertices.min(axis=0), m.U.vertices.max(axis=0)
    for solver in ("daqp", "highs"):
        ic = InterpolationControl.from_design(d, solver=solver)
        for v in d.C_N.vertices:
            for x in (v, v * (1 - 1e-12)):
                r = ic.control(x)
                assert np.all(r.u >= lo - 1e-12) and np.all(r.u <= hi + 1e-12)
                assert 0.0 <= r.c <= 1.0


def test_explicit_ic_locates_the_simplex_near_region_edges(setup):
    """Regression (independent review): the region of x used to be chosen by qhull's merged
    facet equations, so that near edges the law was extrapolated from a simplex that does not
    hold x (a barycentric of -960 and c growing by 2.9e-5). Near every edge of a sample of
    simplices the chosen simplex must hold x, and the successor's c must not exceed c by more
    than 1e-6: in 3-D the hull in R^4 is as exact as qhull's merging of nearly coplanar
    facets (its planes are off by up to ~3e-7 near Omega), unlike the 2-D case (1e-9,
    tests/test_explicit_ic.py)."""
    from itertools import combinations, product

    from icmpc.control import ExplicitInterpolationControl

    _, _, m, d = setup
    ex = ExplicitInterpolationControl.from_design(d)
    p = ex._part
    P = np.vstack([ex.C_N.vertices, ex.Omega.vertices])
    F, g, _ = ex.C_N._normalized
    corners = np.array(list(product((-1, 1), repeat=3))) * m.w_max
    rng = np.random.default_rng(3)
    worst_lam, worst_up = np.inf, -np.inf
    for s in rng.choice(len(p.simplices), min(60, len(p.simplices)), replace=False):
        Q = P[p.simplices[s]]
        for a, b in combinations(range(4), 2):
            for x in 0.5 * (Q[a] + Q[b]) + 1e-7 * rng.normal(size=(3, 3)):
                if np.max(F @ x / g) > 1 or ex.region(x) < 0:
                    continue
                k = ex.region(x)
                worst_lam = min(worst_lam, float((p.T[k] @ np.r_[x, 1.0]).min()))
                r = ex.control(x)
                for Ai, Bi in zip(d.A, d.B, strict=True):
                    w = corners[rng.integers(len(corners))]
                    worst_up = max(worst_up, ex.control(Ai @ x + Bi @ r.u + w).c - r.c)
    assert worst_lam >= -1e-6, worst_lam  # the chosen simplex holds x (no extrapolation)
    assert worst_up <= 1e-6, worst_up
    x = np.array([0.9999798431934742, -0.9666438450584987, 0.34417279560179587])
    if np.max(F @ x / g) <= 1:  # the reviewer's state (line design)
        r = ex.control(x)
        ups = [
            ex.control(Ai @ x + Bi @ r.u + w).c - r.c
            for Ai, Bi in zip(d.A, d.B, strict=True)
            for w in corners
        ]
        assert max(ups) <= 1e-6


def test_the_same_error_gives_the_same_input_whatever_was_solved_before(setup):
    """Along closed loops from near eight vertices of C_N: at every error the controller of
    the loop (warm: its DAQP workspace, caches and fallbacks shaped by the loop) and a fresh
    copy that has solved nothing give the same input, to the tie-break's resolution 1e-10
    (measured: at most 5e-14 here). Without the polish of HiGHS' answer and of the
    tie-break QP's point (StepLP._highs, StepQP._polish), the line's loops gave 5.9e-9: a
    fresh controller's HiGHS answer and tie-break against the warm one's certified vertex.
    Where the LP is nearly dual-degenerate, two certified vertices can differ in c by
    ~1e-11, and the tie-break at c + 1e-10 with them (from other starts on the line: 3.9e-12
    in u)."""
    import copy

    name, ref, m, d = setup
    V = d.C_N.vertices
    warm = InterpolationControl.from_design(d)
    fresh = copy.deepcopy(warm)
    worst, n = 0.0, 0
    for v in V[:: max(1, len(V) // 8)][:8]:
        tr = simulate_tracking(
            InterpolationControl.from_design(d),
            ref,
            _pose_from_error(ref, 0.95 * v),
            40,
            m.dt,
            model=m,
        )
        for e in tr.error[:-1]:
            a = warm.control(e).u
            b = copy.deepcopy(fresh).control(e).u
            worst = max(worst, float(np.abs(a - b).max()))
            n += 1
    assert n >= 240
    assert worst <= 1e-10, (name, worst)
