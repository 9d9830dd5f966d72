r"""The fair IC-versus-MPC study (issue 8): the same model, sets, weights, horizon and starts
for every controller, one closed loop per start with a fresh controller, and each metric
defined once here and used for all.

A :class:`Case` is one task: a reference, the tracking IC's model (:class:`~icmpc.models.
TrackingModel`) and design (:func:`~icmpc.control.design_tracking_ic`), the weights Q, R and
the horizon N. Its controllers (:meth:`Case.controller`) are

- ``"ic"``: Algorithm 1 on the design (robust vertex control as :math:`u_v`);
- ``"mpc1"``: :class:`~icmpc.control.TrackingMPC` with the prediction frozen at the current
  reference point (the report's MPC1);
- ``"mpc2"``: the same with the prediction along the reference (the report's MPC2);
- ``"rcmpc"``: :class:`~icmpc.control.RobustConstraintMPC`, MPC1's cost with the first
  successor robustly in the IC's nested sets (the IC's guarantee: Omega within N steps);
- ``"tube"``: :class:`~icmpc.control.TubeMPC`, the homothetic tube MPC (robust constraint
  satisfaction and recursive feasibility on the exact unicycle),

all on the robot-frame error e with the transformed inputs u, the same box X, the same input
box U (v and omega inside their bounds for every e in X), the IC's terminal set and N. The
seed's own 2-D problem (the straight-line error at fixed speed, Section 1.4.2) is the case
``"seed"``: IC (Algorithm 1, nominal) and :class:`~icmpc.control.LinearMPC` on the same
(A, B), X, U, Omega and N (its MPC1 and MPC2 are the same controller).

:func:`evaluate` runs one closed loop on the nonlinear unicycle and classifies it
(:data:`OUTCOMES`):

- ``violated``: some state left X or some input left its bounds (normalized margin below
  :data:`VIOLATION_TOL`);
- ``infeasible``: the controller found no admissible input at some step (for IC: the start
  is outside C_N; for MPC: the phase-1 LP confirms that no input sequence meets the
  constraints), without a violation before;
- ``converged``: the run completed within the constraints and the final full error is at
  most ``converge_tol``;
- ``not_converged``: the rest.

Metrics of one loop (:func:`evaluate`): the tracking cost
:math:`\sum_k e_k^T Q e_k + u_k^T R u_k` over the full error and both (transformed) inputs,
the settling time (:func:`~icmpc.metrics.settling_time`), the final full error
:math:`\|e_K\|`, the worst normalized constraint margin (slack over the half-width of each
bound, min over steps and constraints: 1 at the centre, 0 on a bound, negative outside), and
the per-step compute times (kept out of the byte-identical results).
"""

from __future__ import annotations

import contextlib
import hashlib
import pickle
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .control import (
    MPC,
    ExplicitInterpolationControl,
    ICDesign,
    InterpolationControl,
    LinearMPC,
    RobustConstraintMPC,
    TrackingMPC,
    TubeMPC,
    VertexControl,
)
from .errors import DimensionError
from .metrics import settling_time
from .models import TrackingModel, pose_from_error
from .polytope import Polytope
from .references import Reference
from .simulate import Trajectory, simulate_tracking

__all__ = [
    "CONTROLLERS",
    "GUARANTEED",
    "IMPLEMENTATIONS",
    "OUTCOMES",
    "SLICES",
    "Case",
    "LoopTask",
    "PairCase",
    "evaluate",
    "grid_starts",
    "pair_summary",
    "paired",
    "slice_polytope",
    "summarize",
    "time_controllers",
    "time_stats",
    "timing_states",
    "unique_starts",
    "volume_starts",
    "volume_summary",
]

Array = NDArray[np.float64]

CONTROLLERS = ("ic", "mpc1", "mpc2", "rcmpc", "tube")
#: the controllers with a guarantee for the exact unicycle (the others predict nominally)
GUARANTEED = ("ic", "rcmpc", "tube")
OUTCOMES = ("converged", "infeasible", "violated", "not_converged")
#: a normalized margin below -1e-9 is a violation (relative to each bound's half-width)
VIOLATION_TOL = 1e-9
#: the 2-D slices of the 3-D error of the region-of-attraction maps: (axes, fixed axis)
SLICES = {"e1e2": ((0, 1), 2), "e2e3": ((1, 2), 0)}
#: read-only parts of the controllers per (case fingerprint, part), per process (a worker
#: keeps its own across the sweep's chunks)
_SHARED: dict[tuple[str, str], Any] = {}


def _keep(key: tuple[str, str], obj: Any) -> Any:
    """Store a shared part (at most 64: a worker that moves on to other tasks drops the old)."""
    if len(_SHARED) >= 64:
        _SHARED.clear()
    _SHARED[key] = obj
    return obj


