"""Batch closed loops (icmpc.batch) and the explicit IC's kernel (icmpc.control.explicit_kernel).

The reference is the per-start path of the study itself: ``icmpc.study.evaluate`` on a Case
whose "ic" is the explicit IC (its closed loop is ``simulate_tracking`` with the model and
``on_infeasible="stop"``, its classification the study's), start by start. The batch must
equal it to 1e-12 on states and inputs with identical outcomes, on the line's and the
circle's designs, for starts inside C_N, in Omega, outside C_N and within 1e-13 .. 1e-9 of
its boundary (and of the gauge test's tolerance), and for runs that leave C_N after some
steps (a reference outside the design's domain, check_domain=False). The kernel: numba and
numpy bit-identical, both equal to ExplicitInterpolationControl.control state by state, and
the numpy fallback when numba is not importable.
"""

from __future__ import annotations

import pickle
import sys
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import icmpc
from icmpc import DimensionError, InfeasibleError
from icmpc.batch import simulate_batch, simulate_case
from icmpc.control import (
    ExplicitInterpolationControl,
    ExplicitKernel,
    InterpolationControl,
    VertexControl,
    design_ic,
    design_tracking_ic,
)
from icmpc.control import explicit_kernel as ek
from icmpc.models import (
    reference_range,
    seed_constraints,
    straight_line_error_model,
    tracking_model,
)
from icmpc.references import Circle, StraightLine
from icmpc.simulate import simulate_tracking
from icmpc.study import VIOLATION_TOL, Case, _margin, evaluate

STEPS = 150
DT = 0.1
Q = np.diag([1.0, 1.0, 0.5])
R = np.diag([0.1, 0.1])
TOL = 1e-12


@dataclass(frozen=True)
class ExplicitCase(Case):
    """The study's Case with the explicit IC as its "ic" (the study runs the LP-based IC)."""

    explicit: Any = None

    def controller(self, key: str) -> Any:
        return self.explicit if key == "ic" else super().controller(key)


def _design(ref: Any) -> tuple[Any, Any, ExplicitInterpolationControl, ExplicitCase]:
    rr = reference_range(ref)
    m = tracking_model(
        rr,
        dt=DT,
        e_max=(1.0, 1.0, 1.0),
        v_bounds=(0.0, 2.0),
        omega_bounds=(rr.omega_min - 0.5, rr.omega_max + 0.5),
    )
    d = design_tracking_ic(m, N=8, Q=Q, R=R, directions=60)
    ex = ExplicitInterpolationControl.from_design(d)
    case = ExplicitCase(
        type(ref).__name__,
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
        explicit=ex,
    )
    return m, d, ex, case


_DESIGNS: dict[str, Any] = {}
_KERNELS: dict[str, tuple[ExplicitKernel, ExplicitKernel]] = {}


def _task(name: str) -> Any:
    """(reference, model, design, explicit IC, case), built once per module."""
    if name not in _DESIGNS:
        ref = StraightLine(speed=1.0) if name == "line" else Circle(radius=2.0, speed=0.5)
        _DESIGNS[name] = (ref, *_design(ref))
    return _DESIGNS[name]


def _kernels(name: str) -> tuple[ExplicitKernel, ExplicitKernel]:
    """The numba and the numpy kernel of a task's explicit IC, built once."""
    if name not in _KERNELS:
        ex = _task(name)[3]
        _KERNELS[name] = (ExplicitKernel(ex, backend="numba"), ExplicitKernel(ex, backend="numpy"))
    return _KERNELS[name]


@pytest.fixture(scope="module", params=["line", "circle"])
def task(request):
    return _task(request.param)


