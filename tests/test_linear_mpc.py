"""LinearMPC (issue 8): MPC with state, input and terminal constraints and the DARE terminal
cost, checked against a separate cvxpy formulation, and its feasible set against C_N of
Algorithm 4 (the same model, sets and horizon), on the seed's 2-D problem and the tracking
model's centre system."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg

from icmpc import InfeasibleError
from icmpc.control import LinearMPC, dlqr
from icmpc.models import (
    reference_range,
    seed_constraints,
    straight_line_error_model,
    tracking_model,
)
from icmpc.references import StraightLine
from icmpc.sets import controllable_set, lqr_invariant_set

A, B = straight_line_error_model(1.0, 0.1)
X, U = seed_constraints()
Q, R = np.eye(2), np.eye(1)


@pytest.fixture(scope="module")
def seed():
    K = dlqr(A, B, Q, R)
    Om = lqr_invariant_set(A, B, K, X, U)
    return Om, LinearMPC(A, B, Q, R, 10, X, U, terminal=Om)


def cvxpy_mpc(x0, N, Om):
    """The same MPC written in cvxpy (solved by Clarabel, an interior-point solver, at tight
    tolerances)."""
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    u = cp.Variable((N, 1))
    x = [x0]
    cost = 0
    cons = []
    for t in range(N):
        cost += cp.quad_form(x[t], Q) + cp.quad_form(u[t], R)
        x.append(A @ x[t] + B @ u[t])
        cons += [cp.abs(u[t]) <= 1, cp.abs(x[t + 1]) <= 5]
    cost += cp.quad_form(x[N], P)
    cons.append(np.asarray(Om.F) @ x[N] <= np.asarray(Om.g))
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    return u.value[0], prob.value


def test_against_cvxpy(seed):
    Om, mpc = seed
    C = controllable_set(A, B, X, U, Om, N=10)
    rng = np.random.default_rng(0)
    V = C.vertices
    for x in [0.9 * V[i] * rng.uniform(0.2, 1.0) for i in rng.integers(len(V), size=15)]:
        u_ref, J_ref = cvxpy_mpc(x, 10, Om)
        r = mpc.control(x)
        assert r.status == "optimal"
        np.testing.assert_allclose(r.u, u_ref, atol=1e-6)
        assert r.cost == pytest.approx(J_ref, rel=1e-6, abs=1e-6)
        assert abs(r.u[0]) <= 1.0 + 1e-12


def test_feasible_set_is_cn_on_a_grid(seed):
    Om, mpc = seed
    C = controllable_set(A, B, X, U, Om, N=10)
    g = np.linspace(-5, 5, 41)
    agree = checked = 0
    for a in g:
        for b in g:
            x = np.array([a, b])
            gam = C.gauge(x)
            if abs(gam - 1) < 1e-6:
                continue  # on the boundary, both answers are right
            checked += 1
            agree += mpc.is_feasible(x) == (gam <= 1)
    assert checked > 1500 and agree == checked


def test_feasible_set_on_the_tracking_model():
    m = tracking_model(reference_range(StraightLine(speed=1.0)), omega_bounds=(-0.5, 0.5))
    Am, Bm = sum(m.A) / 4, sum(m.B) / 4  # the centre system
    Qt, Rt = np.diag([1.0, 1.0, 0.5]), 0.1 * np.eye(2)
    K = dlqr(Am, Bm, Qt, Rt)
    Om = lqr_invariant_set(Am, Bm, K, m.X, m.U)
    N = 3
    C = controllable_set(Am, Bm, m.X, m.U, Om, N=N)
    mpc = LinearMPC(Am, Bm, Qt, Rt, N, m.X, m.U, terminal=Om)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, size=(300, 3))
    gams = np.array([C.gauge(x) for x in pts])
    keep = np.abs(gams - 1) > 1e-6
    assert 20 < np.sum(gams[keep] <= 1) < keep.sum()  # both kinds
    for x, gam in zip(pts[keep], gams[keep], strict=True):
        assert mpc.is_feasible(x) == (gam <= 1), (x, gam)
        if gam <= 1:
            r = mpc.control(x)
            lo, hi = m.U.vertices.min(axis=0), m.U.vertices.max(axis=0)
            assert np.all(r.u >= lo - 1e-12) and np.all(r.u <= hi + 1e-12)


def test_infeasible_start_raises(seed):
    _, mpc = seed
    with pytest.raises(InfeasibleError, match="outside the feasible set C_10"):
        mpc.control([-5.0, 4.2])
    with pytest.raises(InfeasibleError, match="outside X"):
        mpc.control([6.0, 0.0])
