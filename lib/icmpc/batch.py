r"""Batch closed loops: M starts of the tracking IC stepped at once on the exact unicycle.

:func:`simulate_batch` is :func:`~icmpc.simulate.simulate_tracking` (with ``model``,
``on_infeasible="stop"``) for M starting errors at once, followed by the study's
classification (:func:`icmpc.study.evaluate`), without keeping the trajectories unless asked.
At step k, for every start still running,

.. math::

    e_k = \mathrm{err}(p_k, r_k), \quad u_k = \kappa(e_k), \quad
    (v_k, \omega_k) = (v_{r,k}\cos e_{3,k} - u_{1,k},\ \omega_{r,k} - u_{2,k}), \quad
    p_{k+1} = \phi_{\Delta t}(p_k, v_k, \omega_k),

with err the robot-frame error (:func:`~icmpc.models.robot_frame_error`), :math:`\kappa`
the controller, :math:`\phi` the exact unicycle step (:func:`~icmpc.models.unicycle_step`)
and :math:`r_k` the reference at :math:`k\Delta t` (one table for all starts). A start whose
error has no admissible input (the explicit IC: outside :math:`C_N`) stops at that step,
"infeasible at step k", and is masked out of the later steps; a start outside :math:`C_N`
is infeasible at step 0.

Each start's metrics, as :func:`icmpc.study.evaluate` defines them (accumulated along the
run, so no trajectory is stored): over the rows :math:`e_0, \dots, e_K` (K the steps run)
the worst normalized state margin :math:`\min_{k,j} (g_j - F_j e_k)/g_j` of the box X, over
the applied inputs the worst normalized input margin
:math:`\min_{k,i} \min(u_{k,i} - lo_i, hi_i - u_{k,i}) / ((hi_i - lo_i)/2)` (1 without
steps), the tracking cost :math:`\sum_{k<K} e_k^T Q e_k + \tilde u_k^T R \tilde u_k`
(:math:`\tilde u_k = (v_{r,k}\cos e_{3,k} - v_k, \omega_{r,k} - \omega_k)`, the transformed
inputs recomputed from the applied ones, as the study does), the 2 % settling time
(:func:`~icmpc.metrics.settling_time`), the final error :math:`\|e_K\|`, and the outcome:
``violated`` (margin below :data:`VIOLATION_TOL`), else ``infeasible`` (stopped), else
``converged`` (:math:`\|e_K\| \le` ``converge_tol``), else ``not_converged``. Cost and settling
time are NaN for a run that stopped (the study's None).

Controllers that act on a batch: :class:`~icmpc.control.ExplicitInterpolationControl`
(point location and the affine law for all running starts in one pass,
:class:`~icmpc.control.explicit_kernel.ExplicitKernel`, compiled by numba where installed;
the LQR law inside :math:`\Omega` is part of it), :class:`~icmpc.control.VertexControl`
(numpy) and :class:`~icmpc.control.TrackingMPC` (MPC1 and MPC2: the condensed QP of the
step's reference window once, then the QPs of all running starts by a compiled dual
active-set solver, :mod:`icmpc.control.batch_qp`, each start warm-started from its own
working set). Any other controller is called start by start: with ``control(e)``, or with
``control(e, window)`` and the window of each step where it reads the reference (the robust
MPCs). Equal to the per-start loop to rounding (the tests: 1e-12 on states and inputs for
the IC, 1e-9 for the MPCs, whose two QP solvers each stop at a primal tolerance of 1e-10;
identical outcomes).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._check import positive_float, positive_int, show
from .control.batch_qp import INFEASIBLE as INFEASIBLE_QP
from .control.batch_qp import OK as OK_QP
from .control.batch_qp import BatchQP, numba_qp_available
from .control.explicit import ExplicitInterpolationControl
from .control.explicit_kernel import ExplicitKernel
from .control.mpc import TrackingMPC
from .control.vertex import VertexControl
from .errors import DimensionError, InfeasibleError
from .models import TrackingModel, wrap_angle
from .polytope import Polytope
from .references import Reference, RefSamples
from .simulate import _domain, _window

__all__ = [
    "OUTCOMES",
    "VIOLATION_TOL",
    "BatchResult",
    "batch_controller",
    "simulate_batch",
    "simulate_case",
]

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
#: the outcome codes of :attr:`BatchResult.outcome` index this tuple (as in icmpc.study)
OUTCOMES = ("converged", "infeasible", "violated", "not_converged")
#: a normalized margin below -1e-9 is a violation (as in icmpc.study)
VIOLATION_TOL = 1e-9
#: starts per chunk of :func:`simulate_batch` (the working set of one pass)
DEFAULT_CHUNK = 16384

#: a batch controller: (errors (M, 3), the step k, the starts' indices in the chunk (M,))
#: -> (inputs (M, m), c (M,) or NaN, feasible (M,))
BatchControl = Callable[[Array, int, NDArray[np.int64]], tuple[Array, Array, BoolArray]]
#: the reference window of step k (rows k, ..., k + N of simulate_tracking's table)
Windows = Callable[[int], RefSamples]


@dataclass(frozen=True)
class BatchResult:
    """The outcomes and metrics of M closed loops (arrays over the starts, in their order).

    ``outcome`` indexes :data:`OUTCOMES`; ``infeasible_at`` is -1 for a run that completed;
    ``tracking_cost`` and ``settling_time`` are NaN for a run that stopped. With
    ``keep=True`` in :func:`simulate_batch`: ``state`` and ``error`` (M, steps + 1, 3),
    ``u`` (M, steps, 2) (applied (v, omega)), ``c`` (M, steps), NaN after a run stopped
    (the row of the stopping step is kept: the state and error at which it stopped)."""

    outcome: NDArray[np.int8]
    steps_run: NDArray[np.int64]
    infeasible_at: NDArray[np.int64]
    tracking_cost: Array
    settling_time: Array
    final_error: Array
    state_margin: Array
    input_margin: Array
    margin: Array
    dt: float
    domain_ok: bool = True
    domain_note: str = ""
    state: Array | None = None
    error: Array | None = None
    u: Array | None = None
    c: Array | None = None

    @property
    def starts(self) -> int:
        return int(self.outcome.shape[0])

    def outcome_names(self) -> list[str]:
        """The outcomes as words (:data:`OUTCOMES`)."""
        return [OUTCOMES[int(o)] for o in self.outcome]

    def shares(self) -> dict[str, float]:
        """The share of each outcome over the starts."""
        n = max(1, self.starts)
        return {o: float(np.sum(self.outcome == i)) / n for i, o in enumerate(OUTCOMES)}

    def records(self) -> list[dict[str, Any]]:
        """One dict per start with the keys of :func:`icmpc.study.evaluate` (None for the
        cost and settling time of a run that stopped; no ``"times"``: a batch has no
        per-step compute time of one start)."""
        out = []
        for i in range(self.starts):
            done = int(self.infeasible_at[i]) < 0
            out.append(
                {
                    "outcome": OUTCOMES[int(self.outcome[i])],
                    "steps_run": int(self.steps_run[i]),
                    "infeasible_at": int(self.infeasible_at[i]),
                    "tracking_cost": float(self.tracking_cost[i]) if done else None,
                    "settling_time": float(self.settling_time[i]) if done else None,
                    "final_error": float(self.final_error[i]),
                    "state_margin": float(self.state_margin[i]),
                    "input_margin": float(self.input_margin[i]),
                    "margin": float(self.margin[i]),
                }
            )
        return out


# ---------------------------------------------------------------------- controllers
def _explicit(
    ctrl: ExplicitInterpolationControl, backend: Literal["auto", "numba", "numpy"]
) -> BatchControl:
    kern = ExplicitKernel(ctrl, backend=backend)

    def control(E: Array, k: int, who: NDArray[np.int64]) -> tuple[Array, Array, BoolArray]:
        return kern.control_batch(E)

    return control


def _vertex(ctrl: VertexControl) -> BatchControl:
    r"""Vertex control (App. B, eqs. (B.6)-(B.7)) on the rows of E: the gauge
    :math:`\max_j F_j x / g_j`, the facet of the largest, the simplex of that facet with the
    largest smallest coordinate :math:`X_s^{-1} x`, and :math:`u = K_s x` made admissible;
    infeasible where the gauge exceeds 1 + tol (:meth:`VertexControl.control`)."""
    Fg, Xinv, K, by = ctrl._Fg, ctrl._Xinv, ctrl._K, ctrl._by_facet
    inputs, tol, m = ctrl.inputs, ctrl.tol, ctrl.m

    def control(E: Array, k: int, who: NDArray[np.int64]) -> tuple[Array, Array, BoolArray]:
        M = E.shape[0]
        U = np.zeros((M, m))
        r = np.einsum("ij,kj->ki", Fg, E)
        j = np.argmax(r, axis=1)
        rmax = r[np.arange(M), j]
        gam = np.maximum(0.0, rmax)
        ok = ~(gam > 1 + tol)
        region = np.full(M, -1)
        for f in np.unique(j[ok & (rmax > 0)]):
            rows = np.flatnonzero(ok & (rmax > 0) & (j == f))
            cands = by[int(f)]
            if len(cands) == 1:
                region[rows] = cands[0]
                continue
            beta = np.einsum("sij,kj->ksi", Xinv[cands], E[rows])
            region[rows] = cands[np.argmax(beta.min(axis=2), axis=1)]
        has = region >= 0
        U[has] = np.einsum("kij,kj->ki", K[region[has]], E[has])
        for i in np.flatnonzero(has):
            U[i] = inputs.admissible(U[i])
        return U, np.full(M, np.nan), ok

    return control


def _per_state(ctrl: Any, windows: Windows | None = None) -> BatchControl:
    """Any controller with control(e), or control(e, window) (``windows``: a controller that
    reads the reference, e.g. an MPC): called start by start."""

    def control(E: Array, k: int, who: NDArray[np.int64]) -> tuple[Array, Array, BoolArray]:
        M = E.shape[0]
        ok = np.zeros(M, dtype=bool)
        U: Array | None = None
        C = np.full(M, np.nan)
        win = None if windows is None else windows(k)
        for i in range(M):
            try:
                r = ctrl.control(E[i].copy()) if win is None else ctrl.control(E[i].copy(), win)
            except InfeasibleError:
                continue
            u = np.atleast_1d(np.asarray(r.u, dtype=float))
            if U is None:
                U = np.zeros((M, u.shape[0]))
            U[i] = u
            c = getattr(r, "c", None)
            if c is not None:
                C[i] = float(c)
            ok[i] = True
        return (np.zeros((M, 2)) if U is None else U), C, ok

    return control


def _per_start_copies(ctrl: Any, windows: Windows) -> BatchControl:
    """A controller that keeps state between steps (an MPC's warm-started workspace),
    called per state: one :meth:`fresh` copy per start, kept while the start runs, so every
    start sees what the per-start loop gives it (bit for bit) whatever the others solve."""
    copies: dict[int, Any] = {}

    def control(E: Array, k: int, who: NDArray[np.int64]) -> tuple[Array, Array, BoolArray]:
        if k == 0:
            copies.clear()
        running = set(who.tolist())
        for s in [s for s in copies if s not in running]:
            del copies[s]
        M = E.shape[0]
        ok = np.zeros(M, dtype=bool)
        U = np.zeros((M, ctrl.m))
        win = windows(k)
        for i, s in enumerate(who.tolist()):
            c = copies.get(s)
            if c is None:
                c = copies[s] = ctrl.fresh()
            try:
                U[i] = c.control(E[i].copy(), win).u
            except InfeasibleError:
                continue
            ok[i] = True
        return U, np.full(M, np.nan), ok

    return control


def _tracking_mpc(ctrl: TrackingMPC, windows: Windows, starts: int) -> BatchControl:
    r""":class:`~icmpc.control.TrackingMPC` on a batch: per step, the condensed QP of the
    step's window once (the controller's own cache), the QPs of all running starts by the
    compiled dual active-set solver (:class:`~icmpc.control.batch_qp.BatchQP`; each start
    warm-started from its own working set of its previous step), the first input projected
    into U. A state outside X is refused as :meth:`TrackingMPC.control` refuses it; a state
    the compiled solver does not finish or finds infeasible is solved by the controller
    itself (a :meth:`~TrackingMPC.fresh` copy: DAQP from a cold start, an infeasible verdict
    confirmed by the phase-1 LP), and that start's next step starts cold."""
    if starts < 1:
        raise DimensionError(
            f"batch_controller: a TrackingMPC needs starts >= 1 (one working set each), got "
            f"{starts}"
        )
    solver = BatchQP(ctrl.N * ctrl.m, ctrl.m, starts)
    Fx, gxt = ctrl._Fx, ctrl._gx_tol
    box = ctrl.inputs._box

    def control(E: Array, k: int, who: NDArray[np.int64]) -> tuple[Array, Array, BoolArray]:
        M = E.shape[0]
        if k == 0:  # a new chunk of starts: every working set starts cold
            solver.WN[:] = 0
        qp = ctrl._qp_of(windows(k))
        ok = ~np.any(gxt < E @ Fx.T, axis=1)
        U = np.zeros((M, ctrl.m))
        run = np.flatnonzero(ok)
        Z, flags = solver.solve(qp, E[run], who[run])
        good = flags == OK_QP
        # the solver's infeasible verdict, confirmed by the phase-1 LP (as the controller
        # confirms DAQP's): no admissible input sequence beyond 1e-9, the start stops
        for i in np.flatnonzero(flags == INFEASIBLE_QP):
            x = E[run[i]]
            if solver.infeasibility_bound(qp, x, int(i)) > 2e-9 or ctrl._phase1(qp, x)[0] > 1e-9:
                ok[run[i]] = False
                flags[i] = OK_QP - 1  # decided: neither solved nor handed on
        undecided = run[(flags != OK_QP) & (flags != OK_QP - 1)]
        if box is not None:
            U[run[good]] = np.minimum(np.maximum(Z[good], box[0]), box[1])
        else:
            for i in np.flatnonzero(good):
                U[run[i]] = ctrl.inputs.admissible(Z[i].copy())
        for i in undecided:
            solver.forget(who[i : i + 1])
            try:
                U[i] = ctrl.fresh()._solve(qp, E[i].copy(), 0.0).u
            except InfeasibleError:
                ok[i] = False
        return U, np.full(M, np.nan), ok

    return control


