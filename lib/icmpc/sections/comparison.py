"""IC against MPC: the fair study (issue 8) and the original report's own set-up.

The study (:mod:`icmpc.study`): on the line, the circle and the figure eight, the tracking IC,
MPC1 and MPC2 on the same robot-frame error model, the same state box X, the same input box
U (v and omega inside their bounds), the same terminal set (the IC's Omega), the same
weights, the same N for C_N and the MPC horizon, and the same starts; on the seed's 2-D
problem (the straight-line error at a fixed speed), IC and the MPC on its (A, B), X, U,
Omega and N. Every closed loop runs on the nonlinear unicycle from a fresh controller; the
grids of starts (2-D slices of the starting error) run on ``dask.distributed``
(:func:`icmpc.sweep.run_sweep`: a local cluster, or ``scheduler``), with the same results
for any number of workers. Per-step compute times are measured in the same run and written
to ``timing.json`` (not byte-identical, unlike the other results).

The original set-up (the report's Section 3, kept as a row): improved IC with C_N of
``original.N`` steps at a fixed speed against MPC1 with its own horizon, free speed and no
terminal ingredients, from one start pose.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import figures
from ..control import MPC, ImprovedInterpolationControl, TubeMPC, design_ic, dlqr
from ..errors import EmptySetError, IcmpcError, SolverError
from ..models import (
    line_error,
    reference_range,
    seed_constraints,
    straight_line_error_model,
)
from ..params import checked
from ..polytope import Polytope
from ..record import record_comparison
from ..references import (
    Circle,
    FigureEight,
    Reference,
    Sinusoid,
    StraightLine,
    VaryingSpeedCircle,
)
from ..sets import lqr_invariant_set
from ..simulate import Trajectory, simulate_tracking
from ..study import (
    CONTROLLERS,
    OUTCOMES,
    SLICES,
    Case,
    LoopTask,
    PairCase,
    evaluate,
    grid_starts,
    pair_summary,
    paired,
    slice_polytope,
    summarize,
    time_controllers,
    time_stats,
    timing_states,
    unique_starts,
    volume_starts,
    volume_summary,
)
from ..sweep import check_scheduler, run_sweep
from .common import (
    ParameterError,
    SectionResult,
    pad_last,
    section_paths,
    write_json,
    write_trajectory_csv,
)
from .ic_tracking import REFERENCES, TITLES, design_reference, farthest_from_omega
from .ic_tracking import _model as tracking_model_for

NAME = "comparison"
NOTEBOOK = "notebooks/06_comparison.ipynb"
CASES = (*REFERENCES, "seed")
LABELS = {
    "ic": "IC",
    "mpc1": "MPC1 (frozen, no guarantee)",
    "mpc2": "MPC2 (time-varying, no guarantee)",
    "rcmpc": "robust-constraint MPC",
    "tube": "tube MPC (homothetic)",
}
#: a tube QP with more rows than this is left out of a task (its shape, the robust invariant
#: set of u = K e, has too many facets: the figure eight's ~250 give ~21,000 rows at N = 20,
#: about half a second per LP on this machine); the study says so with the sizes
TUBE_MAX_ROWS = 8000
CASE_TITLES = {**TITLES, "seed": "the original's 2-D problem (straight line, fixed speed)"}
SLICE_AXES = {
    "e1e2": ("$e_1$ along-track [m]", "$e_2$ lateral [m]"),
    "e2e3": ("$e_2$ lateral [m]", "$e_3$ heading [rad]"),
}
SEED_AXES = {"e1e2": ("$e_1 = y$ [m]", r"$e_2 = \theta$ [rad]")}
#: the seed's heading error is an angle: grid starts beyond this wrap around
SEED_HEADING_MAX = 3.0


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.Comparison`)."""
    return checked(NAME, p)


def cases(q: dict[str, Any]) -> list[Case]:
    """The study's tasks from checked parameters: the three references and the seed."""
    Q, R = np.diag(q["Q"]), np.diag(q["R"])
    out = []
    for name in REFERENCES:
        ref, model, design = design_reference(name, q)
        skipped: tuple[tuple[str, str], ...] = ()
        try:
            tube: TubeMPC | None = TubeMPC(model, design, Q, R, q["N"])
        except (EmptySetError, SolverError) as e:  # a result too: the study says why
            tube = None
            skipped = (("tube", f"no tube: {e}"),)
        if tube is not None and tube.n_rows > TUBE_MAX_ROWS:
            skipped = (
                (
                    "tube",
                    f"its QP has {tube.n_rows} rows (the tube's shape has "
                    f"{tube.sizes()['shape_facets']} facets), more than {TUBE_MAX_ROWS}",
                ),
            )
        out.append(
            Case(
                name,
                ref,
                design,
                Q,
                R,
                q["N"],
                q["dt"],
                q["steps"],
                q["converge_tol"],
                model=model,
                input_bounds=(
                    np.array([model.v_bounds[0], model.omega_bounds[0]]),
                    np.array([model.v_bounds[1], model.omega_bounds[1]]),
                ),
                skipped=skipped,
            )
        )
    s = q["seed"]
    A, B = straight_line_error_model(s["v"], q["dt"])
    X, U = seed_constraints(q["x_max"], q["u_max"])
    Qs, Rs = np.diag(s["Q"]), np.array([[s["R"]]])
    design = design_ic(A, B, X, U, N=q["N"], Q=Qs, R=Rs)
    h = min(q["x_max"], SEED_HEADING_MAX)
    out.append(
        Case(
            "seed",
            StraightLine(speed=s["v"]),
            design,
            Qs,
            Rs,
            q["N"],
            q["dt"],
            q["steps"],
            q["converge_tol"],
            speed=s["v"],
            input_bounds=(np.array([-q["u_max"]]), np.array([q["u_max"]])),
            grid_box=(np.array([-q["x_max"], -h]), np.array([q["x_max"], h])),
        )
    )
    return out