def _digest(task: Any) -> str:
    """A digest of a task's fields (a frozen dataclass): the key of its shared parts."""
    state = {k: v for k, v in task.__dict__.items() if k != "fingerprint"}
    return hashlib.sha256(pickle.dumps(state, protocol=5)).hexdigest()


def _robot_inputs(reference: Reference, traj: Trajectory) -> Array:
    r"""The tracking model's transformed inputs :math:`(v_r\cos e_3 - v, \omega_r - \omega)`
    of a run's applied (v, omega)."""
    k = traj.steps
    ref = reference.sample(traj.t[:k]).inputs
    E = traj.error[:k]
    return np.column_stack([ref[:, 0] * np.cos(E[:, 2]) - traj.u[:, 0], ref[:, 1] - traj.u[:, 1]])


@dataclass(frozen=True)
class Case:
    """One task of the study: what every controller shares (picklable, sent to workers)."""

    name: str
    reference: Reference
    design: ICDesign
    Q: Array
    R: Array
    N: int
    dt: float
    steps: int
    converge_tol: float
    model: TrackingModel | None = None  # None: the seed's 2-D problem
    speed: float = 1.0  # the seed's fixed speed
    input_bounds: tuple[Array, Array] = field(
        default_factory=lambda: (np.zeros(0), np.zeros(0))
    )  # applied inputs (v, omega) (tracking) or omega (seed)
    grid_box: tuple[Array, Array] | None = None  # the maps' box (default: X's)
    #: controllers left out of this task, with the reason (e.g. a tube QP too large)
    skipped: tuple[tuple[str, str], ...] = ()

    @property
    def controllers(self) -> tuple[str, ...]:
        """The seed's MPC1 and MPC2 are the same controller: only ``mpc1`` is run (the seed
        has no tracking model: no robust MPC either)."""
        if self.model is None:
            return ("ic", "mpc1")
        out = dict(self.skipped)
        return tuple(k for k in CONTROLLERS if k not in out)

    def shared(self, key: str) -> Any:
        """A read-only part built once per process and case (a worker keeps it across the
        sweep's chunks): the IC's vertex control, the explicit IC, the robust MPCs, which
        solve cold at every step (the same state gives the same input whatever was solved
        before), and the MPCs' condensed QPs."""
        ck = (self.fingerprint, key)
        obj = _SHARED.get(ck)
        if obj is None:
            d = self.design
            if key == "vertex_control":
                obj = VertexControl(d.A, d.B, d.C_N, d.U, d.W, d.D)
            elif key == "rcmpc":
                assert self.model is not None
                obj = RobustConstraintMPC(self.model, d, self.Q, self.R, self.N)
            elif key == "tube":
                assert self.model is not None
                # most uniform starts lie outside the tube's feasible set: refused by an
                # outer polytope (60 support LPs once per worker) instead of a phase-1 LP
                obj = TubeMPC(self.model, d, self.Q, self.R, self.N, outer_directions=60)
            elif key == "mpc_qps":  # the MPCs' condensed QPs, one per reference window
                obj = {}
            elif key in ("mpc1", "mpc2"):  # built once: each loop runs a fresh() copy
                obj = self._mpc(key)
            elif key == "eic":  # the explicit IC (read only): timed and run in batch
                obj = ExplicitInterpolationControl.from_design(d)
            else:
                raise DimensionError(f"no shared part {key!r}")
            _keep(ck, obj)
        return obj

    @property
    def X(self) -> Polytope:
        return self.design.X

    @cached_property
    def fingerprint(self) -> str:
        """A digest of everything the controllers are built from (the shared parts' key)."""
        return _digest(self)

    def controller(self, key: str) -> Any:
        """A controller with no state carried over from another run. The IC's vertex
        control (an LP per vertex of C_N to build, read-only afterwards) and the robust MPCs
        (cold at every step) are built once per process and shared; the IC's warm-started LP
        is new; MPC1 and MPC2 are a :meth:`~icmpc.control.TrackingMPC.fresh` copy of the
        process's one (its matrices and condensed QPs shared, no DAQP workspace or warm
        start: bit for bit the inputs of an MPC built anew)."""
        if key not in self.controllers:
            raise DimensionError(
                f"case {self.name!r} has the controllers {list(self.controllers)}, got {key!r}"
            )
        d = self.design
        if key == "ic":
            return InterpolationControl(d.K, d.Omega, d.C_N, self.shared("vertex_control"))
        if key in ("rcmpc", "tube"):
            return self.shared(key)
        # MPC1, MPC2: a fresh copy of the process's one (no workspace or warm start carried
        # over; the same inputs as an MPC built anew, without its 1-5 ms set-up per loop)
        return self.shared(key).fresh()

    def _mpc(self, key: str) -> LinearMPC | TrackingMPC:
        """MPC1 or MPC2 of this case as built for a closed loop (the seed: one LinearMPC)."""
        d = self.design
        if self.model is None:
            return LinearMPC(d.A[0], d.B[0], self.Q, self.R, self.N, d.X, d.U, terminal=d.Omega)
        return TrackingMPC(
            self.model,
            self.Q,
            self.R,
            self.N,
            d.Omega,
            prediction="frozen" if key == "mpc1" else "time-varying",
            qp_cache=self.shared("mpc_qps"),  # condensed once per window, for every start
        )

    @property
    def dim(self) -> int:
        """The dimension of the starting error."""
        return self.X.dim

    def margins(self, traj: Trajectory) -> tuple[float | None, float]:
        """Worst normalized margins of the states (all rows) and of the applied inputs."""
        return _margin(self, traj)

    def start_pose(self, e0: ArrayLike) -> Array:
        e = np.asarray(e0, dtype=float)
        if self.model is None:  # line_error of the x axis: (lateral y, heading theta)
            return np.array([0.0, e[0], e[1]])
        return pose_from_error(self.reference.sample(0.0).pose[0], e)

    def run(self, key: str, e0: ArrayLike) -> Trajectory:
        """One closed loop from the error e0 on the nonlinear unicycle, stopped at the first
        step without an admissible input."""
        return simulate_tracking(
            self.controller(key),
            self.reference,
            self.start_pose(e0),
            self.steps,
            self.dt,
            speed=self.speed if self.model is None else None,
            on_infeasible="stop",
            model=self.model,
        )

    def transformed_inputs(self, traj: Trajectory) -> Array:
        """The inputs the controller chose, in the model's coordinates (u of the tracking
        model: (v_r cos e3 - v, omega_r - omega); the seed's: omega)."""
        if self.model is None:
            return traj.u[:, 1:2]
        return _robot_inputs(self.reference, traj)

    def applied_inputs(self, traj: Trajectory) -> Array:
        return traj.u[:, 1:2] if self.model is None else traj.u