def batch_controller(
    ctrl: Any,
    backend: Literal["auto", "numba", "numpy"] = "auto",
    windows: Windows | None = None,
    starts: int = 0,
) -> BatchControl:
    """The batch form of a controller: (E (M, n), step k, the starts' indices ``who``) ->
    (U (M, m), c (M,), feasible (M,)).

    :class:`~icmpc.control.ExplicitInterpolationControl`: its kernel (``backend`` chooses
    numba or numpy; see :class:`~icmpc.control.explicit_kernel.ExplicitKernel`);
    :class:`~icmpc.control.VertexControl`: numpy; :class:`~icmpc.control.TrackingMPC`:
    the compiled QP solver over the batch (numba; ``backend="numpy"`` or without numba: the
    controller called per state), the step's reference window from ``windows`` and one
    working set for each of ``starts`` starts (``who`` indexes them); another controller
    that reads the reference (``uses_reference``): called per state with the window;
    anything else with ``control(e)``: one call per state. c is NaN where the controller
    has none."""
    if isinstance(ctrl, ExplicitInterpolationControl):
        return _explicit(ctrl, backend)
    if isinstance(ctrl, VertexControl):
        return _vertex(ctrl)
    if getattr(ctrl, "uses_reference", False):
        if windows is None:
            raise DimensionError(
                f"batch_controller: {type(ctrl).__name__} reads the reference window "
                "(uses_reference): pass windows (simulate_batch does)"
            )
        if not callable(getattr(ctrl, "control", None)):
            raise DimensionError(
                f"simulate_batch: the controller must have a control(e, window) method, got "
                f"{type(ctrl).__name__}"
            )
        if isinstance(ctrl, TrackingMPC):
            if backend != "numpy" and numba_qp_available():
                return _tracking_mpc(ctrl, windows, starts)
            if backend == "numba":
                raise DimensionError(
                    "batch_controller: backend='numba' needs numba (pip install numba; "
                    "unset ICMPC_NO_NUMBA), or pass backend='auto' for the per-state path"
                )
            return _per_start_copies(ctrl, windows)
        return _per_state(ctrl, windows)
    if not callable(getattr(ctrl, "control", None)):
        raise DimensionError(
            f"simulate_batch: the controller must have a control(e) method, got {type(ctrl).__name__}"
        )
    return _per_state(ctrl)