def boundary_starts(ex: ExplicitInterpolationControl) -> np.ndarray:
    """Starts on and near the boundary of C_N: vertices, facet centres and edge points at
    gauges 1 - 1e-9, 1 - 1e-13, 1, 1 + 1e-13, 1 + 1e-9 - 1e-13, 1 + 1e-9 + 1e-13 (the
    controller's tolerance is 1e-9) and 1 + 1e-6."""
    V = ex.C_N.vertices
    F, g, _ = ex.C_N._normalized
    pts = [V[0], V[len(V) // 2], 0.5 * (V[0] + V[1])]
    for j in (0, F.shape[0] // 2):
        on = np.flatnonzero(np.abs(V @ F[j] - g[j]) <= 1e-7)
        pts.append(V[on].mean(axis=0))
    out = []
    gauges = (1 - 1e-9, 1 - 1e-13, 1.0, 1 + 1e-13, 1 + 1e-9 - 1e-13, 1 + 1e-9 + 1e-13, 1 + 1e-6)
    for p in pts:
        gp = float(np.max(F @ p / g))
        for s in gauges:
            out.append(p * (s / gp))
    return np.array(out)


def starts(ex: ExplicitInterpolationControl, seed: int = 0) -> np.ndarray:
    """A few dozen starts: uniform in X (most outside C_N), inside C_N, in Omega, the
    origin, and near the boundary of C_N."""
    rng = np.random.default_rng(seed)
    V, O = ex.C_N.vertices, ex.Omega.vertices
    inside = 0.6 * V[rng.choice(len(V), 6, replace=False)]
    omega = 0.5 * O[rng.choice(len(O), 3, replace=False)]
    b = boundary_starts(ex)
    return np.vstack(
        [
            rng.uniform(-1, 1, (10, 3)),
            inside,
            omega,
            np.zeros((1, 3)),
            b[rng.choice(len(b), 14, replace=False)],
        ]
    )


# ---------------------------------------------------------------------- the closed loops
def test_batch_equals_the_per_start_loop(task):
    _, _, _, ex, case = task
    E0 = starts(ex)
    br = simulate_case(case, ex, E0, keep=True)
    assert br.state is not None and br.u is not None and br.error is not None
    names = br.outcome_names()
    seen = set()
    for i, e0 in enumerate(E0):
        ref_rec = evaluate(case, "ic", e0)
        traj = case.run("ic", e0)
        k = traj.steps
        assert names[i] == ref_rec["outcome"], (i, e0)
        seen.add(names[i])
        assert int(br.steps_run[i]) == ref_rec["steps_run"] == k
        assert int(br.infeasible_at[i]) == ref_rec["infeasible_at"]
        np.testing.assert_allclose(br.state[i, : k + 1], traj.state, rtol=0, atol=TOL)
        np.testing.assert_allclose(br.error[i, : k + 1], traj.error, rtol=0, atol=TOL)
        np.testing.assert_allclose(br.u[i, :k], traj.u, rtol=0, atol=TOL)
        np.testing.assert_allclose(br.c[i, :k], traj.c if k else [], rtol=0, atol=TOL)
        assert np.all(np.isnan(br.state[i, k + 1 :])) and np.all(np.isnan(br.u[i, k:]))
        rec = br.records()[i]
        for key in ("final_error", "state_margin", "input_margin", "margin"):
            assert rec[key] == pytest.approx(ref_rec[key], abs=TOL, rel=0), key
        for key in ("tracking_cost", "settling_time"):
            if ref_rec[key] is None:
                assert rec[key] is None and np.isnan(getattr(br, key)[i])
            else:
                assert rec[key] == pytest.approx(ref_rec[key], rel=TOL, abs=TOL), key
    assert {"converged", "infeasible"} <= seen  # both kinds of run are in the test
    # refused at step 0 exactly where the start is outside C_N (the controller raises)
    for i, e0 in enumerate(E0):
        try:
            ex.control(e0.copy())
            outside = False
        except InfeasibleError:
            outside = True
        assert outside == (int(br.infeasible_at[i]) == 0)


def test_runs_that_leave_early_are_masked():
    """The line's design on a faster line (outside its domain, check_domain=False): starts
    leave C_N after some steps, each stopping at its own step, the rest running on (some
    violate the speed bound, some converge); equal to simulate_tracking start by start,
    classified as the study does (its _margin, transformed inputs and cost)."""
    _, _, _, ex, case = _task("line")
    m = case.model
    fast = StraightLine(speed=1.8)
    E0 = 0.9 * ex.C_N.vertices[:: max(1, len(ex.C_N.vertices) // 24)]
    with pytest.raises(DimensionError, match="outside the design's domain"):
        simulate_batch(ex, m, fast, E0, STEPS, DT)
    br = simulate_batch(ex, m, fast, E0, STEPS, DT, Q=Q, R=R, keep=True, check_domain=False)
    assert br.domain_ok is False and "check_domain=False" in br.domain_note
    assert br.state is not None and br.u is not None
    assert (br.infeasible_at > 0).any(), "no start left C_N after step 0: masking not tested"
    fast_case = replace(case, reference=fast)
    seen = set()
    for i, e0 in enumerate(E0):
        traj = simulate_tracking(
            ex,
            fast,
            fast_case.start_pose(e0),
            STEPS,
            DT,
            on_infeasible="stop",
            model=m,
            check_domain=False,
        )
        k = traj.steps
        assert int(br.steps_run[i]) == k
        assert int(br.infeasible_at[i]) == (
            -1 if traj.infeasible_at is None else traj.infeasible_at
        )
        np.testing.assert_allclose(br.state[i, : k + 1], traj.state, rtol=0, atol=TOL)
        np.testing.assert_allclose(br.u[i, :k], traj.u, rtol=0, atol=TOL)
        s_m, u_m = _margin(fast_case, traj)
        assert float(br.state_margin[i]) == pytest.approx(s_m, abs=TOL)
        assert float(br.input_margin[i]) == pytest.approx(u_m, abs=TOL)
        if min(s_m, u_m) < -VIOLATION_TOL:
            want = "violated"
        elif traj.infeasible_at is not None:
            want = "infeasible"
        else:
            want = "converged" if np.linalg.norm(traj.error[-1]) <= 0.01 else "not_converged"
            uu = fast_case.transformed_inputs(traj)
            cost = np.einsum("ki,ij,kj->", traj.error[:k], Q, traj.error[:k]) + np.einsum(
                "ki,ij,kj->", uu, R, uu
            )
            assert float(br.tracking_cost[i]) == pytest.approx(cost, rel=TOL)
        assert br.outcome_names()[i] == want
        seen.add(want)
    assert {"violated", "infeasible", "converged"} <= seen


@pytest.mark.parametrize("which", ["vertex", "lp_ic"])
def test_other_controllers(task, which):
    """Vertex control (batched in numpy) and the LP-based IC (called start by start) equal
    the study's per-start loop."""
    ref, m, d, ex, case = task
    vc = VertexControl(d.A, d.B, d.C_N, d.U, d.W, d.D)
    E0 = starts(ex, seed=1)[:: (1 if which == "vertex" else 4)]
    if which == "vertex":
        ctrl: Any = vc

        def per_start(e0):
            c2 = replace(case, explicit=vc)
            return evaluate(c2, "ic", e0), c2.run("ic", e0)
    else:
        ctrl = InterpolationControl(d.K, d.Omega, d.C_N, vc)

        def per_start(e0):
            c2 = replace(case, explicit=InterpolationControl(d.K, d.Omega, d.C_N, vc))
            return evaluate(c2, "ic", e0), c2.run("ic", e0)

    br = simulate_batch(ctrl, m, ref, E0, STEPS, DT, Q=Q, R=R, keep=True)
    assert br.state is not None and br.u is not None
    for i, e0 in enumerate(E0):
        rec, traj = per_start(e0)
        k = traj.steps
        assert br.outcome_names()[i] == rec["outcome"]
        np.testing.assert_allclose(br.state[i, : k + 1], traj.state, rtol=0, atol=TOL)
        np.testing.assert_allclose(br.u[i, :k], traj.u, rtol=0, atol=TOL)
        assert float(br.final_error[i]) == pytest.approx(rec["final_error"], abs=TOL)


def test_deterministic_and_independent_of_the_chunk(task):
    ref, m, _, ex, _ = task
    E0 = starts(ex, seed=2)
    a = simulate_batch(ex, m, ref, E0, 60, DT)
    b = simulate_batch(ex, m, ref, E0, 60, DT, chunk=7)
    c = simulate_batch(ex, m, ref, E0[::-1], 60, DT)
    for f in ("outcome", "steps_run", "tracking_cost", "final_error", "margin"):
        x, y = getattr(a, f), getattr(b, f)
        assert x.tobytes() == y.tobytes(), f  # bit for bit
        assert x.tobytes() == getattr(c, f)[::-1].tobytes(), f  # no state between starts
    assert sum(a.shares().values()) == pytest.approx(1.0)


def test_numpy_path_gives_the_same_loops(task):
    ref, m, _, ex, _ = task
    E0 = starts(ex, seed=3)
    a = simulate_batch(ex, m, ref, E0, 60, DT, keep=True, backend="numpy")
    b = simulate_batch(ex, m, ref, E0, 60, DT, keep=True, backend="numba")
    assert a.state is not None and b.state is not None
    assert a.state.tobytes() == b.state.tobytes()
    assert a.outcome.tobytes() == b.outcome.tobytes()


def test_bad_arguments(task):
    ref, m, _, ex, _ = task
    with pytest.raises(DimensionError, match=r"shape \(M, 3\)"):
        simulate_batch(ex, m, ref, np.zeros((4, 2)), 10, DT)
    with pytest.raises(DimensionError, match="start 1 holds NaN"):
        simulate_batch(ex, m, ref, np.array([[0, 0, 0], [np.nan, 0, 0]]), 10, DT)
    with pytest.raises(DimensionError, match=r"dt = 0\.2 s is not the design's sampling time"):
        simulate_batch(ex, m, ref, np.zeros((1, 3)), 10, 0.2)
    with pytest.raises(DimensionError, match="input_bounds"):
        simulate_batch(ex, m, ref, np.zeros((1, 3)), 10, DT, input_bounds=((0, 0), (1, np.inf)))
    with pytest.raises(DimensionError, match="control"):
        simulate_batch(object(), m, ref, np.zeros((1, 3)), 10, DT)
    assert icmpc.simulate_batch is simulate_batch
    with pytest.raises(DimensionError, match="no tracking model"):
        simulate_case(replace(_task("line")[4], model=None), ex, np.zeros((1, 3)))


# ---------------------------------------------------------------------- the kernel
def _control_or_none(ex: ExplicitInterpolationControl, x: np.ndarray) -> Any:
    try:
        return ex.control(x.copy())
    except InfeasibleError:
        return None


def _check_kernel(
    ex: ExplicitInterpolationControl,
    X: np.ndarray,
    kernels: tuple[ExplicitKernel, ExplicitKernel],
) -> None:
    kn, kp = kernels
    assert kn.backend == "numba" and kp.backend == "numpy"
    Un, Cn, Sn = kn.locate(X)
    Up, Cp, Sp = kp.locate(X)
    # the compiled and the numpy path: the same operations in the same order, bit for bit
    assert Sn.tobytes() == Sp.tobytes()
    assert Un.tobytes() == Up.tobytes() and Cn.tobytes() == Cp.tobytes()
    U, C, ok = kn.control_batch(X)
    for i, x in enumerate(X):
        r = _control_or_none(ex, x)
        assert ok[i] == (r is not None)
        if Sn[i] == ek.INFEASIBLE:
            assert r is None
        if r is None:
            continue
        if Sn[i] == ek.OK:  # the controller's fast path, bit for bit
            assert U[i].tobytes() == r.u.tobytes() and C[i] == r.c
        else:  # Omega (K x by BLAS in the controller) or handed to the controller
            np.testing.assert_allclose(U[i], r.u, rtol=0, atol=1e-15)
            assert C[i] == pytest.approx(r.c, abs=1e-15)
        st1, out = kn.locate_one(x.copy())
        assert st1 == Sn[i] and out[: kn.m].tobytes() == Un[i].tobytes()
        u1, c1 = kn.control(x)
        np.testing.assert_allclose(u1, r.u, rtol=0, atol=1e-15)
        assert c1 == pytest.approx(r.c, abs=1e-15)


def test_kernel_equals_the_controller(task):
    _, _, _, ex, _ = task
    rng = np.random.default_rng(4)
    X = np.vstack(
        [
            rng.uniform(-1, 1, (300, 3)),
            0.7 * ex.C_N.vertices,
            0.9 * ex.Omega.vertices,
            boundary_starts(ex),
            np.vstack([r.mean(axis=0) for r in ex.regions()[:50]]),
            np.vstack([r[0] for r in ex.regions()[:50]]),  # region vertices: on edges
        ]
    )
    name = "line" if isinstance(task[0], StraightLine) else "circle"
    _check_kernel(ex, X, _kernels(name))
    st_ = _kernels(name)[0].locate(X)[2]
    # every status occurs: the fallback to the controller is exercised too
    assert {ek.OK, ek.OMEGA, ek.INFEASIBLE, ek.FALLBACK} <= set(st_.tolist())


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(*[st.floats(-1.05, 1.05, allow_nan=False) for _ in range(3)]),
        min_size=1,
        max_size=20,
    )
)
# a signed zero (found by hypothesis): the numba path's K x must be +0.0, as numpy's K x + 0
@example(xs=[(-0.0, 0.0, 0.0), (0.0, -0.0, -0.0)])
def test_kernel_property(xs):
    _check_kernel(_task("line")[3], np.array(xs, dtype=float), _kernels("line"))


def test_numpy_fallback_without_numba(task, monkeypatch):
    """numba not importable: "auto" takes the numpy path (same results), "numba" is one
    DimensionError naming the fix; ICMPC_NO_NUMBA switches it off too."""
    _, _, _, ex, _ = task
    X = starts(ex)
    want = ExplicitKernel(ex, backend="numba").locate(X)
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delitem(sys.modules, "icmpc.control._explicit_numba", raising=False)
    monkeypatch.setattr(ek, "_numba_kernels", None)
    monkeypatch.setattr(ek, "_numba_error", "")
    assert not ek.numba_available()
    k = ExplicitKernel(ex)
    assert k.backend == "numpy"
    got = k.locate(X)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(want, got, strict=True))
    with pytest.raises(DimensionError, match=r"numba is not importable.*pip install numba"):
        ExplicitKernel(ex, backend="numba")
    monkeypatch.undo()
    monkeypatch.setenv("ICMPC_NO_NUMBA", "1")
    assert ExplicitKernel(ex).backend == "numpy"


def test_kernel_bad_inputs(task):
    _, _, _, ex, _ = task
    k = ExplicitKernel(ex)
    with pytest.raises(DimensionError, match=r"shape \(M, 3\)"):
        k.locate(np.zeros((2, 2)))
    with pytest.raises(DimensionError, match="NaN"):
        k.locate(np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(DimensionError, match="backend"):
        ExplicitKernel(ex, backend="cuda")  # type: ignore[arg-type]
    with pytest.raises(DimensionError, match="ExplicitInterpolationControl"):
        ExplicitKernel(object())  # type: ignore[arg-type]
    with pytest.raises(InfeasibleError):
        k.control(np.array([1.0, 1.0, 1.0]) * 5)
    # a state of the wrong layout goes through the checked path, not the compiled one
    st_, _ = k.locate_one(np.zeros(6)[::2])
    assert st_ == k.locate(np.zeros((1, 3)))[2][0]


def test_kernel_pickles(task):
    """A kernel sent to another process (e.g. a Dask worker) binds its compiled functions
    again: the same results after a pickle round trip."""
    _, _, _, ex, _ = task
    X = starts(ex)
    for backend in ("numba", "numpy"):
        k = ExplicitKernel(ex, backend=backend)
        k2 = pickle.loads(pickle.dumps(k))
        assert k2.backend == backend
        assert all(
            a.tobytes() == b.tobytes() for a, b in zip(k.locate(X), k2.locate(X), strict=True)
        )
        assert k2.locate_one(X[0].copy())[0] == k.locate(X[:1])[2][0]


def test_kernel_on_the_seeds_2d_design():
    """The kernel is not tied to the tracking task: the seed's 2-D explicit IC (one input,
    u = omega), random states, C_N's vertices just inside and outside, the regions' centres
    and vertices; every status occurs."""
    Xs, Us = seed_constraints()
    A, B = straight_line_error_model(1.0, 0.1)
    ex = ExplicitInterpolationControl.from_design(design_ic(A, B, Xs, Us, N=30))
    rng = np.random.default_rng(5)
    X = np.vstack(
        [
            rng.uniform(-5, 5, (300, 2)),
            (1 - 1e-9) * ex.C_N.vertices,
            (1 + 1e-10) * ex.C_N.vertices,
            np.vstack([r.mean(axis=0) for r in ex.regions()]),
            np.vstack([r[0] for r in ex.regions()]),
        ]
    )
    kernels = (ExplicitKernel(ex, backend="numba"), ExplicitKernel(ex, backend="numpy"))
    _check_kernel(ex, X, kernels)
    assert {ek.OK, ek.OMEGA, ek.INFEASIBLE, ek.FALLBACK} <= set(kernels[0].locate(X)[2].tolist())
