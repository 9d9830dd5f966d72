"""LinearMPC's fast path: DAQP solves the condensed QP shifted by its unconstrained minimizer,
with the input box as simple bounds and without the state and terminal rows that can never
be active. Checked against the full QP of the original form (DAQP called directly on
G u <= h0 + E x0) at many random feasible states, on box and non-box sets; each dropped row
is certified redundant by a separate LP (scipy's HiGHS); the answer does not depend on what
was solved before, survives a copy, and the LPs are not redone for the same data."""

from __future__ import annotations

import copy
import pickle

import daqp
import numpy as np
import pytest
import scipy.optimize

from icmpc.control import LinearMPC, dlqr
from icmpc.control import mpc as mpc_module
from icmpc.control.mpc import robot_frame_model
from icmpc.models import reference_range, tracking_model
from icmpc.polytope import Polytope
from icmpc.references import StraightLine
from icmpc.sets import lqr_invariant_set

Q3, R2 = np.diag([1.0, 1.0, 0.5]), np.diag([0.1, 0.1])


def robot_line(N=20):
    """The benchmark's LinearMPC: the robot-frame error of a straight line, the tracking
    model's state box and tightened input box, the LQR invariant set as terminal set."""
    A, B = robot_frame_model(1.0, 0.0, 0.1)
    A, B = A[0], B[0]
    m = tracking_model(reference_range(StraightLine(speed=1.0)), dt=0.1)
    Om = lqr_invariant_set(A, B, dlqr(A, B, Q3, R2), m.X, m.U)
    return A, B, m.X, m.U, Om, LinearMPC(A, B, Q3, R2, N, m.X, m.U, terminal=Om)


def polytopic_sets():
    """Non-box X (a rotated box) and U (a box with a corner cut off): the general rows."""
    A, B = robot_frame_model(1.0, 0.2, 0.1)
    A, B = A[0], B[0]
    c, s = np.cos(0.3), np.sin(0.3)
    Rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    Fx = np.vstack([Rot, -Rot])
    X = Polytope(Fx, np.full(6, 0.8))
    U = Polytope(
        np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, 1.0]]),
        np.array([0.5, 0.5, 0.6, 0.6, 0.8]),
    )
    Om = lqr_invariant_set(A, B, dlqr(A, B, Q3, R2), X, U)
    return A, B, X, U, Om, LinearMPC(A, B, Q3, R2, 8, X, U, terminal=Om)


def full_qp(mpc, x):
    """The QP of the original form with every row, DAQP called directly: (u_plan, cost)."""
    qp = mpc._qp
    f = qp.F @ x
    z, fval, flag, _ = daqp.solve(qp.H, f, qp.G, qp.h0 + qp.E @ x, primal_tol=1e-10)
    assert flag in (1, 2)
    return np.asarray(z), fval + float(x @ qp.J0 @ x)


def feasible_states(mpc, X, count, seed):
    rng = np.random.default_rng(seed)
    lo, hi = X.vertices.min(axis=0), X.vertices.max(axis=0)
    out = []
    while len(out) < count:
        x = rng.uniform(lo, hi)
        if X.contains(x) and mpc.is_feasible(x):
            out.append(x)
    return out


@pytest.fixture(scope="module")
def line():
    return robot_line()


@pytest.fixture(scope="module")
def poly():
    return polytopic_sets()


@pytest.mark.parametrize("case", ["line", "poly"])
def test_same_minimizer_as_the_full_qp(case, request):
    _, _, X, _, _, mpc = request.getfixturevalue(case)
    qp = mpc._qp
    if case == "line":  # the box: inputs as simple bounds, rows dropped
        assert qp.n_con == mpc.N * 2 + qp.A.shape[0] and qp.A.shape[0] < qp.G.shape[0] - 80
    else:  # no box: every input row is a general row
        assert qp.n_con == qp.A.shape[0]
    for x in feasible_states(mpc, X, 150, seed=3):
        r = mpc.control(x)
        z, cost = full_qp(mpc, x)
        assert r.status == "optimal"
        np.testing.assert_allclose(r.u_plan, z, rtol=0, atol=1e-9)
        np.testing.assert_allclose(r.u, z[:2], rtol=0, atol=1e-9)
        assert r.cost == pytest.approx(cost, rel=1e-9, abs=1e-12)
        assert mpc.inputs.admissible(r.u) is r.u  # inside U exactly
        assert np.isfinite(r.u_plan).all()


def test_dropped_rows_are_redundant(line):
    """Every state or terminal row left out of DAQP's QP holds wherever the kept rows do,
    for every x0 the controller accepts: its LP maximum over the kept rows, x0 in X (with
    the controller's tolerance) and u in U^N is below its bound."""
    _, _, _, _, _, mpc = line
    qp = mpc._qp
    Nm, n = qp.H.shape[0], 3
    k = mpc._Gu.shape[0]
    kept = {tuple(r) for r in qp.A}
    drop = [i for i in range(k, qp.G.shape[0]) if tuple(qp.G[i]) not in kept]
    keep = [i for i in range(k, qp.G.shape[0]) if tuple(qp.G[i]) in kept]
    assert len(drop) > 50
    A_ub = np.vstack(
        [np.hstack([qp.G[keep], -qp.E[keep]]), np.hstack([np.zeros((6, Nm)), mpc._Fx])]
    )
    b_ub = np.r_[qp.h0[keep], mpc._gx_tol]
    bounds = list(zip(mpc._ubox[0], mpc._ubox[1], strict=True)) + [(None, None)] * n
    for i in drop:
        res = scipy.optimize.linprog(
            -np.r_[qp.G[i], -qp.E[i]], A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs"
        )
        assert res.status == 0
        assert -res.fun <= qp.h0[i] + 1e-9, (i, -res.fun, qp.h0[i])


def test_answer_does_not_depend_on_the_history(line):
    A, B, X, U, Om, mpc = line
    states = feasible_states(mpc, X, 40, seed=5)
    fresh = [LinearMPC(A, B, Q3, R2, 20, X, U, terminal=Om).control(x) for x in states]
    rng = np.random.default_rng(0)
    for i in rng.permutation(len(states)):  # one warm controller, another order
        r = mpc.control(states[i])
        np.testing.assert_allclose(r.u, fresh[i].u, rtol=0, atol=1e-9)
        assert r.cost == pytest.approx(fresh[i].cost, rel=1e-9)


def test_copies_and_the_lp_cache(line, monkeypatch):
    A, B, X, U, Om, mpc = line
    states = feasible_states(mpc, X, 20, seed=7)
    copies = [pickle.loads(pickle.dumps(mpc)), copy.deepcopy(mpc)]

    def no_lp(*args, **kw):
        raise AssertionError("the redundancy LPs were solved again")

    monkeypatch.setattr(mpc_module, "solve_lp", no_lp)
    again = LinearMPC(A, B, Q3, R2, 20, X, U, terminal=Om)  # the same data: no LP
    np.testing.assert_array_equal(again._qp.A, mpc._qp.A)
    monkeypatch.undo()
    for x in states:
        r = mpc.control(x)
        for c in [*copies, again]:
            np.testing.assert_allclose(c.control(x).u, r.u, rtol=0, atol=1e-12)
