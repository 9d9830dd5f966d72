"""Batch closed loops of the MPCs (issue 18, item 3) and the compiled QP solver beneath them
(icmpc.control.batch_qp, icmpc.control._qp_numba).

The references are independent of the solver under test:

- the QP: a separate cvxpy formulation of the same problem (Clarabel), and for an
  infeasible QP the phase-1 LP written here for scipy's HiGHS (``linprog``), against which
  the solver's Farkas bound must be a lower bound;
- the closed loops: the study's per-start path (``icmpc.study.evaluate`` and
  ``Case.run``: ``simulate_tracking`` with a fresh controller, DAQP warm-started along its
  own run). The batch must give the same outcome for every start, and states and inputs
  equal to 1e-9 (two solvers of one strictly convex QP, each to a primal tolerance of
  1e-10); the per-state path of the batch (``backend="numpy"``) must equal it bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np
import pytest
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from icmpc import DimensionError
from icmpc.batch import batch_controller, simulate_case
from icmpc.control import RobustConstraintMPC, TrackingMPC, design_tracking_ic
from icmpc.control import batch_qp as bq
from icmpc.models import reference_range, tracking_model
from icmpc.references import FigureEight, StraightLine
from icmpc.study import Case, evaluate

DT = 0.1
STEPS = 100
Q = np.diag([1.0, 1.0, 0.5])
R = np.diag([0.1, 0.1])
TOL = 1e-9

pytestmark = pytest.mark.skipif(not bq.numba_qp_available(), reason="numba not importable")


# ---------------------------------------------------------------------- the QP solver
@dataclass(frozen=True)
class _QP:
    """The fields of a condensed QP that the batch solver reads (DAQP's shifted form)."""

    H: np.ndarray
    A: np.ndarray
    Mx: np.ndarray
    c: np.ndarray
    n_con: int


def _random_qp(rng: np.random.Generator, nv: int, na: int, n: int, m: int, tight: float) -> _QP:
    """min w'Hw/2 s.t. lo <= w <= up, A w <= b, with the bounds affine in a state x."""
    L = rng.normal(size=(nv, nv))
    H = L @ L.T + 0.1 * np.eye(nv)
    A = rng.normal(size=(na, nv))
    nc = nv + na
    Mx = np.zeros((2 * nc + nv + n, n))
    c = np.zeros(2 * nc + nv + n)
    Mx[:nc] = 0.3 * rng.normal(size=(nc, n))
    c[:nc] = tight + rng.uniform(0.0, 1.0, nc)
    Mx[nc : nc + nv] = Mx[:nv]  # the lower bounds move with the upper ones
    c[nc : nc + nv] = c[:nv] - tight - rng.uniform(0.2, 2.0, nv)
    c[nc + nv : 2 * nc] = -1e30
    Mx[2 * nc : 2 * nc + nv] = rng.normal(size=(nv, n))  # the shift K x
    return _QP(H, A, Mx, c, nc)


def _cvxpy_w(qp: _QP, x: np.ndarray) -> np.ndarray | None:
    nv, nc = qp.H.shape[0], qp.n_con
    v = qp.Mx @ x + qp.c
    w = cp.Variable(nv)
    prob = cp.Problem(
        cp.Minimize(0.5 * cp.quad_form(w, cp.psd_wrap(qp.H))),
        [w <= v[:nv], w >= v[nc : nc + nv], qp.A @ w <= v[nv:nc]],
    )
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)
    return None if prob.status != cp.OPTIMAL else np.asarray(w.value)


def _phase1(qp: _QP, x: np.ndarray) -> float:
    """min t s.t. C w <= b + t, -w <= -lo + t (rows normalized), t >= -1 (HiGHS)."""
    nv, nc = qp.H.shape[0], qp.n_con
    v = qp.Mx @ x + qp.c
    C = np.vstack([np.eye(nv), qp.A, -np.eye(nv)])
    b = np.r_[v[:nc], -v[nc : nc + nv]]
    nr = np.linalg.norm(C, axis=1)
    Cn, bn = C / nr[:, None], b / nr
    res = scipy.optimize.linprog(
        np.r_[np.zeros(nv), 1.0],
        A_ub=np.hstack([Cn, -np.ones((len(bn), 1))]),
        b_ub=bn,
        bounds=[(None, None)] * nv + [(-1.0, None)],
        method="highs",
    )
    assert res.status == 0
    return float(res.x[-1])


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    nv=st.integers(1, 8),
    na=st.integers(0, 12),
    tight=st.sampled_from([-0.5, 0.0, 0.05, 0.5]),
)
def test_solver_against_cvxpy(seed, nv, na, tight):
    """Each state's first inputs z_0 = w_0 - (K x)_0 equal cvxpy's to 1e-6 (Clarabel's
    accuracy) where cvxpy finds the QP feasible; where the solver calls it infeasible the
    Farkas bound is below the phase-1 LP's value and that value is positive; a second solve
    warm-started from each state's working set gives the same inputs."""
    rng = np.random.default_rng(seed)
    n, m = 2, 1
    qp = _random_qp(rng, nv, na, n, m, tight)
    X = rng.normal(size=(12, n))
    s = bq.BatchQP(nv, m, len(X))
    who = np.arange(len(X))
    Z, flags = s.solve(qp, X, who)
    Z2, flags2 = s.solve(qp, X, who)  # warm: each from its own working set
    for i, x in enumerate(X):
        w = _cvxpy_w(qp, x)
        Kx = (qp.Mx @ x + qp.c)[2 * qp.n_con : 2 * qp.n_con + m]
        if flags[i] == bq.OK:
            assert w is not None, "the solver returned a point of an infeasible QP"
            np.testing.assert_allclose(Z[i], w[:m] - Kx, atol=1e-6 * (1 + np.abs(w).max()))
            assert flags2[i] == bq.OK
            np.testing.assert_allclose(Z2[i], Z[i], atol=1e-9 * (1 + np.abs(w).max()))
        elif flags[i] == bq.INFEASIBLE:
            t = _phase1(qp, x)
            assert t > 0
            s.solve(qp, x[None], who[:1])  # the certificate of this state, row 0
            assert s.infeasibility_bound(qp, x, 0) <= t + 1e-9
    # the solver gives up on few states (the caller hands those to DAQP)
    assert np.mean(flags == bq.FAILED) <= 0.25


