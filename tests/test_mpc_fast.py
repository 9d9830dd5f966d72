"""The MPC's hot path against what it replaces, bit for bit: the gather-scatter prediction
matrices (TrackingCondenser) against models.tracking_error_prediction, and DAQP called
directly against the same QP through qpsolvers."""

from __future__ import annotations

import contextlib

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


@pytest.mark.parametrize("prediction", ["frozen", "time-varying"])
@pytest.mark.parametrize("shared", [False, True])
def test_fresh_copy_solves_as_a_controller_built_anew(prediction, shared):
    """``fresh()`` (the study's MPC per closed loop): after the original has solved other
    states (its DAQP workspace warm, its window map full), a fresh copy gives, state after
    state along a figure eight, the very inputs, plans, costs and statuses of a TrackingMPC
    built anew from the same arguments, and the original's own answers do not change
    because a copy ran; a LinearMPC's copy likewise."""
    from icmpc.control import LinearMPC, TrackingMPC, design_tracking_ic
    from icmpc.errors import InfeasibleError
    from icmpc.models import reference_range, tracking_model

    ref = FigureEight(2.0, 40.0)
    rr = reference_range(ref)
    m = tracking_model(
        rr, dt=0.1, e_max=(0.5, 0.5, 0.5), omega_bounds=(rr.omega_min - 0.2, rr.omega_max + 0.2)
    )
    d = design_tracking_ic(m, N=4, directions=40)
    cache: dict[bytes, object] | None = {} if shared else None

    def build() -> TrackingMPC:
        return TrackingMPC(
            m, [1.0, 1.0, 0.5], [0.1, 0.1], 4, d.Omega, prediction=prediction, qp_cache=cache
        )

    rng = np.random.default_rng(8)
    lo, hi = -0.5 * np.ones(3), 0.5 * np.ones(3)

    def answers(ctrl: TrackingMPC, seq: list[tuple[np.ndarray, int]]) -> list[tuple]:
        out = []
        for e, k in seq:
            try:
                r = ctrl.control(e, ref.sample(0.1 * (k + np.arange(5))))
                out.append((r.u.tobytes(), r.u_plan.tobytes(), r.cost, r.status))
            except InfeasibleError:
                out.append(("infeasible",))
        return out

    warm = [(rng.uniform(lo, hi), int(k)) for k in rng.integers(0, 40, 60)]
    seq = [(rng.uniform(lo, hi), int(k)) for k in rng.integers(0, 40, 60)]
    seq += [(0.3 * e, k + 1) for e, k in seq[:30]]  # near states: warm starts matter
    original = build()
    answers(original, warm)  # the original's workspace and maps now hold this history
    copy_ = original.fresh()
    assert copy_._ws is None and copy_._keys == {} and original._ws is not None
    assert (copy_._cache is original._cache) is shared  # a shared cache stays shared
    got = answers(copy_, seq)
    assert got == answers(build(), seq)
    assert sum(a[0] != "infeasible" for a in got) >= 20  # most states were solved
    # the original, after the copy ran, answers as it did (its state is its own)
    twin = build()
    answers(twin, warm)
    assert answers(original, seq) == answers(twin, seq)

    if prediction == "frozen" and not shared:
        A, B = m.centre
        lin = LinearMPC(A, B, np.diag([1.0, 1.0, 0.5]), np.diag([0.1, 0.1]), 4, m.X, m.U, d.Omega)
        for e, _ in warm:
            with contextlib.suppress(InfeasibleError):
                lin.control(e)
        fresh, anew = (
            lin.fresh(),
            LinearMPC(A, B, np.diag([1.0, 1.0, 0.5]), np.diag([0.1, 0.1]), 4, m.X, m.U, d.Omega),
        )
        for e, _ in seq:
            try:
                a = fresh.control(e)
            except InfeasibleError:
                with pytest.raises(InfeasibleError):
                    anew.control(e)
                continue
            b = anew.control(e)
            assert a.u.tobytes() == b.u.tobytes() and a.cost == b.cost