# ---------------------------------------------------------------------- the loop
@dataclass(frozen=True)
class _Table:
    """The reference at every step, as simulate_tracking's windows see it."""

    x: Array
    y: Array
    theta: Array  # each shifted by the multiple of 2 pi that puts it in (-pi, pi]
    v: Array
    omega: Array


def _table(reference: Reference, steps: int, dt: float) -> _Table:
    try:
        tab = reference.sample(dt * np.arange(steps + 2))
    except DimensionError as e:
        raise DimensionError(
            f"simulate_batch: the reference {show(reference, 60)} cannot be sampled over the "
            f"run's {steps} steps ({e}); simulate it start by start with simulate_tracking"
        ) from e
    th = tab.theta
    # simulate._window: th - (th0 - atan2(sin th0, cos th0)) where that shift is nonzero
    shifted = np.array(
        [
            t - s if s else t
            for t, s in ((t, t - math.atan2(math.sin(t), math.cos(t))) for t in th.tolist())
        ]
    )
    return _Table(tab.x, tab.y, shifted, tab.v, tab.omega)


def _errors(P: Array, rx: float, ry: float, rth: float) -> Array:
    """:func:`~icmpc.models.robot_frame_error` of the rows of P against one reference pose
    (the same operations, elementwise)."""
    dx, dy = rx - P[:, 0], ry - P[:, 1]
    c, s = np.cos(P[:, 2]), np.sin(P[:, 2])
    out: Array = np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(rth - P[:, 2])], -1)
    return out