def nominal_start(case: Case) -> np.ndarray:
    """The common start of the single runs, inside every controller's feasible set: the vertex
    of the IC's C_N farthest out of Omega (Omega's gauge g > 1 there) times 0.9 (as in the
    tracking-IC section), or times (1 + g) / (2 g) where 0.9 of it would lie in Omega, so
    that the start is always outside Omega (c > 0)."""
    far, g = farthest_from_omega(case.design)
    scale = 0.9 if 0.9 * g > 1.0 else (1.0 + g) / (2.0 * g)
    return np.asarray(scale * far)


def _rows(ci: int, key: str, E: np.ndarray) -> np.ndarray:
    """The sweep's rows (case index, controller index, e1, e2, e3) of the starts E."""
    rows = np.zeros((len(E), 5))
    rows[:, 0], rows[:, 1] = ci, CONTROLLERS.index(key)
    rows[:, 2 : 2 + E.shape[1]] = E
    return rows


def sweep_rows(cs: list[Case], grid: int) -> tuple[np.ndarray, list[tuple[str, str, str, int]]]:
    """One row (case index, controller index, e1, e2, e3) per closed loop of the maps, and
    what each row is: (case, controller, slice, start index)."""
    rows, what = [], []
    for ci, c in enumerate(cs):
        for sl, E in grid_starts(c, grid).items():
            for key in c.controllers:
                rows.append(_rows(ci, key, E))
                what += [(c.name, key, sl, k) for k in range(len(E))]
    return np.vstack(rows), what


def volume_rows(
    cs: list[Case], n: int, seed: int
) -> tuple[np.ndarray, list[tuple[str, str, int]], dict[str, np.ndarray]]:
    """One row per closed loop of the volume estimates: ``n`` iid uniform starts per task
    (seed ``seed + task index``), every controller from the same starts; what each row is
    (case, controller, start index) and the starts per case."""
    rows, what, starts = [], [], {}
    for ci, c in enumerate(cs):
        E = starts[c.name] = volume_starts(c, n, seed + ci)
        for key in c.controllers:
            rows.append(_rows(ci, key, E))
            what += [(c.name, key, k) for k in range(len(E))]
    return np.vstack(rows), what, starts


#: the references of the MPC1-against-MPC2 pairs (issue 16, item 5) and their titles; the
#: study's figure eight (robot frame) is a pair too, from its volume starts
PAIR_TITLES = {
    "figure_eight": "figure eight (robot frame, the study's task)",
    "sinusoid": "sinusoid (robot frame)",
    "varying_speed_circle": "circle of varying speed (robot frame)",
    "circle_world": "circle (world frame, the original's MPC)",
    "figure_eight_world": "figure eight (world frame, the original's MPC)",
}


def pair_cases(q: dict[str, Any]) -> list[PairCase]:
    """The MPC1-against-MPC2 pairs beyond the study's tasks: the sinusoid and the circle of
    varying speed on their own tracking models (the terminal set the robust Omega of the
    LQR gain, as in the study), and the original's world-frame MPC on the study's circle and
    figure eight; an empty terminal set for these parameters is one ParameterError line."""
    p = q["pairs"]
    Q, R = np.diag(q["Q"]), np.diag(q["R"])
    out = []
    for name in ("sinusoid", "varying_speed_circle"):
        r = p[name]
        ref: Reference = (
            Sinusoid(r["speed"], r["amplitude"], r["wavelength"])
            if name == "sinusoid"
            else VaryingSpeedCircle(
                r["radius"], r["speed"], r["speed_amplitude"], r["speed_period"]
            )
        )
        e_max = np.asarray(r["e_max"], dtype=float)
        try:
            model = tracking_model_for(reference_range(ref), q, e_max, float(r["omega_delta"]))
            K = dlqr(*model.centre, Q, R)
            omega = lqr_invariant_set(model.A, model.B, K, model.X, model.U, model.W, model.D)
        except IcmpcError as e:
            raise ParameterError(
                f"pairs.{name}: no terminal set for these parameters: {e}; try a smaller "
                f"pairs.{name}.omega_delta or e_max"
            ) from None
        out.append(
            PairCase(
                name,
                PAIR_TITLES[name],
                ref,
                "robot",
                Q,
                R,
                q["N"],
                q["dt"],
                q["steps"],
                q["converge_tol"],
                (-e_max, e_max),
                model=model,
                terminal=omega,
            )
        )
    off = np.asarray(p["world_offset"], dtype=float)
    w = float(p["world_omega_max"])
    v0, v1 = (float(x) for x in q["v_bounds"])
    for name, ref in (
        ("circle_world", Circle(radius=q["circle"]["radius"], speed=q["circle"]["speed"])),
        (
            "figure_eight_world",
            FigureEight(size=q["figure_eight"]["size"], period=q["figure_eight"]["period"]),
        ),
    ):
        out.append(
            PairCase(
                name,
                PAIR_TITLES[name],
                ref,
                "world",
                Q,
                R,
                q["N"],
                q["dt"],
                q["steps"],
                q["converge_tol"],
                (-off, off),
                u_min=np.array([v0, -w]),
                u_max=np.array([v1, w]),
            )
        )
    return out