def test_infeasibility_bound_decides_clear_cases():
    """A QP with bounds far apart from the general row's reach: infeasible with a phase-1
    value well above the LP's tolerance, and the Farkas bound says so too."""
    H = np.eye(2)
    A = np.array([[1.0, 1.0]])
    nc = 3
    Mx = np.zeros((2 * nc + 2 + 1, 1))
    c = np.zeros(2 * nc + 2 + 1)
    c[:2] = 1.0  # w <= 1
    c[nc : nc + 2] = 0.5  # w >= 0.5 ...
    c[2] = 0.2  # ... and w1 + w2 <= 0.2: infeasible
    c[nc + 2] = -1e30
    qp = _QP(H, A, Mx, c, nc)
    s = bq.BatchQP(2, 1, 1)
    x = np.zeros((1, 1))
    _, flags = s.solve(qp, x, np.zeros(1, dtype=np.int64))
    assert flags[0] == bq.INFEASIBLE
    lb = s.infeasibility_bound(qp, x[0], 0)
    t = _phase1(qp, x[0])
    assert 1e-3 < lb <= t + 1e-12


# ---------------------------------------------------------------------- the closed loops
@dataclass(frozen=True)
class _Task:
    case: Case
    starts: np.ndarray


_TASKS: dict[str, _Task] = {}


def _task(name: str) -> _Task:
    """A small study task (N = 8): the line (one QP for every step) or the figure eight (a
    new QP at every step for MPC2), and starts uniform in X and inside C_N."""
    if name not in _TASKS:
        if name == "line":
            ref: Any = StraightLine(speed=1.0)
            e_max, delta = (1.0, 1.0, 1.0), 0.5
        else:
            ref = FigureEight(size=2.0, period=40.0)
            e_max, delta = (0.5, 0.5, 0.5), 0.2
        rr = reference_range(ref)
        m = tracking_model(
            rr,
            dt=DT,
            e_max=e_max,
            v_bounds=(0.0, 2.0),
            omega_bounds=(rr.omega_min - delta, rr.omega_max + delta),
        )
        d = design_tracking_ic(m, N=8, Q=Q, R=R, directions=60)
        case = Case(
            name,
            ref,
            d,
            Q,
            R,
            8,
            DT,
            STEPS,
            0.01,
            model=m,
            input_bounds=(
                np.array([m.v_bounds[0], m.omega_bounds[0]]),
                np.array([m.v_bounds[1], m.omega_bounds[1]]),
            ),
        )
        rng = np.random.default_rng(5)
        V = d.C_N.vertices
        lo, hi = m.X.vertices.min(axis=0), m.X.vertices.max(axis=0)
        E0 = np.vstack(
            [rng.uniform(lo, hi, (24, 3)), 0.7 * V[rng.choice(len(V), 8, replace=False)]]
        )
        _TASKS[name] = _Task(case, E0)
    return _TASKS[name]


@pytest.mark.parametrize("name", ["line", "figure_eight"])
@pytest.mark.parametrize("key", ["mpc1", "mpc2"])
def test_batch_mpc_equals_the_per_start_loop(name, key):
    t = _task(name)
    case, E0 = t.case, t.starts
    mpc = case.shared(key)
    br = simulate_case(case, mpc, E0, keep=True)
    bn = simulate_case(case, mpc, E0, keep=True, backend="numpy")
    assert br.state is not None and br.u is not None and bn.state is not None
    seen = set()
    for i, e0 in enumerate(E0):
        rec = evaluate(case, key, e0)
        traj = case.run(key, e0)
        k = traj.steps
        seen.add(rec["outcome"])
        for b in (br, bn):
            assert b.outcome_names()[i] == rec["outcome"], (i, e0)
            assert int(b.steps_run[i]) == rec["steps_run"] == k
        np.testing.assert_allclose(br.state[i, : k + 1], traj.state, rtol=0, atol=TOL)
        np.testing.assert_allclose(br.u[i, :k], traj.u, rtol=0, atol=TOL)
        # the per-state path: the per-start loop's own arithmetic
        assert bn.state[i, : k + 1].tobytes() == traj.state.tobytes()
        assert br.final_error[i] == pytest.approx(rec["final_error"], abs=TOL)
        if rec["tracking_cost"] is not None:
            assert br.tracking_cost[i] == pytest.approx(rec["tracking_cost"], rel=TOL, abs=TOL)
    assert {"converged", "infeasible"} <= seen
    # inputs never leave U: the applied (v, omega) within the case's box, exactly
    lo, hi = case.input_bounds
    u = br.u[np.isfinite(br.u[:, :, 0])]
    assert np.all(u >= lo) and np.all(u <= hi)


