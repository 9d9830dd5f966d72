r"""Closed-loop simulation.

Two set-ups, as in the report:

- :func:`simulate_linear`: the seed's error-dynamics update :math:`x^+ = A_k x + B_k u`
  (Sections 1.2 and 1.3), with :math:`A_k, B_k` drawn from the vertex systems (1.12).
- :func:`simulate_tracking`: reference -> error -> controller -> input (plus the reference
  feed-forward where the model asks for it) -> the nonlinear unicycle (1.2), integrated
  exactly (Sections 1.4.2 and 2).

When the reference moves, a start can become infeasible (the report's open problem).
``on_infeasible`` chooses what happens: ``"raise"`` (default) raises the controller's
:class:`~icmpc.errors.InfeasibleError` with a note on the other two options;
``"freeze"`` holds the reference (stationary, zero feed-forward) until the error is back
inside the controller's feasible set, the report's own trick; soft state constraints are the
third option, for MPC: ``MPC(..., soft_state=True)``. ``"stop"`` (tracking only) ends the run
at that step and returns it (``Trajectory.infeasible_at``): what a region-of-attraction sweep
needs.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._check import (
    as_float_array,
    finite_vector,
    nonneg_int,
    one_of,
    positive_float,
    positive_int,
    show,
)
from .control.base import ICResult, MPCResult
from .control.mpc import MPC
from .errors import DimensionError, InfeasibleError
from .models import (
    ReferenceRange,
    TrackingModel,
    line_error,
    reference_range,
    robot_frame_error,
    unicycle_step,
    wrap_angle,
)
from .references import Circle, FigureEight, Reference, RefSamples, Sinusoid, StraightLine
from .sets import MatrixOrVertices, _system

__all__ = ["Trajectory", "simulate_linear", "simulate_tracking"]

Array = NDArray[np.float64]


class _StateController(Protocol):
    def control(self, x: ArrayLike) -> Any: ...


@dataclass(frozen=True)
class Trajectory:
    """A closed-loop run. Arrays over steps k = 0..K (states) or k = 0..K-1 (inputs).

    ``state`` is the plant state (the error x for :func:`simulate_linear`, the pose
    (x, y, theta) for :func:`simulate_tracking`); ``error`` the controller's error state;
    ``reference`` the reference pose (tracking only); ``c`` the interpolation coefficient
    (IC controllers only), ``cost`` the MPC cost (MPC only); ``frozen`` marks steps at which
    the reference was held."""

    t: Array
    state: Array
    error: Array
    u: Array
    solve_time: Array
    status: tuple[str, ...]
    reference: Array | None = None
    c: Array | None = None
    cost: Array | None = None
    frozen: NDArray[np.bool_] | None = None
    #: the step at which the controller found no admissible input (``on_infeasible="stop"``):
    #: the run ends there, the state and error at that step are the last rows
    infeasible_at: int | None = None
    #: whether the run stayed in the domain its design was built for
    #: (:func:`simulate_tracking` with a ``model``: its dt and the reference's range, checked
    #: before the first step): True; False only with ``check_domain=False`` (the design's
    #: guarantees do not hold for this run, :attr:`domain_note` says why); None where there
    #: is no design to check (no ``model``)
    domain_ok: bool | None = None
    #: why the run is outside its design's domain (empty when it is inside or unchecked)
    domain_note: str = ""

    @property
    def steps(self) -> int:
        return int(self.u.shape[0])


def _collect(results: list[Any]) -> tuple[Array | None, Array | None]:
    c = np.array([r.c for r in results]) if results and isinstance(results[0], ICResult) else None
    cost = (
        np.array([r.cost for r in results])
        if results and isinstance(results[0], MPCResult)
        else None
    )
    return c, cost


def simulate_linear(
    ctrl: _StateController,
    A: MatrixOrVertices,
    B: MatrixOrVertices,
    x0: ArrayLike,
    steps: int,
    dt: float = 1.0,
    alpha: ArrayLike | Literal["random"] | None = None,
    seed: int = 0,
) -> Trajectory:
    r"""The seed's error-dynamics closed loop :math:`x_{k+1} = A_k x_k + B_k u_k`.

    With several vertex systems, :math:`(A_k, B_k) = \sum_i \alpha_{i,k} (A_i, B_i)` (1.12):
    ``alpha`` is an array (steps, q) of convex weights, ``"random"`` (uniform on the simplex,
    seeded), or ``None`` (the first vertex system, nominal)."""
    who = "simulate_linear"
    if not callable(getattr(ctrl, "control", None)):
        raise DimensionError(
            f"{who}: ctrl must have a control(x) method, got {type(ctrl).__name__}"
        )
    As, Bs = _system(A, B)
    assert Bs is not None
    q = len(As)
    steps = positive_int(who, "steps", steps)
    dt = positive_float(who, "dt", dt)
    seed = nonneg_int(who, "seed", seed)
    x0 = finite_vector(who, "x0", x0, As[0].shape[0])
    if alpha is None:
        W = np.zeros((steps, q))
        W[:, 0] = 1.0
    elif isinstance(alpha, str):
        if alpha != "random":
            raise DimensionError(f"alpha must be an array, 'random' or None, got {alpha!r}")
        W = np.random.default_rng(seed).dirichlet(np.ones(q), size=steps)
    else:
        W = as_float_array(who, "alpha", alpha, f"convex weights of shape ({steps}, {q})")
        if (
            W.shape != (steps, q)
            or not np.all(np.isfinite(W))
            or np.any(W < -1e-12)
            or not np.allclose(W.sum(axis=1), 1.0)
        ):
            raise DimensionError(f"alpha must be convex weights of shape ({steps}, {q})")
    x = np.asarray(x0, dtype=float).reshape(-1)
    xs = [x]
    us, res = [], []
    for k in range(steps):
        r = ctrl.control(x)
        u = np.atleast_1d(r.u)
        Ak = sum(W[k, i] * As[i] for i in range(q))
        Bk = sum(W[k, i] * Bs[i] for i in range(q))
        x = Ak @ x + Bk @ u
        xs.append(x)
        us.append(u)
        res.append(r)
    c, cost = _collect(res)
    X = np.array(xs)
    return Trajectory(
        t=np.arange(steps + 1, dtype=float) * dt,
        state=X,
        error=X,
        u=np.array(us),
        solve_time=np.array([r.solve_time for r in res]),
        status=tuple(r.status for r in res),
        c=c,
        cost=cost,
    )


def _pose0(ref: RefSamples) -> Array:
    """The first pose of a window (its ``pose[0]`` without stacking the whole window)."""
    return np.array((ref.x[0], ref.y[0], ref.theta[0]))


def _pose_error(p: Array, ref: RefSamples, i: int) -> Array:
    """World-frame error (2.3) with the heading difference wrapped."""
    return np.array([p[0] - ref.x[i], p[1] - ref.y[i], float(wrap_angle(p[2] - ref.theta[i]))])


def _window(table: RefSamples, k: int, length: int) -> RefSamples:
    """Rows k, ..., k + length - 1 of a reference table, the heading shifted by a multiple of
    2 pi so that it starts in (-pi, pi] (as a window sampled on its own: its heading is
    unwrapped from the first sample's atan2)."""
    sl = slice(k, k + length)
    th = table.theta[sl]
    t0 = float(th[0])
    shift = t0 - math.atan2(math.sin(t0), math.cos(t0))
    return RefSamples(
        table.t[sl],
        table.x[sl],
        table.y[sl],
        th - shift if shift else th,
        table.v[sl],
        table.omega[sl],
    )


def _frozen(ref: RefSamples, length: int) -> RefSamples:
    """The first sample held for ``length`` samples, with zero speed and turn rate."""
    z = np.zeros(length)
    return RefSamples(
        ref.t[:1].repeat(length),
        ref.x[:1].repeat(length),
        ref.y[:1].repeat(length),
        ref.theta[:1].repeat(length),
        z + 1e-9,
        z,
    )


_BUILT_IN = (StraightLine, Circle, FigureEight, Sinusoid)


@functools.lru_cache(maxsize=32)
def _built_in_range(reference: Reference) -> ReferenceRange:
    """The range of a built-in reference (the same on every interval), once per reference."""
    return reference_range(reference)


def _immutable(reference: Reference) -> bool:
    """Whether the reference is a frozen dataclass (its range can be kept: it cannot change)."""
    params = getattr(type(reference), "__dataclass_params__", None)
    return bool(params is not None and params.frozen)


@functools.lru_cache(maxsize=64)
def _kept_range(reference: Reference, t_end: float, design: ReferenceRange) -> ReferenceRange:
    """:func:`_range_over` of a frozen reference of your own, once per (reference, t_end,
    design): its dense sampling costs about 0.1 s, more than a closed loop of 150 steps."""
    return _sampled_range_over(reference, t_end, design)


def _range_over(reference: Reference, t_end: float, design: ReferenceRange) -> ReferenceRange:
    """The reference's range over [0, t_end] (:func:`~icmpc.models.reference_range`).

    A built-in reference: its range (the same on every interval). A reference of your own:
    sampled over [0, t_end], or over one period if it declares a shorter one (its (v_r,
    omega_r) repeat). Where that range is outside ``design``, perhaps only by its sampling
    pad (a design's range sampled with a finer spacing can be tighter), it is sampled again
    10 times finer (ten pieces of the interval) before it is taken: both are sound, the
    finer one has a tenth of the pad. A frozen dataclass reference of your own is sampled
    once per (reference, t_end, design) and kept (:func:`_kept_range`)."""
    if type(reference) in _BUILT_IN:
        try:
            return _built_in_range(reference)
        except TypeError:  # a field that cannot be hashed (e.g. an array): not cached
            pass
    elif _immutable(reference):
        try:
            return _kept_range(reference, t_end, design)
        except TypeError:
            pass
    return _sampled_range_over(reference, t_end, design)


def _sampled_range_over(
    reference: Reference, t_end: float, design: ReferenceRange
) -> ReferenceRange:
    """:func:`_range_over` of a reference of your own, sampled (not kept)."""
    period = reference.cycle_time()
    if period is not None:
        t_end = min(
            t_end, positive_float(f"{type(reference).__name__}.cycle_time()", "the period", period)
        )
    rr = reference_range(reference, t_span=(0.0, t_end))
    if not design.outside(rr):
        return rr
    parts = [
        reference_range(reference, t_span=(t_end * i / 10, t_end * (i + 1) / 10)) for i in range(10)
    ]
    return ReferenceRange(
        min(p.v_min for p in parts),
        max(p.v_max for p in parts),
        min(p.omega_min for p in parts),
        max(p.omega_max for p in parts),
        max(p.dv_max for p in parts),
        max(p.domega_max for p in parts),
    )


def _domain(
    model: TrackingModel, reference: Reference, dt: float, steps: int, horizon: int
) -> tuple[str, str]:
    """Whether the run is inside the design's domain: ("", "") if so, else the problem (one
    phrase, the first one in full and the others named) and what to do about it."""
    problems: list[str] = []
    fixes: list[str] = []
    if abs(dt - model.dt) > 1e-12 * model.dt:
        problems.append(
            f"dt = {dt:g} s is not the design's sampling time {model.dt:g} s (its model and "
            "sets hold for one step of that dt only)"
        )
        fixes.append(
            f"simulate at dt = {model.dt:g}, or build the model at this dt with "
            f"tracking_model(..., dt={dt:g})"
        )
    t_end = (steps + horizon) * dt
    where = f"over t in [0, {t_end:.4g}] s"
    try:
        actual = _range_over(reference, t_end, model.reference)
    except DimensionError as e:
        problems.append(f"the reference's range {where} cannot be computed ({e})")
    else:
        out = model.reference.outside(actual)
        if out:
            problems.append(f"the reference {show(reference, 80)} {where}: {out[0]}")
            problems += out[1:]
            span = (
                f", t_span=(0, {t_end:.4g})"
                if type(reference) not in _BUILT_IN and reference.cycle_time() is None
                else ""
            )
            fixes.append(
                "build the model for this reference with "
                f"tracking_model(reference_range(reference{span}), ...)"
            )
    if not problems:
        return "", ""
    text = problems[0]
    if len(problems) > 1:
        text += " (also: " + "; ".join(problems[1:]) + ")"
    return text, "; ".join(fixes)


def _first_exit(model: TrackingModel, table: RefSamples | None, steps: int) -> str:
    """The note's tail naming the first step whose reference (v_r, omega_r) is outside the
    design's range ("" if no step's sample is, or without a table of the samples)."""
    if table is None:
        return ""
    r, tol = model.reference, 1e-9
    v, w = table.v[:steps], table.omega[:steps]
    bad = (
        (v > r.v_max + tol * max(1.0, abs(r.v_max)))
        | (v < r.v_min - tol * max(1.0, abs(r.v_min)))
        | (w > r.omega_max + tol * max(1.0, abs(r.omega_max)))
        | (w < r.omega_min - tol * max(1.0, abs(r.omega_min)))
    )
    k = np.flatnonzero(bad)
    if not k.size:
        return ""
    return f"; the reference's (v_r, omega_r) leaves the design's range first at step {k[0]} (t = {table.t[k[0]]:.4g} s)"


def simulate_tracking(
    ctrl: Any,
    reference: Reference,
    pose0: ArrayLike,
    steps: int,
    dt: float,
    speed: float | None = None,
    on_infeasible: Literal["raise", "freeze", "stop"] = "raise",
    model: TrackingModel | None = None,
    check_domain: bool = True,
) -> Trajectory:
    r"""Tracking with the nonlinear unicycle (exact integration).

    - An :class:`~icmpc.control.MPC` gets the pose and the reference window and returns
      :math:`u = (v, \omega)` (feed-forward included).
    - Any other controller (the IC family, Section 1.4.2) gets the straight-line error
      :func:`~icmpc.models.line_error` :math:`[e_1, e_2]` and returns :math:`\omega`; the robot
      drives at the constant ``speed`` (default: the reference speed), the v of (1.4). The
      reference must then be a :class:`~icmpc.references.StraightLine`.
    - With ``model`` (a :class:`~icmpc.models.TrackingModel`), the tracking IC: the
      controller gets the robot-frame error :func:`~icmpc.models.robot_frame_error`
      :math:`e = (e_1, e_2, e_3)` and returns the transformed input u; the reference's
      feed-forward is added back, :math:`(v, \omega) = (v_r\cos e_3 - u_1, \omega_r - u_2)`
      (:meth:`~icmpc.models.TrackingModel.plant_inputs`). Any reference. The trajectory's
      ``error`` holds e. A controller with ``uses_reference = True``
      (:class:`~icmpc.control.TrackingMPC`) gets the reference window too,
      ``control(e, window)``, sampled at k, ..., k + N.

    The design's domain. A model holds for the sampling time and the reference it was
    built for (its :attr:`~icmpc.models.TrackingModel.dt` and
    :attr:`~icmpc.models.TrackingModel.reference`, a
    :class:`~icmpc.models.ReferenceRange`); outside them the controller's guarantees
    (constraints met, c nonincreasing) are lost. So, with ``model``, before the first step:
    ``dt`` must equal the model's dt (relative 1e-12), and the reference's range over the
    run, :func:`~icmpc.models.reference_range` over [0, (steps + N) dt] (N the
    controller's horizon where it reads a reference window, else 1), must lie inside the
    model's range: speeds, turn rates and their rates, each within a relative 1e-9
    (:meth:`~icmpc.models.ReferenceRange.outside`). Otherwise a
    :class:`~icmpc.errors.DimensionError` of one line names the quantity, its value, the
    design's range and the fix. ``check_domain=False`` runs anyway and says so in the
    result: ``Trajectory.domain_ok`` is False and ``Trajectory.domain_note`` tells what is
    outside (and the first step whose (v_r, omega_r) leaves the range); inside the domain,
    ``domain_ok`` is True either way (None without a model).

    Raises
    ------
    DimensionError
        On bad arguments, and (with ``model``, unless ``check_domain=False``) on a dt or a
        reference outside the design's domain.
    InfeasibleError
        With ``on_infeasible="raise"``, at the first step without an admissible input.
    """
    who = "simulate_tracking"
    steps = positive_int(who, "steps", steps)
    dt = positive_float(who, "dt", dt)
    one_of(who, "on_infeasible", on_infeasible, ("raise", "freeze", "stop"))
    if not isinstance(reference, Reference):
        raise DimensionError(
            f"{who}: reference must be a Reference (StraightLine, Circle, ...), got "
            f"{type(reference).__name__}"
        )
    if not callable(getattr(ctrl, "control", None)):
        raise DimensionError(f"{who}: ctrl must have a control method, got {type(ctrl).__name__}")
    pose0 = finite_vector(who, "pose0 (x, y, theta)", pose0, 3)
    if speed is not None:
        speed = positive_float(who, "speed", speed)
    is_mpc = isinstance(ctrl, MPC)
    tracking = model is not None and not is_mpc
    if not is_mpc and not tracking and not isinstance(reference, StraightLine):
        raise DimensionError(
            "the IC controllers track a straight line (Section 1.4.2); give a StraightLine "
            f"reference, or use MPC for a {type(reference).__name__}"
        )
    if not isinstance(check_domain, bool):
        raise DimensionError(f"{who}: check_domain must be True or False, got {show(check_domain)}")
    wants_window = tracking and bool(getattr(ctrl, "uses_reference", False))
    horizon = ctrl.N if is_mpc or wants_window else 1
    domain_ok: bool | None = None
    domain_note = ""
    if tracking and model is not None:
        problem, fix = _domain(model, reference, dt, steps, horizon)
        if problem and check_domain:
            raise DimensionError(
                f"{who}: outside the design's domain: {problem}; {fix + ', or ' if fix else ''}"
                "pass check_domain=False to run without the design's guarantee"
            )
        domain_ok = not problem
        if problem:
            domain_note = (
                f"check_domain=False: the design's guarantee does not hold for this run: {problem}"
            )
    v_robot = (
        (reference.speed if isinstance(reference, StraightLine) else 1.0)
        if speed is None
        else speed
    )
    pose = np.asarray(pose0, dtype=float).reshape(3)
    tau = 0.0  # reference time: advances with the clock unless the reference is frozen
    poses, refs, errs, us, res, frozen = [pose], [], [], [], [], []
    stopped: int | None = None

    def attempt(p: Array, window: RefSamples, k: int) -> tuple[Any, Array]:
        if is_mpc:
            e = _pose_error(p, window, 0)
            return ctrl.control(p, window, step=k), e
        if tracking:
            e = robot_frame_error(p, _pose0(window))
            return (ctrl.control(e, window) if wants_window else ctrl.control(e)), e
        assert isinstance(reference, StraightLine)
        e = line_error(p, (window.x[0], window.y[0]), reference.heading)
        return ctrl.control(e), e

    # the reference at every step's window in one call (times k dt): a window is a slice of
    # it while the reference runs with the clock; after a freeze, sampled per step at tau
    try:
        table: RefSamples | None = reference.sample(dt * np.arange(steps + horizon + 1))
    except DimensionError:  # e.g. a reference that stops later: found when it is reached
        table = None
    if domain_note and model is not None:
        domain_note += _first_exit(model, table, steps)
    for k in range(steps):
        win = (
            _window(table, k, horizon + 1)
            if table is not None
            else reference.sample(tau + dt * np.arange(horizon + 1))
        )
        held = False
        try:
            r, e = attempt(pose, win, k)
        except InfeasibleError as err:
            if on_infeasible == "stop":
                stopped = k
                break
            if on_infeasible == "raise":
                raise InfeasibleError(
                    f"step {k} (t = {k * dt:.3g} s): {err}. Options: "
                    "simulate_tracking(..., on_infeasible='freeze') holds the reference until the "
                    "error is back inside the feasible set; MPC(..., soft_state=True) softens the "
                    "state constraints"
                ) from err
            held = True
            if table is not None:  # from here on, sampled per step at the held time
                tau, table = k * dt, None
            tau -= dt  # the reference stays where it was
            win = _frozen(reference.sample(tau + dt * np.arange(horizon + 1)), horizon + 1)
            try:
                r, e = attempt(pose, win, k)
            except InfeasibleError as err2:
                raise InfeasibleError(
                    f"step {k}: infeasible even with the reference frozen: {err2}"
                ) from err2
        u = np.atleast_1d(r.u)
        if is_mpc:
            u_plant = u
        elif tracking:
            assert model is not None
            u_plant = model.plant_inputs(e, float(win.v[0]), float(win.omega[0]), u)
        else:
            u_plant = np.array([v_robot, float(u[0])])
        refs.append(_pose0(win))
        errs.append(e)
        us.append(u_plant)
        res.append(r)
        frozen.append(held)
        pose = unicycle_step(pose, u_plant, dt)
        poses.append(pose)
        tau += dt
    k_end = len(poses) - 1
    last = _window(table, k_end, 1) if table is not None else reference.sample(tau)
    refs.append(last.pose[0])
    if is_mpc:
        errs.append(_pose_error(pose, last, 0))
    elif tracking:
        errs.append(robot_frame_error(pose, last.pose[0]))
    else:
        assert isinstance(reference, StraightLine)
        errs.append(line_error(pose, (last.x[0], last.y[0]), reference.heading))
    c, cost = _collect(res)
    return Trajectory(
        t=np.arange(len(poses), dtype=float) * dt,
        state=np.array(poses),
        error=np.array(errs),
        u=np.array(us) if us else np.zeros((0, 2)),
        solve_time=np.array([r.solve_time for r in res]),
        status=tuple(r.status for r in res),
        reference=np.array(refs),
        c=c,
        cost=cost,
        frozen=np.array(frozen, dtype=bool),
        infeasible_at=stopped,
        domain_ok=domain_ok,
        domain_note=domain_note,
    )