def pair_rows(
    pcs: list[PairCase], first: int, n: int, seed: int
) -> tuple[np.ndarray, list[tuple[str, str, int]]]:
    """The sweep's rows of the pairs (their case indices from ``first``): ``n`` iid uniform
    starts per pair (seed ``seed + pair index``), MPC1 and MPC2 from the same starts."""
    rows, what = [], []
    for j, pc in enumerate(pcs):
        E = pc.starts(n, seed + j)
        for key in pc.controllers:
            rows.append(_rows(first + j, key, E))
            what += [(pc.name, key, k) for k in range(len(E))]
    return np.vstack(rows), what


def _original(
    q: dict[str, Any],
) -> tuple[dict[str, Any], dict[str, Trajectory], Any, dict[str, np.ndarray]]:
    """The original report's comparison (kept as a row): improved IC with N steps at a fixed
    speed against MPC1 with its horizon and free speed, from one start pose."""
    o = q["original"]
    v = q["seed"]["v"]
    A, B = straight_line_error_model(v, q["dt"])
    X, U = seed_constraints(q["x_max"], q["u_max"])
    d = design_ic(
        A, B, X, U, N=o["N"], Q=np.diag([o["q_lateral"], o["q_heading"]]), R=[[o["r_omega"]]]
    )
    ic = ImprovedInterpolationControl.from_design(d)
    mpc = MPC(
        q["dt"],
        np.diag([o["q_lateral"], o["q_lateral"], o["q_heading"]]),
        np.diag([o["r_omega"], o["r_omega"]]),
        N=o["horizon"],
        prediction="frozen",
        u_min=[0.0, -q["u_max"]],
        u_max=[2 * v, q["u_max"]],
    )
    ref = StraightLine(speed=v)
    runs = {
        "ic": simulate_tracking(ic, ref, o["pose0"], q["steps"], q["dt"]),
        "mpc": simulate_tracking(mpc, ref, o["pose0"], q["steps"], q["dt"]),
    }
    metrics: dict[str, Any] = {"pose0": np.asarray(o["pose0"]).tolist()}
    errs = {}
    for key, tr in runs.items():
        e = np.array([line_error(s, (0.0, 0.0), 0.0) for s in tr.state])
        errs[key] = e
        metrics[key] = {
            "tracking_cost": float(
                np.sum(
                    o["q_lateral"] * e[:-1, 0] ** 2
                    + o["q_heading"] * e[:-1, 1] ** 2
                    + o["r_omega"] * tr.u[:, 1] ** 2
                )
            ),
            "final_error": float(np.linalg.norm(e[-1])),
            "max_abs_omega": float(np.max(np.abs(tr.u[:, 1]))),
        }
    return metrics, runs, d, errs


def batch_volume(
    case: Case, n: int, seed: int, per_start: list[dict[str, Any]], starts: np.ndarray
) -> dict[str, Any]:
    """The region of attraction of the explicit IC (the IC's partition of C_N and its affine
    laws, the same LP solved offline) from ``n`` iid uniform starts in X, run as batch
    closed loops (:func:`icmpc.batch.simulate_case`): the share that converged with its
    Clopper-Pearson interval and the volume it estimates, the loops that violated a
    constraint, and, as a check, on the study's own uniform starts the number whose outcome
    differs from the LP-based IC's start-by-start loop (``per_start``)."""
    from ..batch import simulate_case
    from ..stats import uniform_starts, volume_estimate

    eic = case.shared("eic")
    V = case.X.vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    conv_code = OUTCOMES.index("converged")
    res = simulate_case(case, eic, uniform_starts(lo, hi, n, seed))
    est = volume_estimate(res.outcome == conv_code, float(np.prod(hi - lo)))
    est["violated"] = int(np.sum(res.outcome == OUTCOMES.index("violated")))
    est["refused_at_start"] = int(np.sum(res.infeasible_at == 0))
    est["guaranteed"] = True
    est["feasible_set_volume"] = float(case.design.C_N.volume)  # the explicit IC's: C_N
    same = simulate_case(case, eic, starts)
    est["differs_from_lp_ic"] = int(
        sum(OUTCOMES[int(o)] != r["outcome"] for o, r in zip(same.outcome, per_start, strict=True))
    )
    est["checked_starts"] = len(per_start)
    return est