@dataclass(frozen=True)
class PairCase:
    r"""MPC1 against MPC2 on one reference where they differ (issue 16, item 5): the same
    starts, weights, horizon and input bounds for both, which differ only in the prediction
    (frozen at the current reference point, or along the reference).

    - ``frame="robot"``: :class:`~icmpc.control.TrackingMPC` on a tracking model
      (``model``, its box X and input box U, terminal set ``terminal``: the robust
      :math:`\Omega` of the LQR gain, with the DARE of the centre system as terminal cost),
      as in the study's tasks; starts are robot-frame errors e in X.
    - ``frame="world"``: the original's MPC of Sections 2.2-2.3
      (:class:`~icmpc.control.MPC`: the world-frame error model, input bounds
      ``u_min``, ``u_max``, no state bound and no terminal ingredients); starts are pose
      offsets from the reference's first pose, in ``box``.

    Neither carries a guarantee for the exact unicycle (nominal prediction); a loop is
    classified as in :func:`evaluate` (in the world frame only the inputs are bounded)."""

    name: str
    title: str
    reference: Reference
    frame: str  # "robot" or "world"
    Q: Array
    R: Array
    N: int
    dt: float
    steps: int
    converge_tol: float
    box: tuple[Array, Array]  # the starts' box (robot: X's; world: the pose offsets')
    model: TrackingModel | None = None
    terminal: Polytope | None = None
    u_min: Array = field(default_factory=lambda: np.zeros(0))
    u_max: Array = field(default_factory=lambda: np.zeros(0))

    controllers = ("mpc1", "mpc2")

    def __post_init__(self) -> None:
        if self.frame not in ("robot", "world"):
            raise DimensionError(f"PairCase: frame must be 'robot' or 'world', got {self.frame!r}")
        if self.frame == "robot" and (self.model is None or self.terminal is None):
            raise DimensionError("PairCase: a robot-frame pair needs a model and a terminal set")

    @property
    def dim(self) -> int:
        return 3

    @property
    def input_bounds(self) -> tuple[Array, Array]:
        """The applied inputs' bounds (v, omega)."""
        if self.model is not None:
            (v_lo, v_hi), (w_lo, w_hi) = self.model.v_bounds, self.model.omega_bounds
            return np.array([v_lo, w_lo], dtype=float), np.array([v_hi, w_hi], dtype=float)
        return np.asarray(self.u_min, dtype=float), np.asarray(self.u_max, dtype=float)

    @cached_property
    def fingerprint(self) -> str:
        return _digest(self)

    def controller(self, key: str) -> Any:
        """A fresh MPC1 or MPC2 (the condensed QPs shared per process, read only)."""
        if key not in self.controllers:
            raise DimensionError(f"pair {self.name!r} has mpc1 and mpc2, got {key!r}")
        prediction = "frozen" if key == "mpc1" else "time-varying"
        if self.model is not None:
            mk = (self.fingerprint, key)
            mpc = _SHARED.get(mk)
            if mpc is None:  # built once per process: each loop runs a fresh() copy
                ck = (self.fingerprint, "mpc_qps")
                cache = _SHARED.get(ck)
                if cache is None:
                    cache = _keep(ck, {})
                mpc = _keep(
                    mk,
                    TrackingMPC(
                        self.model,
                        self.Q,
                        self.R,
                        self.N,
                        self.terminal,
                        prediction=prediction,  # type: ignore[arg-type]
                        qp_cache=cache,
                    ),
                )
            return mpc.fresh()
        return MPC(
            self.dt,
            self.Q,
            self.R,
            N=self.N,
            prediction=prediction,  # type: ignore[arg-type]
            u_min=self.u_min,
            u_max=self.u_max,
        )

    def start_pose(self, e0: ArrayLike) -> Array:
        e = np.asarray(e0, dtype=float)
        p0 = self.reference.sample(0.0).pose[0]
        if self.model is not None:
            return pose_from_error(p0, e)
        return np.asarray(p0 + e, dtype=float)

    def run(self, key: str, e0: ArrayLike) -> Trajectory:
        return simulate_tracking(
            self.controller(key),
            self.reference,
            self.start_pose(e0),
            self.steps,
            self.dt,
            on_infeasible="stop",
            model=self.model,
        )

    def transformed_inputs(self, traj: Trajectory) -> Array:
        """Robot frame: the model's u, (v_r cos e3 - v, omega_r - omega); world frame: the
        MPC's input deviation u - u_r (what each MPC's cost weighs with R)."""
        if self.model is None:
            return np.asarray(traj.u - self.reference.sample(traj.t[: traj.steps]).inputs)
        return _robot_inputs(self.reference, traj)

    def applied_inputs(self, traj: Trajectory) -> Array:
        return traj.u

    def margins(self, traj: Trajectory) -> tuple[float | None, float]:
        """Worst normalized margins of the states (robot frame: X; world frame: no state
        bound, None) and of the applied inputs."""
        u_m = 1.0
        if traj.steps:
            lo, hi = self.input_bounds
            half = (hi - lo) / 2
            u_m = float(np.min(np.minimum(traj.u - lo, hi - traj.u) / half))
        if self.model is None:
            return None, u_m
        Fx, gx, _ = self.model.X._normalized
        return float(np.min((gx[None, :] - traj.error @ Fx.T) / gx[None, :])), u_m

    def starts(self, n: int, seed: int) -> Array:
        """``n`` iid uniform starts in the box (:func:`icmpc.stats.uniform_starts`)."""
        from .stats import uniform_starts

        return uniform_starts(self.box[0], self.box[1], n, seed)