def _step(P: Array, v: Array, w: Array, dt: float) -> Array:
    """:func:`~icmpc.models.unicycle_step` on the rows of P (the same operations)."""
    h = 0.5 * w * dt
    s = v * dt * np.sinc(h / np.pi)
    return np.stack(
        [P[:, 0] + s * np.cos(P[:, 2] + h), P[:, 1] + s * np.sin(P[:, 2] + h), P[:, 2] + w * dt],
        -1,
    )


def _start_poses(reference: Reference, E0: Array) -> Array:
    """:func:`~icmpc.models.pose_from_error` of each start against the reference at t = 0."""
    r = reference.sample(0.0).pose[0]
    th = r[2] - E0[:, 2]
    c, s = np.cos(th), np.sin(th)
    return np.stack(
        [r[0] - (c * E0[:, 0] - s * E0[:, 1]), r[1] - (s * E0[:, 0] + c * E0[:, 1]), th], -1
    )


def _check_box(lo: Any, hi: Any) -> tuple[Array, Array]:
    lo_ = np.asarray(lo, dtype=float).reshape(-1)
    hi_ = np.asarray(hi, dtype=float).reshape(-1)
    if lo_.shape != (2,) or hi_.shape != (2,) or not np.all(np.isfinite(np.r_[lo_, hi_])):
        raise DimensionError(
            "simulate_batch: input_bounds must be ((v_min, omega_min), (v_max, omega_max)), "
            f"finite, got {show((lo, hi))}"
        )
    if not np.all(hi_ > lo_):
        raise DimensionError(f"simulate_batch: input_bounds need hi > lo, got {show((lo, hi))}")
    return lo_, hi_