def _feasible_volumes(case: Case, tube_lps: int) -> dict[str, float | tuple[float, float] | None]:
    """The volumes of the guaranteed controllers' feasible sets: the IC's C_N and the
    robust-constraint MPC's set (polytopes), the tube MPC's as an interval (a projection
    from 67-D, bounded by ``tube_lps`` support LPs)."""
    fvol: dict[str, float | tuple[float, float] | None] = {"ic": float(case.design.C_N.volume)}
    if "rcmpc" in case.controllers:
        fvol["rcmpc"] = float(case.shared("rcmpc").feasible_set().volume)
    if "tube" in case.controllers:
        fvol["tube"] = case.shared("tube").feasible_set_bounds(tube_lps).volume
    return fvol


def _tube_sizes(case: Case) -> dict[str, Any] | None:
    """The tube's sizes (W, the mismatch, its shape; :meth:`TubeMPC.sizes`), also where the
    study leaves the tube out (None if it cannot be built at all)."""
    assert case.model is not None
    try:
        tube = (
            case.shared("tube")
            if "tube" in case.controllers
            else TubeMPC(case.model, case.design, case.Q, case.R, case.N)
        )
        return dict(tube.sizes())
    except (EmptySetError, SolverError):
        return None


def _pair_entry(
    name: str, frame: str, r1: list[dict[str, Any]], r2: list[dict[str, Any]]
) -> dict[str, Any]:
    """One pair's metrics: both controllers' outcome shares and MPC1 against MPC2 start by
    start (:func:`icmpc.study.pair_summary`)."""
    return {
        "title": PAIR_TITLES[name],
        "frame": frame,
        "mpc1": summarize(r1),
        "mpc2": summarize(r2),
        "mpc1_vs_mpc2": pair_summary(r1, r2),
    }


def _coinciding(runs: dict[str, Any], labels: dict[str, str]) -> str:
    """A sentence for the viewer naming the runs whose errors are the same to 1e-9 of their
    scale along the whole run (one line then hides the other), with the largest difference;
    empty when no two runs coincide."""
    keys = list(runs)
    out = []
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            ea, eb = runs[a].error, runs[b].error
            if ea.shape != eb.shape:
                continue
            diff = float(np.abs(ea - eb).max())
            scale = max(float(np.abs(ea).max()), 1e-300)
            if diff <= 1e-9 * scale:
                out.append(
                    f" {labels[a]} and {labels[b]} give the same errors from this start "
                    f"(largest difference {diff:.1e}): one line hides the other."
                )
    return "".join(out)


@dataclass(frozen=True)
class Tasks:
    """The study's tasks: the three references and the seed (:func:`cases`) and the
    MPC1-against-MPC2 pairs (:func:`pair_cases`)."""

    cases: list[Case]
    pairs: list[PairCase]

    @property
    def by_name(self) -> dict[str, Case]:
        return {c.name: c for c in self.cases}


def tasks(q: dict[str, Any], progress: Callable[[str], None] | None = None) -> Tasks:
    """Step 1: the designs of every task (the tracking IC's model, sets and controllers per
    reference, the tube MPC's sets) and the pairs' references, from checked parameters."""
    if q["scheduler"]:
        check_scheduler(q["scheduler"])  # before the designs, not after them
    say = progress or (lambda _m: None)
    say("designing the tasks (the tracking IC per reference, the tube MPC's sets) ...")
    cs = cases(q)
    for c in cs:
        left_out = "; ".join(f"{k} left out: {why}" for k, why in c.skipped)
        say(
            f"{c.name}: controllers {', '.join(c.controllers)}"
            + (f" ({left_out})" if left_out else "")
        )
    return Tasks(cs, pair_cases(q))


@dataclass(frozen=True)
class LoopResults:
    """The sweep's closed loops, grouped per (task, controller) in start order: ``grid`` (the
    slice maps, slice after slice), ``volume`` (the uniform starts) and ``pairs``; the
    uniform starts per task."""

    grid: dict[tuple[str, str], list[dict[str, Any]]]
    volume: dict[tuple[str, str], list[dict[str, Any]]]
    pairs: dict[tuple[str, str], list[dict[str, Any]]]
    volume_starts: dict[str, np.ndarray]