def pair_summary(
    a: list[dict[str, Any]], b: list[dict[str, Any]], level: float = 0.95
) -> dict[str, Any]:
    r"""Controller a against b from the same starts (paired by index): the converged shares
    and their difference (Newcombe's paired interval,
    :func:`icmpc.stats.paired_proportion_difference`); on the starts from which both ran
    every step (no infeasible step; converged or not: a loop that has not converged within
    the steps has a cost too), the mean log ratio of the tracking costs (a over b; the t
    interval of :func:`icmpc.stats.paired_mean_difference`) and the mean difference of the
    time-averaged error :math:`\frac1K \sum_k \|e_k\|` (a minus b); and the loops that
    violated a constraint. Fewer than 2 such starts: ``{"n": ...}`` in place of an
    interval."""
    from .stats import paired_mean_difference, paired_proportion_difference

    ca = np.array([r["outcome"] == "converged" for r in a], dtype=bool)
    cb = np.array([r["outcome"] == "converged" for r in b], dtype=bool)
    both = np.array(
        [
            x["tracking_cost"] is not None and y["tracking_cost"] is not None
            for x, y in zip(a, b, strict=True)
        ],
        dtype=bool,
    )
    out: dict[str, Any] = {
        "starts": len(a),
        "both_ran": int(both.sum()),
        "converged": paired_proportion_difference(ca, cb, level),
        "violated": [sum(r["outcome"] == "violated" for r in x) for x in (a, b)],
    }
    ka = np.array([r["tracking_cost"] for r, k in zip(a, both, strict=True) if k], dtype=float)
    kb = np.array([r["tracking_cost"] for r, k in zip(b, both, strict=True) if k], dtype=float)
    ok = (ka > 0) & (kb > 0)
    out["log_cost_ratio"] = (
        paired_mean_difference(np.log(ka[ok]), np.log(kb[ok]), level)
        if ok.sum() >= 2
        else {"n": int(ok.sum())}
    )
    ea = np.array([r["mean_error"] for r, k in zip(a, both, strict=True) if k], dtype=float)
    eb = np.array([r["mean_error"] for r, k in zip(b, both, strict=True) if k], dtype=float)
    out["mean_error"] = (
        paired_mean_difference(ea, eb, level) if ea.size >= 2 else {"n": int(ea.size)}
    )
    return out