def simulate_batch(
    controller: Any,
    model: TrackingModel,
    reference: Reference,
    E0: ArrayLike,
    steps: int,
    dt: float,
    *,
    Q: ArrayLike = (1.0, 1.0, 0.5),
    R: ArrayLike = (0.1, 0.1),
    converge_tol: float = 0.01,
    X: Polytope | None = None,
    input_bounds: tuple[ArrayLike, ArrayLike] | None = None,
    keep: bool = False,
    chunk: int = DEFAULT_CHUNK,
    backend: Literal["auto", "numba", "numpy"] = "auto",
    check_domain: bool = True,
) -> BatchResult:
    r"""M closed loops of the tracking IC from the starting errors E0 (rows), stepped at once
    (module docstring): :func:`~icmpc.simulate.simulate_tracking` with ``model`` and
    ``on_infeasible="stop"`` per start, from the pose
    :func:`~icmpc.models.pose_from_error` of the reference at t = 0, then the
    classification of :func:`icmpc.study.evaluate`.

    Parameters
    ----------
    controller
        An :class:`~icmpc.control.ExplicitInterpolationControl`, a
        :class:`~icmpc.control.VertexControl` or a :class:`~icmpc.control.TrackingMPC`
        (batched), or any controller with ``control(e)``, or ``control(e, window)`` where
        it reads the reference (called per start).
    model, reference, steps, dt
        As :func:`~icmpc.simulate.simulate_tracking` (the design's domain is checked the
        same way; ``check_domain=False`` runs anyway and says so in the result).
    E0
        Starting errors, shape (M, 3), finite.
    Q, R
        The tracking cost's weights (diagonals or matrices; default: the study's).
    converge_tol
        Converged: the final full error at most this (and nothing violated).
    X
        The state box of the margins (default: ``model.X``).
    input_bounds
        (lo, hi) of the applied (v, omega) (default: the model's ``v_bounds`` and
        ``omega_bounds``, as the study's cases).
    keep
        Keep the trajectories (memory M (steps + 1) 11 floats; for tests and small M).
    chunk
        Starts per pass (the result does not depend on it).
    backend
        The compiled kernels (the explicit IC's, the MPC's QP solver): ``"auto"``
        (numba where installed), ``"numba"`` or ``"numpy"`` (the explicit IC in numpy, an
        MPC called per state, one :meth:`~icmpc.control.TrackingMPC.fresh` copy per
        start).

    Raises
    ------
    DimensionError
        On bad arguments, or a run outside the design's domain (unless
        ``check_domain=False``).
    """
    who = "simulate_batch"
    if not isinstance(model, TrackingModel):
        raise DimensionError(f"{who}: model must be a TrackingModel, got {type(model).__name__}")
    if not isinstance(reference, Reference):
        raise DimensionError(
            f"{who}: reference must be a Reference, got {type(reference).__name__}"
        )
    steps = positive_int(who, "steps", steps)
    dt = positive_float(who, "dt", dt)
    chunk = positive_int(who, "chunk", chunk)
    converge_tol = positive_float(who, "converge_tol", converge_tol)
    if not isinstance(keep, bool) or not isinstance(check_domain, bool):
        raise DimensionError(f"{who}: keep and check_domain must be True or False")
    E0_ = np.asarray(E0, dtype=float)
    if E0_.ndim != 2 or E0_.shape[1] != 3:
        raise DimensionError(f"{who}: E0 must be starting errors of shape (M, 3), got {E0_.shape}")
    if not np.all(np.isfinite(E0_)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(E0_), axis=1))[0])
        raise DimensionError(f"{who}: start {bad} holds NaN or inf: {E0_[bad]}")
    Q_ = np.asarray(Q, dtype=float)
    R_ = np.asarray(R, dtype=float)
    Q_ = np.diag(Q_) if Q_.ndim == 1 else Q_
    R_ = np.diag(R_) if R_.ndim == 1 else R_
    if Q_.shape != (3, 3) or R_.shape != (2, 2):
        raise DimensionError(f"{who}: Q must be 3 x 3 and R 2 x 2, got {Q_.shape} and {R_.shape}")
    Xs = model.X if X is None else X
    if not isinstance(Xs, Polytope) or Xs.dim != 3:
        raise DimensionError(f"{who}: X must be a Polytope in R^3, got {show(Xs)}")
    lo, hi = _check_box(
        *(
            ((model.v_bounds[0], model.omega_bounds[0]), (model.v_bounds[1], model.omega_bounds[1]))
            if input_bounds is None
            else input_bounds
        )
    )
    reads = bool(getattr(controller, "uses_reference", False))
    horizon = int(getattr(controller, "N", 1)) if reads else 1
    problem, fix = _domain(model, reference, dt, steps, horizon)
    if problem and check_domain:
        raise DimensionError(
            f"{who}: outside the design's domain: {problem}; {fix + ', or ' if fix else ''}"
            "pass check_domain=False to run without the design's guarantee"
        )
    windows: Windows | None = None
    if reads:  # the windows of simulate_tracking: slices of one table
        try:
            wtab = reference.sample(dt * np.arange(steps + horizon + 1))
        except DimensionError as e:
            raise DimensionError(
                f"{who}: the reference {show(reference, 60)} cannot be sampled over the run's "
                f"{steps} steps and the controller's horizon {horizon} ({e}); simulate it "
                "start by start with simulate_tracking"
            ) from e

        def windows(k: int) -> RefSamples:
            return _window(wtab, k, horizon + 1)

    ctrl = batch_controller(controller, backend, windows, max(1, min(chunk, E0_.shape[0])))
    tab = _table(reference, steps, dt)
    Fx, gx, _ = Xs._normalized
    M = E0_.shape[0]
    out: dict[str, Any] = {
        "outcome": np.zeros(M, dtype=np.int8),
        "steps_run": np.zeros(M, dtype=np.int64),
        "infeasible_at": np.full(M, -1, dtype=np.int64),
        "tracking_cost": np.full(M, np.nan),
        "settling_time": np.full(M, np.nan),
        "final_error": np.zeros(M),
        "state_margin": np.zeros(M),
        "input_margin": np.zeros(M),
    }
    traj: dict[str, Array] = {}
    if keep:
        traj = {
            "state": np.full((M, steps + 1, 3), np.nan),
            "error": np.full((M, steps + 1, 3), np.nan),
            "u": np.full((M, steps, 2), np.nan),
            "c": np.full((M, steps), np.nan),
        }
    for a in range(0, M, chunk):
        sl = slice(a, min(M, a + chunk))
        _run_chunk(
            ctrl,
            tab,
            E0_[sl],
            steps,
            dt,
            Q_,
            R_,
            Fx,
            gx,
            lo,
            hi,
            reference,
            {k: v[sl] for k, v in out.items()},
            {k: v[sl] for k, v in traj.items()},
        )
    margin = np.minimum(out["state_margin"], out["input_margin"])
    stopped = out["infeasible_at"] >= 0
    outcome = np.where(
        margin < -VIOLATION_TOL,
        2,
        np.where(stopped, 1, np.where(out["final_error"] <= converge_tol, 0, 3)),
    ).astype(np.int8)
    return BatchResult(
        outcome=outcome,
        steps_run=out["steps_run"],
        infeasible_at=out["infeasible_at"],
        tracking_cost=out["tracking_cost"],
        settling_time=out["settling_time"],
        final_error=out["final_error"],
        state_margin=out["state_margin"],
        input_margin=out["input_margin"],
        margin=margin,
        dt=dt,
        domain_ok=not problem,
        domain_note=(
            f"check_domain=False: the design's guarantee does not hold for this run: {problem}"
            if problem
            else ""
        ),
        state=traj.get("state"),
        error=traj.get("error"),
        u=traj.get("u"),
        c=traj.get("c"),
    )