class Loops:
    """Step 2: every closed loop of the study on the Dask cluster, run in the background
    (:func:`icmpc.sweep.run_sweep` in a thread: this process goes on with the steps that
    need no closed loop); :meth:`result` waits for them, :meth:`stop` ends them early."""

    def __init__(self, q: dict[str, Any], t: Tasks) -> None:
        cs, pcs = t.cases, t.pairs
        rows, self._what = sweep_rows(cs, q["grid"])
        vrows, self._vwhat, self._vstarts = volume_rows(cs, q["volume_starts"], q["volume_seed"])
        prows, self._pwhat = pair_rows(pcs, len(cs), q["pairs"]["starts"], q["pairs"]["seed"])
        self._stop = threading.Event()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="icmpc-sweep")
        self._future = self._pool.submit(
            run_sweep,
            LoopTask((*cs, *pcs)),
            np.vstack([rows, vrows, prows]),
            scheduler=q["scheduler"] or None,
            n_workers=q["workers"] or None,
            label="comparison",
            stop=self._stop,
        )
        self._pool.shutdown(wait=False)
        self._result: LoopResults | None = None

    def stop(self) -> None:
        """End the sweep within about one chunk (its :meth:`result` raises then)."""
        self._stop.set()

    def result(self) -> LoopResults:
        """The closed loops (waits for the sweep; its error, e.g. a lost scheduler, raised)."""
        if self._result is None:
            every = self._future.result()
            n, nv = len(self._what), len(self._vwhat)
            grouped: dict[tuple[str, str], list[dict[str, Any]]] = {}
            for (cname, key, _sl, _k), r in zip(self._what, every[:n], strict=True):
                grouped.setdefault((cname, key), []).append(r)
            vgrouped: dict[tuple[str, str], list[dict[str, Any]]] = {}
            for (cname, key, _k), r in zip(self._vwhat, every[n : n + nv], strict=True):
                vgrouped.setdefault((cname, key), []).append(r)
            pgrouped: dict[tuple[str, str], list[dict[str, Any]]] = {}
            for (pname, key, _k), r in zip(self._pwhat, every[n + nv :], strict=True):
                pgrouped.setdefault((pname, key), []).append(r)
            self._result = LoopResults(grouped, vgrouped, pgrouped, self._vstarts)
        return self._result


def start_loops(q: dict[str, Any], t: Tasks) -> Loops:
    """Step 2: start every closed loop of the study on the cluster (in the background)."""
    return Loops(q, t)


@dataclass(frozen=True)
class FeasibleSets:
    """The guaranteed controllers' feasible-set volumes per task (the IC's C_N, the
    robust-constraint MPC's set, the tube MPC's as an interval) and the tube's sizes."""

    volumes: dict[str, dict[str, float | tuple[float, float] | None]]
    tube_sizes: dict[str, dict[str, Any] | None]


def feasible_sets(q: dict[str, Any], t: Tasks) -> FeasibleSets:
    """Step 3: the volumes of the guaranteed controllers' feasible sets, to set beside the
    regions of attraction the loops estimate (the tube's: ``tube_volume_lps`` support LPs)."""
    return FeasibleSets(
        {c.name: _feasible_volumes(c, q["tube_volume_lps"]) for c in t.cases},
        {c.name: _tube_sizes(c) for c in t.cases if c.model is not None},
    )


@dataclass(frozen=True)
class SingleRuns:
    """Per task, the common start (:func:`nominal_start`), every controller's metrics from
    it and its trajectory (the figures' runs)."""

    starts: dict[str, np.ndarray]
    metrics: dict[str, dict[str, dict[str, Any]]]
    trajectories: dict[str, dict[str, Trajectory]]


def single_runs(t: Tasks) -> SingleRuns:
    """Step 4: every controller from one common start per task, inside every feasible set."""
    e0s = {c.name: nominal_start(c) for c in t.cases}
    return SingleRuns(
        e0s,
        {c.name: {k: evaluate(c, k, e0s[c.name]) for k in c.controllers} for c in t.cases},
        {c.name: {k: c.run(k, e0s[c.name]) for k in c.controllers} for c in t.cases},
    )


@dataclass(frozen=True)
class Original:
    """The original report's own comparison: its metrics, runs, design and errors."""

    metrics: dict[str, Any]
    runs: dict[str, Trajectory]
    design: Any
    errors: dict[str, np.ndarray]


def original(q: dict[str, Any]) -> Original:
    """Step 5: the original's set-up (improved IC with ``original.N`` steps against MPC1 with
    its own horizon), kept as a row."""
    return Original(*_original(q))