def _margin(case: Case, traj: Trajectory) -> tuple[float, float]:
    """Worst normalized margins of the states (all rows) and of the applied inputs."""
    Fx, gx, _ = case.X._normalized
    # X is a box centred at 0 here (both tasks): slack over the half-width g
    s = float(np.min((gx[None, :] - traj.error @ Fx.T) / gx[None, :]))
    if traj.steps == 0:
        return s, 1.0
    lo, hi = case.input_bounds
    u = case.applied_inputs(traj)
    half = (hi - lo) / 2
    m = float(np.min(np.minimum(u - lo, hi - u) / half))
    return s, m


def evaluate(case: Case | PairCase, key: str, e0: ArrayLike) -> dict[str, Any]:
    """The closed loop of controller ``key`` from the error ``e0``: its outcome and metrics
    (plain numbers), and its per-step compute times under ``"times"``."""
    e = np.asarray(e0, dtype=float)
    traj = case.run(key, e)
    s_margin, u_margin = case.margins(traj)
    margin = u_margin if s_margin is None else min(s_margin, u_margin)
    E = traj.error
    full = np.linalg.norm(E, axis=1)
    k = traj.steps
    uu = case.transformed_inputs(traj)
    cost = float(
        np.einsum("ki,ij,kj->", E[:k], case.Q, E[:k]) + np.einsum("ki,ij,kj->", uu, case.R, uu)
    )
    if margin < -VIOLATION_TOL:
        outcome = "violated"
    elif traj.infeasible_at is not None:
        outcome = "infeasible"
    elif full[-1] <= case.converge_tol:
        outcome = "converged"
    else:
        outcome = "not_converged"
    complete = traj.infeasible_at is None
    return {
        "outcome": outcome,
        "steps_run": int(k),
        "infeasible_at": -1 if traj.infeasible_at is None else int(traj.infeasible_at),
        "tracking_cost": cost if complete else None,  # only for runs that completed
        "settling_time": settling_time(traj.t, E) if complete else None,
        "final_error": float(full[-1]),
        # the time average of |e| over the steps run (the tracking error's size)
        "mean_error": float(np.mean(full)),
        "state_margin": s_margin,
        "input_margin": u_margin,
        "margin": margin,
        "times": traj.solve_time.tolist(),
    }


@dataclass(frozen=True)
class LoopTask:
    """The sweep's task (:func:`icmpc.sweep.run_sweep`): a start row (case index, controller
    index, e...) -> :func:`evaluate` (a fresh controller per start)."""

    cases: tuple[Case | PairCase, ...]

    def __call__(self, row: Array) -> dict[str, Any]:
        case = self.cases[int(row[0])]
        key = CONTROLLERS[int(row[1])]
        return evaluate(case, key, row[2 : 2 + case.dim])


def _centres(lo: float, hi: float, grid: int) -> Array:
    """The centres of ``grid`` equal cells of [lo, hi]: no point on the boundary."""
    return np.asarray(lo + (np.arange(grid) + 0.5) * (hi - lo) / grid)


def grid_starts(case: Case, grid: int) -> dict[str, Array]:
    """The starting errors of the region-of-attraction maps: the centres of a grid x grid
    grid of cells over X on each 2-D slice (the other error 0), over ``case.grid_box`` if
    given; the seed's X is 2-D (one slice). Cell centres, not a grid through the corners:
    a start on the boundary of X is outside every inner-approximated C_N (pulled in from X's
    faces) and one step from leaving X, so boundary starts would decide the comparison. With
    an odd ``grid`` both slices hold the e2 axis: :func:`unique_starts` counts it once."""
    lo, hi = _box(case.X) if case.grid_box is None else case.grid_box
    out = {}
    if case.X.dim == 2:
        A_, B_ = np.meshgrid(
            _centres(lo[0], hi[0], grid), _centres(lo[1], hi[1], grid), indexing="ij"
        )
        out["e1e2"] = np.column_stack([A_.ravel(), B_.ravel()])
        return out
    for name, ((i, j), _) in SLICES.items():
        A_, B_ = np.meshgrid(
            _centres(lo[i], hi[i], grid), _centres(lo[j], hi[j], grid), indexing="ij"
        )
        E = np.zeros((grid * grid, 3))
        E[:, i], E[:, j] = A_.ravel(), B_.ravel()
        out[name] = E
    return out