def _quad(cols: list[Array], W: Array) -> Array:
    """The quadratic form :math:`z^T W z` of the rows z (given as columns), term by term
    (the zero entries of W skipped)."""
    acc = np.zeros(cols[0].shape[0])
    for i, j in zip(*np.nonzero(W), strict=True):
        acc = acc + float(W[i, j]) * cols[i] * cols[j]
    return acc


def simulate_case(case: Any, controller: Any, E0: ArrayLike, **kw: Any) -> BatchResult:
    """:func:`simulate_batch` with the task's own settings, read from a study task
    (:class:`icmpc.study.Case`, or anything with its attributes): its model, reference,
    steps, dt, Q, R, converge_tol, X and input_bounds; ``kw`` passes the rest (``keep``,
    ``chunk``, ``backend``, ``check_domain``). The seed's 2-D task (no model) is not a
    tracking task: DimensionError."""
    model = getattr(case, "model", None)
    if model is None:
        raise DimensionError(
            f"simulate_case: the task {getattr(case, 'name', case)!r} has no tracking model "
            "(the seed's 2-D problem runs start by start with simulate_tracking)"
        )
    return simulate_batch(
        controller,
        model,
        case.reference,
        E0,
        case.steps,
        case.dt,
        Q=case.Q,
        R=case.R,
        converge_tol=case.converge_tol,
        X=case.X,
        input_bounds=case.input_bounds,
        **kw,
    )