def study(
    q: dict[str, Any],
    t: Tasks,
    loops: LoopResults,
    sets: FeasibleSets,
    runs: SingleRuns,
    orig: Original,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Step 6: the study's metrics (per task and controller: the maps' shares, the volumes
    with their intervals, the paired comparisons; the pairs; the original's row) and its
    compute times (every controller's step timed on the same states, on a quiet machine:
    after the loops)."""
    say = progress or (lambda _m: None)
    cs = t.cases
    grouped, vgrouped, pgrouped = loops.grid, loops.volume, loops.pairs
    vstarts = loops.volume_starts
    single = runs.metrics
    study_: dict[str, Any] = {}
    timing: dict[str, Any] = {}
    starts_of = {c.name: grid_starts(c, q["grid"]) for c in cs}
    for c in cs:
        starts = starts_of[c.name]
        uniq = unique_starts(starts)  # the shares count a start in both slices once
        inside = np.concatenate([c.design.C_N.contains(E, tol=1e-9) for E in starts.values()])
        inside = inside[uniq]
        entry: dict[str, Any] = {
            "title": CASE_TITLES[c.name],
            "start": runs.starts[c.name].tolist(),
            "grid_starts": int(uniq.size),
            "share_in_cn": float(np.mean(inside)),
            "volume_cn": float(c.design.C_N.volume),
            "volume_x": float(c.X.volume),
        }
        timing[c.name] = {}
        res_u = {key: [grouped[(c.name, key)][i] for i in uniq] for key in c.controllers}
        for key in c.controllers:
            res = res_u[key]
            s1 = {k: v for k, v in single[c.name][key].items() if k != "times"}
            out = [r["outcome"] for r in res]
            in_cn = [o for o, i in zip(out, inside, strict=True) if i]
            entry[key] = {
                "single": s1,
                "grid": summarize(res),
                # start by start, on the grid starts inside the IC's C_N and outside it
                "in_cn": {
                    "starts": len(in_cn),
                    "converged": sum(o == "converged" for o in in_cn),
                    "infeasible": sum(o == "infeasible" for o in in_cn),
                    "violated": sum(o == "violated" for o in in_cn),
                },
                "violated_outside_cn": sum(
                    o == "violated" for o, i in zip(out, inside, strict=True) if not i
                ),
            }
            timing[c.name][key] = time_stats(grouped[(c.name, key)])
        ic_out = np.array([r["outcome"] for r in res_u["ic"]])
        entry["ic_converges_exactly_in_cn"] = bool(np.all((ic_out == "converged") == inside))
        entry["ic_vs_mpc1"] = paired(res_u["ic"], res_u["mpc1"])
        if "mpc2" in c.controllers:
            a = [r["outcome"] for r in res_u["mpc1"]]
            b = [r["outcome"] for r in res_u["mpc2"]]
            entry["mpc2_same_outcomes_as_mpc1"] = a == b
            entry["mpc1_vs_mpc2"] = paired(res_u["mpc1"], res_u["mpc2"])
        # the region-of-attraction volumes from the uniform starts, with the exact volumes of
        # the guaranteed controllers' feasible sets where they are polytopes
        vres = {key: vgrouped[(c.name, key)] for key in c.controllers}
        entry["volume"] = volume_summary(c, vres, sets.volumes[c.name])
        if c.model is not None:  # the explicit IC from many more starts, in batch
            entry["volume"]["ic_batch"] = batch_volume(
                c,
                q["batch_starts"],
                q["volume_seed"] + 1000 + cs.index(c),
                vres["ic"],
                vstarts[c.name],
            )
        entry["skipped"] = dict(c.skipped)
        if c.model is not None:
            entry["tube_sizes"] = sets.tube_sizes[c.name]
        for key in c.controllers:
            timing[c.name][f"volume_{key}"] = time_stats(vres[key])
        if c.model is not None:  # every controller's step on the same states, side by side
            say(f"{c.name}: timing every controller's step on the same states ...")
            states = timing_states(c, vstarts[c.name], q["timing_states"])
            timing[c.name]["side_by_side"] = time_controllers(c, states)
        study_[c.name] = entry
    # MPC1 against MPC2 where they differ: the study's figure eight and the pairs
    pairs: dict[str, Any] = {}
    fe = t.by_name.get("figure_eight")
    if fe is not None and {"mpc1", "mpc2"} <= set(fe.controllers):
        r1, r2 = vgrouped[("figure_eight", "mpc1")], vgrouped[("figure_eight", "mpc2")]
        pairs["figure_eight"] = _pair_entry("figure_eight", "robot", r1, r2)
    for pc in t.pairs:
        r1, r2 = pgrouped[(pc.name, "mpc1")], pgrouped[(pc.name, "mpc2")]
        pairs[pc.name] = _pair_entry(pc.name, pc.frame, r1, r2)
        timing[f"pair_{pc.name}"] = {k: time_stats(pgrouped[(pc.name, k)]) for k in pc.controllers}
    metrics = {
        "study": study_,
        "pairs": pairs,
        "original": orig.metrics,
        "grid": q["grid"],
        "N": q["N"],
    }
    return metrics, timing


def write(
    params: dict[str, Any],
    q: dict[str, Any],
    t: Tasks,
    loops: LoopResults,
    metrics: dict[str, Any],
    timing: dict[str, Any],
    runs: SingleRuns,
    orig: Original,
    out_dir: str | Path = ".",
) -> SectionResult:
    """Step 7: the files (metrics, timing, the maps as tables, the figures, the Rerun
    recordings) under ``out_dir``."""
    cs, grouped, trajs, e0s = t.cases, loops.grid, runs.trajectories, runs.starts
    starts_of = {c.name: grid_starts(c, q["grid"]) for c in cs}
    orig_runs, orig_design, orig_errs = orig.runs, orig.design, orig.errors
    res_dir, fig_dir, rrd = section_paths(out_dir, NAME)
    files = [write_json(res_dir / "metrics.json", metrics)]
    files.append(write_json(res_dir / "timing.json", timing, rounded=False))
    # the maps as tables: one row per start, one outcome column per controller
    for c in cs:
        starts = starts_of[c.name]
        E_all = np.vstack(list(starts.values()))
        table: dict[str, np.ndarray] = {
            "slice": np.repeat(np.arange(len(starts)), [len(E) for E in starts.values()]),
            **{f"e{i + 1}": E_all[:, i] for i in range(c.X.dim)},
        }
        for key in c.controllers:
            codes = [OUTCOMES.index(r["outcome"]) for r in grouped[(c.name, key)]]
            table[f"outcome_{key}"] = np.asarray(codes, dtype=float)
        files.append(write_trajectory_csv(res_dir / f"roa_{c.name}.csv", table))
        # figure: the map per controller and slice, the IC's C_N slice on top; grouped holds
        # each controller's results slice after slice, in the starts' order
        maps: dict[str, dict[str, tuple[np.ndarray, list[str]]]] = {}
        for key in c.controllers:
            outcomes = [r["outcome"] for r in grouped[(c.name, key)]]
            maps[key], at = {}, 0
            for sl, E in starts.items():
                axes_ = (0, 1) if c.X.dim == 2 else SLICES[sl][0]
                maps[key][sl] = (E[:, list(axes_)], outcomes[at : at + len(E)])
                at += len(E)
        own: dict[str, dict[str, Polytope | None]] = {}
        if c.X.dim == 2:
            cn: dict[str, Polytope | None] = {"e1e2": c.design.C_N}
            axes = SEED_AXES
        else:
            cn = {sl: slice_polytope(c.design.C_N, fx) for sl, (_, fx) in SLICES.items()}
            axes = SLICE_AXES
            if "rcmpc" in c.controllers:  # a polytope: its slices (the tube's is not computed)
                fs = c.shared("rcmpc").feasible_set()
                own["rcmpc"] = {sl: slice_polytope(fs, fx) for sl, (_, fx) in SLICES.items()}
        run_labels = {
            k: LABELS[k] if c.model is not None else ("IC" if k == "ic" else "MPC") for k in maps
        }
        fig = figures.roa_map(
            maps,
            cn,
            axes,
            run_labels,
            title=f"{CASE_TITLES[c.name]}: outcome from each start (N = {q['N']})",
            own=own,
        )
        files += figures.save(fig, fig_dir, f"roa_{c.name}", NOTEBOOK)
        names = (
            ("$v$ [m/s]", r"$\omega$ [rad/s]") if c.model is not None else (r"$\omega$ [rad/s]",)
        )
        fig = figures.study_runs(
            trajs[c.name],
            run_labels,
            c.input_bounds,
            names,
            title=f"{CASE_TITLES[c.name]}: from the same start",
        )
        files += figures.save(fig, fig_dir, f"runs_{c.name}", NOTEBOOK)
        # the runs from the common start in the viewer: (lateral, heading) errors and the sets
        d = c.design
        if c.model is None:
            errs = {k: tr.error for k, tr in trajs[c.name].items()}
            rsets = {"X": c.X, "C_N": d.C_N, "Omega": d.Omega}
            w_b = (-q["u_max"], q["u_max"])
        else:
            errs = {k: tr.error[:, 1:] for k, tr in trajs[c.name].items()}
            rsets = {
                "X": c.X.project([1, 2]),
                "C_N": d.C_N.project([1, 2]),
                "Omega": d.Omega.project([1, 2]),
            }
            w_b = c.model.omega_bounds
        files.append(
            record_comparison(
                rrd.with_suffix("") / f"{c.name}.rrd",
                trajs[c.name],
                errs,
                rsets,
                labels={k: run_labels[k] for k in trajs[c.name]},
                params=params,
                omega_bounds=w_b,
                about=(
                    f"**The fair study, {CASE_TITLES[c.name]}**: "
                    + ", ".join(run_labels[k] for k in trajs[c.name])
                    + " from the same start error "
                    + f"{np.round(e0s[c.name], 4).tolist()} with the same model, sets, weights "
                    f"and N = {q['N']}. Plane (y up): the paths and the reference. Phase plane: "
                    "lateral against heading error with the box X and the IC's C_N and Omega"
                    + (" (projections on these two errors)" if c.model is not None else "")
                    + ". Series: errors, ω with its bounds, solve time."
                    + _coinciding(trajs[c.name], run_labels)
                ),
            )
        )
    # the original set-up: its trajectories, figure and recording (as before)
    ic_tr = orig_runs["ic"]
    cols2 = {"step": np.arange(len(ic_tr.t)), "t": ic_tr.t}
    for key in orig_runs:
        cols2[f"e1_{key}"], cols2[f"e2_{key}"] = orig_errs[key][:, 0], orig_errs[key][:, 1]
        cols2[f"omega_{key}"] = pad_last(orig_runs[key].u[:, 1])
    files.append(write_trajectory_csv(res_dir / "trajectory.csv", cols2))
    fig = figures.comparison(
        orig_runs["ic"], orig_runs["mpc"], orig_errs["ic"], orig_errs["mpc"], u_max=q["u_max"]
    )
    files += figures.save(fig, fig_dir, "ic_vs_mpc", NOTEBOOK)
    # the side-by-side compute times as distributions (the report's timing figure)
    panels = {
        CASE_TITLES[c.name]: {
            k: v["times_us"]
            for k, v in timing[c.name]["side_by_side"].items()
            if isinstance(v, dict) and v.get("times_us")
        }
        for c in cs
        if "side_by_side" in timing.get(c.name, {})
    }
    if panels:  # (a run too small to time anything: empty panels, the figure all the same)
        # the controllers in the order (so the colour and line style) of the other figures
        fig = figures.timing_cdf(panels, {**LABELS, "ic": "IC (LP)", "eic": "explicit IC"})
        files += figures.save(fig, fig_dir, "timing", NOTEBOOK)
    o = q["original"]
    files.append(
        record_comparison(
            rrd,
            orig_runs,
            orig_errs,
            {"X": orig_design.X, "C_N": orig_design.C_N, "Omega": orig_design.Omega},
            labels={"ic": f"improved IC (N = {o['N']})", "mpc": f"MPC1 (horizon {o['horizon']})"},
            params=params,
            omega_max=q["u_max"],
            about=(
                "**The original report's comparison**: improved IC and MPC1 track the x axis "
                f"from the same start pose {np.asarray(o['pose0']).tolist()} with the same "
                "weights (IC at a fixed speed, MPC with free speed and its own horizon). "
                "Plane (y up): the two paths and the reference. Phase plane: (lateral, "
                "heading) error of both with the box X and the IC's C_N and Ω_max. Series: errors, ω with "
                "its bound, solve time. The fair study is in results/comparison/metrics.json "
                "and figures/comparison/roa_*.png."
            ),
        )
    )
    return SectionResult(
        NAME,
        params,
        orig_runs["ic"],
        {"C_N": orig_design.C_N},
        metrics,
        files,
        extra={"mpc": orig_runs["mpc"], "study": trajs, "cases": t.by_name},
    )


def _estimate(v: dict[str, Any] | None) -> str:
    """A region-of-attraction volume and its 95 % interval, for a table: ``0.542 [0.51, 0.57]``."""
    if v is None:
        return "not designed"
    return f"{v['volume']:.3g} [{v['volume_lo']:.3g}, {v['volume_hi']:.3g}]"


def _feasible(v: dict[str, Any] | None) -> str:
    """A feasible set's volume for a table: a number, an interval, or "no guarantee"."""
    if v is None:
        return "not designed"
    if v.get("feasible_set_volume_bounds") is not None:
        lo, hi = v["feasible_set_volume_bounds"]
        return f"[{lo:.3g}, {hi:.3g}]"
    if v.get("feasible_set_volume") is not None:
        return f"{v['feasible_set_volume']:.3g}"
    return "no guarantee"


def summary(metrics: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The study's main numbers per reference task, for a compact table: each controller's
    region-of-attraction volume with its 95 % interval (``volume_<controller>``, from the
    uniform starts; the explicit IC's from the batch starts), the guaranteed controllers'
    feasible-set volumes (``feasible_<controller>``) and the violating loops of the
    guaranteed and of the nominal controllers."""
    out: dict[str, dict[str, Any]] = {}
    for name in REFERENCES:
        e = metrics["study"].get(name)
        if e is None:
            continue
        v = e["volume"]
        out[name] = {
            "box_volume": float(v["box_volume"]),
            "volume_ic": _estimate(v.get("ic")),
            "volume_ic_batch": _estimate(v.get("ic_batch")),
            "feasible_ic": _feasible(v.get("ic")),
            "volume_rcmpc": _estimate(v.get("rcmpc")),
            "feasible_rcmpc": _feasible(v.get("rcmpc")),
            "volume_tube": _estimate(v.get("tube")),
            "feasible_tube": _feasible(v.get("tube")),
            "volume_mpc1": _estimate(v.get("mpc1")),
            "volume_mpc2": _estimate(v.get("mpc2")),
            "violated_guaranteed": sum(
                int(v[k]["violated"]) for k in ("ic", "rcmpc", "tube") if k in v
            ),
            "violated_nominal": sum(int(v[k]["violated"]) for k in ("mpc1", "mpc2") if k in v),
        }
    return out


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    """The section from its parameters (``icmpc run comparison``): the steps of the
    notebook, in its order: the loops run on the cluster while this process computes the
    feasible sets, the single runs and the original's set-up."""
    q = validate(params)
    t = tasks(q)
    loops = start_loops(q, t)
    try:
        sets = feasible_sets(q, t)
        runs = single_runs(t)
        orig = original(q)
    except BaseException:  # an error here, or Ctrl-C: the sweep stops too
        loops.stop()
        raise
    done = loops.result()
    metrics, timing = study(q, t, done, sets, runs, orig)
    return write(params, q, t, done, metrics, timing, runs, orig, out_dir)
