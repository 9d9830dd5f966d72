"""The MPC's hot path against what it replaces, bit for bit: the gather-scatter prediction
matrices (TrackingCondenser) against models.tracking_error_prediction, and DAQP called
directly against the same QP through qpsolvers."""

from __future__ import annotations

import numpy as np
import pytest

from icmpc.control import MPC
from icmpc.control._condense import TrackingCondenser
from icmpc.models import tracking_error_prediction
from icmpc.references import FigureEight


@pytest.mark.parametrize("N", [1, 2, 7, 20, 50])
def test_condenser_equals_tracking_error_prediction(N):
    rng = np.random.default_rng(N)
    tc = TrackingCondenser(N, 0.1)
    for _ in range(5):
        th, v = rng.uniform(-4, 4, N), rng.uniform(-2, 2, N)
        S, G = tc(th, v)
        Phi, Gam = tracking_error_prediction(th, v, 0.1)
        np.testing.assert_array_equal(G, Gam)
        np.testing.assert_array_equal(tc.phi(S), Phi)
    # a fresh array each call (the template is not handed out)
    G2 = tc(th, v)[1]
    G2[:] = 7.0
    np.testing.assert_array_equal(tc(th, v)[1], Gam)


@pytest.mark.parametrize("prediction", ["frozen", "time-varying"])
def test_daqp_direct_equals_qpsolvers(prediction):
    Q, R = np.diag([1.0, 1.0, 0.5]), np.diag([0.1, 0.1])
    fast = MPC(0.1, Q, R, N=15, prediction=prediction)
    ref_ = MPC(0.1, Q, R, N=15, prediction=prediction)
    ref_._daqp_direct = False  # through qpsolvers.solve_qp
    traj = FigureEight(2.0, 30.0)
    rng = np.random.default_rng(3)
    for k in range(12):
        win = traj.sample(0.3 * k + 0.1 * np.arange(16))
        pose = win.pose[0] + rng.normal(scale=[0.3, 0.3, 0.2])
        a, b = fast.control(pose, win), ref_.control(list(pose), win)
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.u_plan, b.u_plan)
        assert a.cost == b.cost and a.status == b.status == "optimal"
        assert np.all(a.u >= fast.u_min - 1e-9) and np.all(a.u <= fast.u_max + 1e-9)


@pytest.mark.parametrize("prediction", ["frozen", "time-varying"])
def test_tracking_mpc_window_memo_gives_the_qp_of_the_rounded_window(prediction):
    """TrackingMPC remembers a window's raw samples with its cache key: along a figure eight
    (windows repeated, in a random order, and copies off by one unit in the last place),
    the QP it uses is the very object the rounding path gives, and one rounded window has
    one QP."""
    from icmpc.control import TrackingMPC, design_tracking_ic
    from icmpc.models import reference_range, tracking_model
    from icmpc.references import RefSamples

    ref = FigureEight(2.0, 40.0)
    rr = reference_range(ref)
    m = tracking_model(
        rr, dt=0.1, e_max=(0.5, 0.5, 0.5), omega_bounds=(rr.omega_min - 0.2, rr.omega_max + 0.2)
    )
    d = design_tracking_ic(m, N=4, directions=40)
    mpc = TrackingMPC(m, [1.0, 1.0, 0.5], [0.1, 0.1], 4, d.Omega, prediction=prediction)
    rng = np.random.default_rng(5)
    for k in rng.integers(0, 30, 80):
        w = ref.sample(0.1 * (k + np.arange(5)))
        if rng.random() < 0.3:  # the same window, its samples off in the last place
            w = RefSamples(
                w.t, w.x, w.y, w.theta, np.nextafter(w.v, np.inf), np.nextafter(w.omega, -np.inf)
            )
        qp = mpc._qp_of(w)
        assert qp is mpc._qp_for(*mpc._window(w))
    n_raw = len(mpc._keys)
    assert len(set(mpc._keys.values())) <= 30 < n_raw  # raw variants share one rounded key