def _run_chunk(
    ctrl: BatchControl,
    tab: _Table,
    E0: Array,
    steps: int,
    dt: float,
    Q: Array,
    R: Array,
    Fx: Array,
    gx: Array,
    lo: Array,
    hi: Array,
    reference: Reference,
    out: dict[str, Any],
    traj: dict[str, Array],
) -> None:
    """One chunk of starts through the loop; writes the chunk's rows of ``out``/``traj``."""
    M = E0.shape[0]
    P = _start_poses(reference, E0)
    idx = np.arange(M)  # the starts still running, in order
    s_margin = np.full(M, np.inf)
    u_margin = np.ones(M)
    cost = np.zeros(M)
    e0norm = np.zeros(M)
    last_out = np.full(M, -1, dtype=np.int64)  # last row with |e| > 2 % of |e_0|
    half = (hi - lo) / 2
    keep = bool(traj)

    # the box's rows without their zero coefficients: (g_j, ((i, F_ji), ...)) per row
    x_rows = [
        (float(gj), [(i, float(f)) for i, f in enumerate(row) if f != 0.0])
        for row, gj in zip(Fx, gx, strict=True)
    ]

    def rows(E: Array, at: NDArray[np.int64], k: int) -> Array:
        """The state margins and the norms of error rows k of the starts ``at``."""
        cols = [E[:, 0], E[:, 1], E[:, 2]]
        sm: Array | None = None
        for gj, terms in x_rows:
            acc = np.zeros(E.shape[0])
            for i, f in terms:
                acc = acc + f * cols[i]
            r = (gj - acc) / gj
            sm = r if sm is None else np.minimum(sm, r)
        if sm is not None:
            s_margin[at] = np.minimum(s_margin[at], sm)
        nrm: Array = np.sqrt(cols[0] * cols[0] + cols[1] * cols[1] + cols[2] * cols[2])
        if k == 0:
            e0norm[at] = nrm
        big = nrm > 0.02 * e0norm[at]
        last_out[at[big]] = k
        if keep:
            traj["error"][at, k] = E
        return nrm

    for k in range(steps):
        if idx.size == 0:
            break
        E = _errors(P, float(tab.x[k]), float(tab.y[k]), float(tab.theta[k]))
        if keep:
            traj["state"][idx, k] = P
        nrm = rows(E, idx, k)
        U, C, ok = ctrl(E, k, idx)
        bad = ~ok
        if np.any(bad):
            stop = idx[bad]
            out["infeasible_at"][stop] = k
            out["steps_run"][stop] = k
            out["final_error"][stop] = nrm[bad]
            idx, P, E, U, C = idx[ok], P[ok], E[ok], U[ok], C[ok]
        if idx.size == 0:
            break
        vr, wr = float(tab.v[k]), float(tab.omega[k])
        cos3 = np.cos(E[:, 2])
        v = vr * cos3 - U[:, 0]
        w = wr - U[:, 1]
        if keep:
            traj["u"][idx, k, 0] = v
            traj["u"][idx, k, 1] = w
            traj["c"][idx, k] = C
        # the study's transformed inputs, recomputed from the applied ones
        cost[idx] += _quad([E[:, 0], E[:, 1], E[:, 2]], Q) + _quad([vr * cos3 - v, wr - w], R)
        um = np.minimum(
            np.minimum(v - lo[0], hi[0] - v) / half[0], np.minimum(w - lo[1], hi[1] - w) / half[1]
        )
        u_margin[idx] = np.minimum(u_margin[idx], um)
        P = _step(P, v, w, dt)
    if idx.size:
        E = _errors(P, float(tab.x[steps]), float(tab.y[steps]), float(tab.theta[steps]))
        if keep:
            traj["state"][idx, steps] = P
        nrm = rows(E, idx, steps)
        out["steps_run"][idx] = steps
        out["final_error"][idx] = nrm
        done = idx
        st = np.where(
            e0norm[done] == 0.0,
            0.0,
            np.where(
                last_out[done] < 0,
                0.0,
                np.minimum(last_out[done] + 1, steps).astype(float) * dt,
            ),
        )
        out["settling_time"][done] = st
        out["tracking_cost"][done] = cost[done]
    out["state_margin"][:] = s_margin
    out["input_margin"][:] = u_margin