def unique_starts(starts: dict[str, Array]) -> NDArray[np.intp]:
    """Indices (into the slices' starts, concatenated in order) of the distinct starts: the
    shares count each start once."""
    E = np.vstack(list(starts.values()))
    _, idx = np.unique(E, axis=0, return_index=True)
    return np.sort(idx)


def paired(a: list[dict[str, Any]], b: list[dict[str, Any]], tol: float = 0.01) -> dict[str, Any]:
    """Controller a against b on the starts from which both converge: the ratio of their
    tracking costs (a / b) per start, its median, min and max, and the shares of those
    starts where a is lower by more than ``tol``, within ``tol``, higher by more."""
    r = np.array(
        [
            x["tracking_cost"] / y["tracking_cost"]
            for x, y in zip(a, b, strict=True)
            if x["outcome"] == y["outcome"] == "converged" and y["tracking_cost"] > 0
        ]
    )
    if r.size == 0:
        return {"starts": 0}
    return {
        "starts": int(r.size),
        "median_ratio": float(np.median(r)),
        "min_ratio": float(r.min()),
        "max_ratio": float(r.max()),
        "share_lower": float(np.mean(r < 1 - tol)),
        "share_within": float(np.mean(np.abs(r - 1) <= tol)),
        "share_higher": float(np.mean(r > 1 + tol)),
    }


def _box(P: Polytope) -> tuple[Array, Array]:
    V = P.vertices
    return V.min(axis=0), V.max(axis=0)


def slice_polytope(P: Polytope, fixed: int, value: float = 0.0) -> Polytope | None:
    """The 2-D slice :math:`\\{(x_i, x_j): x \\in P, x_{fixed} = value\\}` (None if empty or
    flat)."""
    keep = [k for k in range(P.dim) if k != fixed]
    Fk, gk = P.F[:, keep], P.g - P.F[:, fixed] * value
    # a facet normal along the fixed axis leaves a row of rounding noise (|F_k| ~ 1e-15 |F|):
    # normalized, it would be a random direction; it bounds nothing (or empties the slice)
    flat = np.linalg.norm(Fk, axis=1) <= 1e-9 * np.linalg.norm(P.F, axis=1)
    if np.any(gk[flat] < -1e-12 * max(float(np.max(np.abs(P.g))), 1.0)):
        return None
    S = Polytope(Fk[~flat], gk[~flat])
    try:
        S = S.minimal()
    except Exception:  # an empty slice
        return None
    if S.is_empty or S.volume <= 0:
        return None
    return S