def test_batch_mpc_is_independent_of_the_chunk_and_the_order():
    """A start's inputs depend on its own run only: the same loops, bit for bit, in chunks
    of 5, in reverse order, and beside other starts."""
    t = _task("figure_eight")
    case, E0 = t.case, t.starts
    mpc = case.shared("mpc2")
    a = simulate_case(case, mpc, E0)
    b = simulate_case(case, mpc, E0, chunk=5)
    c = simulate_case(case, mpc, E0[::-1])
    d = simulate_case(case, mpc, np.vstack([E0[:3], -E0[3:9]]))
    for f in ("outcome", "steps_run", "tracking_cost", "final_error", "margin"):
        x = getattr(a, f)
        assert x.tobytes() == getattr(b, f).tobytes(), f
        assert x.tobytes() == getattr(c, f)[::-1].tobytes(), f
        assert x[:3].tobytes() == getattr(d, f)[:3].tobytes(), f


def test_robust_mpc_in_a_batch():
    """A controller that reads the reference and solves cold at every step (the robust
    constraint MPC): called per state in the batch, the per-start loop's results."""
    t = _task("line")
    case, E0 = t.case, t.starts[::4]
    rc = RobustConstraintMPC(case.model, case.design, Q, R, 8)
    br = simulate_case(case, rc, E0, keep=True)
    assert br.state is not None
    shared = case.shared("rcmpc")
    for i, e0 in enumerate(E0):
        rec = evaluate(case, "rcmpc", e0)
        traj = case.run("rcmpc", e0)
        assert br.outcome_names()[i] == rec["outcome"]
        np.testing.assert_allclose(br.state[i, : traj.steps + 1], traj.state, rtol=0, atol=1e-12)
    assert isinstance(shared, RobustConstraintMPC)


def test_batch_controller_errors():
    t = _task("line")
    mpc = t.case.shared("mpc1")
    assert isinstance(mpc, TrackingMPC)
    with pytest.raises(DimensionError, match="pass windows"):
        batch_controller(mpc)
    with pytest.raises(DimensionError, match="needs starts >= 1"):
        batch_controller(mpc, windows=lambda k: None)  # type: ignore[arg-type,return-value]


def test_batch_qp_refuses_bad_indices_and_shapes():
    """The kernel reads its indices unchecked: BatchQP checks them first."""
    rng = np.random.default_rng(0)
    qp = _random_qp(rng, 3, 2, 2, 1, 0.5)
    s = bq.BatchQP(3, 1, 4)
    with pytest.raises(DimensionError, match=r"start indices must be in \[0, 4\)"):
        s.solve(qp, np.zeros((2, 2)), np.array([0, 4]))
    with pytest.raises(DimensionError, match=r"states of shape \(M, 2\)"):
        s.solve(qp, np.zeros((2, 3)), np.array([0, 1]))
    with pytest.raises(DimensionError, match="built for 5"):
        bq.BatchQP(5, 1, 4).solve(qp, np.zeros((1, 2)), np.array([0]))
    with pytest.raises(DimensionError, match="starts >= 1"):
        bq.BatchQP(3, 1, 0)


def test_no_starts():
    """An empty batch of starts is an empty result, as for the IC."""
    t = _task("line")
    br = simulate_case(t.case, t.case.shared("mpc1"), np.zeros((0, 3)))
    assert br.starts == 0 and br.shares()["converged"] == 0.0


def test_batch_qp_without_numba(monkeypatch):
    """ICMPC_NO_NUMBA: no compiled solver (one error naming the fixes), and the batch loop
    of an MPC takes the per-state path, the per-start loop's results."""
    monkeypatch.setenv("ICMPC_NO_NUMBA", "1")
    assert not bq.numba_qp_available()
    with pytest.raises(DimensionError, match=r"needs numba.*backend='numpy'"):
        bq.BatchQP(3, 1, 2)
    t = _task("line")
    E0 = t.starts[:6]
    a = simulate_case(t.case, t.case.shared("mpc1"), E0)
    b = simulate_case(t.case, t.case.shared("mpc1"), E0, backend="numpy")
    assert a.final_error.tobytes() == b.final_error.tobytes()
    with pytest.raises(DimensionError, match="backend='numba' needs numba"):
        simulate_case(t.case, t.case.shared("mpc1"), E0, backend="numba")