def summarize(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Shares of the outcomes over a list of :func:`evaluate` results, and the metrics over
    the converged loops (median and max of cost, settling time and final error; the worst
    margin over all loops that ran)."""
    n = len(results)
    out: dict[str, Any] = {"starts": n}
    for o in OUTCOMES:
        out[f"share_{o}"] = sum(r["outcome"] == o for r in results) / n if n else 0.0
    conv = [r for r in results if r["outcome"] == "converged"]
    for k in ("tracking_cost", "settling_time", "final_error"):
        v = np.array([r[k] for r in conv], dtype=float)
        out[f"median_{k}"] = float(np.median(v)) if v.size else None
        out[f"max_{k}"] = float(np.max(v)) if v.size else None
    ran = [r["margin"] for r in results if r["steps_run"] > 0]
    out["worst_margin"] = float(min(ran)) if ran else None
    return out


def time_stats(results: list[dict[str, Any]]) -> dict[str, float | int | None]:
    """Median, p99 and max of the per-step compute times [us] over the loops."""
    t = np.concatenate([np.asarray(r["times"], dtype=float) for r in results] or [np.zeros(0)])
    return {"steps": int(t.size), **_spread_us(t)}


def _spread_us(t: Array) -> dict[str, float | None]:
    """Median, p99 and max [us] of times [s] (None without a time)."""
    if t.size == 0:
        return {"median_us": None, "p99_us": None, "max_us": None}
    return {
        "median_us": float(np.median(t) * 1e6),
        "p99_us": float(np.quantile(t, 0.99, method="inverted_cdf") * 1e6),
        "max_us": float(np.max(t) * 1e6),
    }


#: what each controller's per-step time measures in :func:`time_controllers` (each at its
#: best implementation in this library)
IMPLEMENTATIONS = {
    "ic": "IC, one LP per step (Algorithm 1, warm-started)",
    "eic": "IC, explicit (point location in the partition of C_N, then its affine law)",
    "mpc1": "MPC1, the QP condensed once per reference window and kept (DAQP, warm-started)",
    "mpc2": "MPC2, the QP condensed once per reference window and kept (DAQP, warm-started)",
    "rcmpc": "robust-constraint MPC, one QP per step (DAQP, cold)",
    "tube": "tube MPC, one QP per step with its sets precomputed (DAQP, cold)",
}


#: the seed and resamples of the bootstrap intervals of the timing ratios
TIMING_BOOTSTRAP_SEED = 0
TIMING_BOOTSTRAP_RESAMPLES = 2000


def _median_ratio(a: Array, b: Array, rng: np.random.Generator) -> dict[str, float]:
    """median(a) / median(b) with a 95 % percentile-bootstrap interval (each sample resampled
    on its own, :data:`TIMING_BOOTSTRAP_RESAMPLES` times)."""
    B = TIMING_BOOTSTRAP_RESAMPLES
    ma = np.median(a[rng.integers(0, a.size, (B, a.size))], axis=1)
    mb = np.median(b[rng.integers(0, b.size, (B, b.size))], axis=1)
    r = ma / mb
    return {
        "ratio": float(np.median(a) / np.median(b)),
        "lo": float(np.quantile(r, 0.025)),
        "hi": float(np.quantile(r, 0.975)),
    }


def timing_states(case: Case, starts: Array, n: int) -> Array:
    """The first ``n`` of ``starts`` inside the IC's C_N and outside its Omega: the states
    where every controller of the study does its work (IC interpolates, the MPCs solve a
    QP; inside Omega the IC and the tube MPC apply u = K e)."""
    d = case.design
    inside = d.C_N.contains(starts, tol=0.0) & ~d.Omega.contains(starts, tol=0.0)
    return np.asarray(starts[inside][:n], dtype=float)


def time_controllers(
    case: Case, states: Array, keys: tuple[str, ...] | None = None, rounds: int = 3
) -> dict[str, dict[str, Any]]:
    """Per-step compute time of every controller on the same states, measured side by side
    in one run (issue 16, item 6): each controller is built once (its offline part not
    timed) and called on each state with the reference at t = 0, in a random order drawn
    afresh for each state (seeded), ``rounds`` passes over the states, so that the machine's
    noise and the caches left warm by the call before fall on all alike. The time is the wall time of the call (``perf_counter`` around
    ``control``, wrapper included). A state a controller refuses (outside its feasible set:
    the tube MPC's is smaller than C_N) is counted, not timed. Returns, per controller, the
    implementation (:data:`IMPLEMENTATIONS`), the number of timed calls and of refused
    states, the median, p99 and max [us] and every timed call's time (``"times_us"``); and
    under ``"ratios"`` each IC's median over
    each MPC's (``"ic/mpc1"``, ``"eic/tube"``, ...) with a 95 % bootstrap interval."""
    import time as _time

    from .errors import InfeasibleError

    if case.model is None:
        raise DimensionError("time_controllers: a tracking task (with a model) is needed")
    keys = keys or ("ic", "eic", *[k for k in case.controllers if k != "ic"])
    window = case.reference.sample(case.dt * np.arange(case.N + 1))
    ctrls: dict[str, Any] = {}
    for k in keys:
        ctrls[k] = case.shared("eic") if k == "eic" else case.controller(k)

    def call(k: str, x: Array) -> Any:
        c = ctrls[k]
        return c.control(x, window) if getattr(c, "uses_reference", False) else c.control(x)

    times: dict[str, list[float]] = {k: [] for k in keys}
    refused: dict[str, set[int]] = {k: set() for k in keys}
    for k in keys[: len(keys) if len(states) else 0]:  # one untimed call each: first-call
        with contextlib.suppress(InfeasibleError):  # costs (imports, set-up) left out
            call(k, states[0])
    order = np.random.default_rng(TIMING_BOOTSTRAP_SEED)
    for _r in range(rounds):
        for i, x in enumerate(states):
            # a random order per state: no controller always follows the same one (the one
            # before leaves the caches warm for its successor when both share QP data)
            for j in order.permutation(len(keys)):
                k = keys[int(j)]
                t0 = _time.perf_counter()
                try:
                    call(k, x)
                except InfeasibleError:
                    refused[k].add(i)
                    continue
                times[k].append(_time.perf_counter() - t0)
    out: dict[str, dict[str, Any]] = {}
    rng = np.random.default_rng(TIMING_BOOTSTRAP_SEED)
    for a in ("ic", "eic"):
        for b in keys:
            if a == b or b in ("ic", "eic") or a not in keys or not times[a] or not times[b]:
                continue
            out.setdefault("ratios", {})[f"{a}/{b}"] = _median_ratio(
                np.asarray(times[a]), np.asarray(times[b]), rng
            )
    for k in keys:
        out[k] = {
            "implementation": IMPLEMENTATIONS.get(k, k),
            "calls": len(times[k]),
            "states": len(states),
            "refused_states": len(refused[k]),
            **_spread_us(np.asarray(times[k], dtype=float)),
            # every timed call [us] (the report's distribution figure), in the order timed
            "times_us": [round(t * 1e6, 3) for t in times[k]],
        }
    return out


def volume_starts(case: Case, n: int, seed: int) -> Array:
    """``n`` iid uniform starting errors in the task's box (X, or ``grid_box``), from
    :func:`icmpc.stats.uniform_starts` with ``seed`` (iid draws: the binomial intervals of
    the region-of-attraction volumes are exact)."""
    from .stats import uniform_starts

    lo, hi = _box(case.X) if case.grid_box is None else case.grid_box
    return uniform_starts(lo, hi, n, seed)


def volume_summary(
    case: Case,
    results: dict[str, list[dict[str, Any]]],
    feasible_volumes: Mapping[str, float | tuple[float, float] | None],
    level: float = 0.95,
) -> dict[str, Any]:
    r"""The region-of-attraction volumes of one task from the uniform starts: for every
    controller the share of starts from which it converged, times the box's volume, with
    the Clopper-Pearson interval (:func:`icmpc.stats.volume_estimate`), the number of loops
    that violated a constraint and of starts refused at the first step, and (guaranteed
    controllers whose feasible set is a polytope) the exact volume of that set, or for a set
    known only between an inner and an outer polytope (the tube MPC's) the two volumes,
    ``feasible_set_volume_bounds``; and, start by start, every controller's converged share
    against the IC's (Newcombe's paired interval, :func:`icmpc.stats.paired_proportion_difference`) and its tracking cost against
    the IC's on the starts from which both converge (:func:`icmpc.stats.
    paired_mean_difference` of the cost ratio's logarithm)."""
    from .stats import paired_mean_difference, paired_proportion_difference, volume_estimate

    lo, hi = _box(case.X) if case.grid_box is None else case.grid_box
    box_volume = float(np.prod(hi - lo))
    out: dict[str, Any] = {"box_volume": box_volume}
    conv = {
        k: np.array([r["outcome"] == "converged" for r in res], dtype=bool)
        for k, res in results.items()
    }
    for key, res in results.items():
        est = volume_estimate(conv[key], box_volume, level)
        est["violated"] = int(sum(r["outcome"] == "violated" for r in res))
        est["refused_at_start"] = int(sum(r["infeasible_at"] == 0 for r in res))
        est["guaranteed"] = key in GUARANTEED
        fv = feasible_volumes.get(key)
        if isinstance(fv, tuple):  # bounds: an inner and an outer polytope's volumes
            est["feasible_set_volume"] = None
            est["feasible_set_volume_bounds"] = [float(fv[0]), float(fv[1])]
        else:
            est["feasible_set_volume"] = None if fv is None else float(fv)
        out[key] = est
    if "ic" in results:
        for key in results:
            if key == "ic":
                continue
            pd = paired_proportion_difference(conv[key], conv["ic"], level)
            both = conv[key] & conv["ic"]
            ratio: dict[str, Any] = {"starts": int(both.sum())}
            if both.sum() >= 2:
                a = np.array(
                    [r["tracking_cost"] for r, b in zip(results[key], both, strict=True) if b]
                )
                b_ = np.array(
                    [r["tracking_cost"] for r, b in zip(results["ic"], both, strict=True) if b]
                )
                ok = (a > 0) & (b_ > 0)
                if ok.sum() >= 2:
                    ratio = paired_mean_difference(np.log(a[ok]), np.log(b_[ok]), level)
            out[f"{key}_vs_ic"] = {"converged": pd, "log_cost_ratio": ratio}
    if "mpc1" in results and "mpc2" in results:
        both = conv["mpc1"] & conv["mpc2"]
        a = np.array([r["tracking_cost"] for r, b in zip(results["mpc1"], both, strict=True) if b])
        b_ = np.array([r["tracking_cost"] for r, b in zip(results["mpc2"], both, strict=True) if b])
        ok = (a > 0) & (b_ > 0)
        out["mpc1_vs_mpc2"] = {
            "converged": paired_proportion_difference(conv["mpc1"], conv["mpc2"], level),
            "log_cost_ratio": (
                paired_mean_difference(np.log(a[ok]), np.log(b_[ok]), level)
                if ok.sum() >= 2
                else {"n": int(ok.sum())}
            ),
        }
    return out
