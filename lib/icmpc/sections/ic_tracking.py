"""The tracking IC (beyond the report): robust interpolation control on the robot-frame
tracking error with both inputs, along the line, the circle and the figure eight, on the
nonlinear unicycle (issue 7).

For each reference: the sound LPV embedding of the error (:func:`icmpc.models.tracking_model`:
four corner systems and the remainder box W), the robust LQR invariant set Omega and the
inner-approximated robust C_N (:func:`icmpc.control.design_tracking_ic`), Algorithm 1 with
robust vertex control, and a closed loop from ``start_gauge`` times the vertex of C_N that is
farthest out of Omega (so that c starts well above 0)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import figures
from ..control import ICDesign, InterpolationControl, design_tracking_ic
from ..errors import IcmpcError
from ..metrics import settling_time, timing
from ..models import (
    ReferenceRange,
    TrackingModel,
    pose_from_error,
    reference_range,
    tracking_model,
)
from ..params import checked
from ..polytope import Polytope
from ..record import ROBOT_FRAME_LABELS, record
from ..references import Circle, FigureEight, Reference, StraightLine
from ..simulate import Trajectory, simulate_tracking
from .common import (
    ParameterError,
    SectionResult,
    pad_last,
    section_paths,
    set_record,
    write_json,
    write_trajectory_csv,
)

NAME = "ic_tracking"
NOTEBOOK = "notebooks/07_ic_tracking.ipynb"
REFERENCES = ("line", "circle", "figure_eight")
TITLES = {"line": "straight line", "circle": "circle", "figure_eight": "figure eight"}


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.ICTracking`)."""
    return checked(NAME, p)


def _reference(name: str, r: dict[str, Any]) -> Reference:
    if name == "line":
        return StraightLine(speed=r["speed"])
    if name == "circle":
        return Circle(radius=r["radius"], speed=r["speed"])
    return FigureEight(size=r["size"], period=r["period"])


def _columns(traj: Trajectory) -> dict[str, np.ndarray]:
    assert traj.reference is not None and traj.c is not None
    cols: dict[str, np.ndarray] = {"step": np.arange(len(traj.t)), "t": traj.t}
    for i in range(3):
        cols[f"e{i + 1}"] = traj.error[:, i]
    cols["v"] = pad_last(traj.u[:, 0])
    cols["omega"] = pad_last(traj.u[:, 1])
    cols["c"] = pad_last(traj.c)
    for i, k in enumerate(("x", "y", "theta")):
        cols[k] = traj.state[:, i]
    for i, k in enumerate(("x_ref", "y_ref", "theta_ref")):
        cols[k] = traj.reference[:, i]
    return cols


def design_reference(name: str, q: dict[str, Any]) -> tuple[Reference, TrackingModel, ICDesign]:
    """The reference ``name`` of checked parameters ``q`` (this section's or the
    comparison's), its sound LPV model and its tracking IC design; an infeasible design for
    these parameters is one ParameterError line."""
    r = q[name]
    ref = _reference(name, r)
    rr = reference_range(ref)
    e_max = np.asarray(r["e_max"], dtype=float)
    try:
        model = _model(rr, q, e_max, float(r["omega_delta"]))
        design = design_tracking_ic(model, q["N"], q["Q"], q["R"], q["directions"])
    except IcmpcError as e:
        raise ParameterError(
            f"{name}: no tracking IC design for these parameters: {e}; "
            f"{_what_works(name, q, rr, e_max, float(r['omega_delta']))}"
        ) from None
    return ref, model, design


def _model(rr: ReferenceRange, q: dict[str, Any], e_max: np.ndarray, delta: float) -> TrackingModel:
    return tracking_model(
        rr,
        dt=q["dt"],
        e_max=e_max,
        v_bounds=(float(q["v_bounds"][0]), float(q["v_bounds"][1])),
        omega_bounds=(rr.omega_min - delta, rr.omega_max + delta),
    )


#: the tries of an empty design looking for values that work: (scale of e_max, fraction of
#: omega_delta), in order; the first that works is reported (at most 7 cheap designs)
SUGGEST_TRIES = ((1.0, 0.7), (1.0, 0.4), (1.0, 0.2), (0.5, 1.0), (0.5, 0.7), (0.5, 0.4), (0.5, 0.2))


def _what_works(
    name: str, q: dict[str, Any], rr: ReferenceRange, e_max: np.ndarray, delta: float
) -> str:
    """Which parameters of the section to change, and the largest values found to work: a
    smaller omega_delta first (the first of :data:`SUGGEST_TRIES` that works), then half the
    error box e_max with omega_delta scaled down; each try a cheap design (N = 3, 30
    directions: only to see that Omega and C_N are nonempty). Called only on the failure
    path (a few seconds)."""

    def works(e: np.ndarray, d: float) -> bool:
        try:
            design_tracking_ic(_model(rr, q, e, d), min(3, q["N"]), q["Q"], q["R"], 30)
        except IcmpcError:
            return False
        return True

    head = (
        f"change {name}.omega_delta (the turn-rate margin), {name}.e_max (the error box), "
        "v_bounds (the speed range) or N"
    )
    for scale, frac in SUGGEST_TRIES:
        e, d = scale * e_max, float(f"{frac * delta:.3g}")
        if not works(e, d):
            continue
        if scale == 1.0:
            return f"{head}: {name}.omega_delta = {delta:.3g} fails; {d:.3g} works"
        shown = [float(f"{x:.3g}") for x in e]
        return (
            f"{head}: {name}.e_max = {e_max.tolist()} with omega_delta = {delta:.3g} fails; "
            f"e_max = {shown} with omega_delta = {d:.3g} works"
        )
    return (
        f"{head} (neither omega_delta down to {SUGGEST_TRIES[-1][1] * delta:.3g} nor half the "
        "e_max works: try a narrower v_bounds, a smaller e_max or a slower reference)"
    )


def farthest_from_omega(design: ICDesign) -> tuple[np.ndarray, float]:
    """The vertex of C_N farthest out of Omega, and its gauge in Omega (> 1)."""
    V = design.C_N.vertices
    Fo, go, _ = design.Omega._normalized
    gauges = np.max(V @ (Fo / go[:, None]).T, axis=1)
    k = int(np.argmax(gauges))
    return V[k], float(gauges[k])


#: a reference's design: the reference, its sound LPV model and its tracking IC design
Design = tuple[Reference, TrackingModel, ICDesign]


def design(q: dict[str, Any], progress: Callable[[str], None] | None = None) -> dict[str, Design]:
    """Every reference's design (:func:`design_reference`), line, circle, figure eight;
    ``progress`` (e.g. :func:`icmpc.sections.notebook.progress`) is told each reference as
    its design starts (a C_N takes a few seconds)."""
    out: dict[str, Design] = {}
    for name in REFERENCES:
        if progress is not None:
            progress(f"{TITLES[name]}: model, Omega and C_N (N = {q['N']})")
        out[name] = design_reference(name, q)
    return out


def start(q: dict[str, Any], design: ICDesign) -> np.ndarray:
    """The initial error: ``start_gauge`` times the vertex of C_N farthest out of Omega (in
    Omega's gauge, :func:`farthest_from_omega`), so that c starts well above 0."""
    far, _ = farthest_from_omega(design)
    return np.asarray(q["start_gauge"] * far)


def simulate(
    q: dict[str, Any],
    designs: dict[str, Design],
    progress: Callable[[str], None] | None = None,
) -> dict[str, Trajectory]:
    """Each reference's closed loop: Algorithm 1 with robust vertex control on the nonlinear
    unicycle from :func:`start` (the domain of the design checked at every step)."""
    trajs: dict[str, Trajectory] = {}
    for name, (ref, model, d) in designs.items():
        if progress is not None:
            progress(f"{TITLES[name]}: closed loop, {q['steps']} steps")
        ic = InterpolationControl.from_design(d)
        e0 = start(q, d)
        trajs[name] = simulate_tracking(
            ic, ref, pose_from_error(ref.sample(0.0).pose[0], e0), q["steps"], q["dt"], model=model
        )
    return trajs


def projections(d: Design, dims: tuple[int, int] = (0, 1)) -> dict[str, Polytope]:
    """The box X, C_N and Omega of a reference's design projected on two error coordinates
    (default (e1, e2): along-track and lateral), as the phase plane and the recording show
    them."""
    _, model, design = d
    return {
        "X": model.X.project(list(dims)),
        "C_N": design.C_N.project(list(dims)),
        "Omega": design.Omega.project(list(dims)),
    }


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    """:func:`design`, :func:`simulate`, :func:`write` in order (the notebook's steps); every
    design and closed loop first: nothing is written on failure."""
    q = validate(params)
    designs = design(q)
    trajs = simulate(q, designs)
    return write(params, q, designs, trajs, out_dir)


def write(
    params: dict[str, Any],
    q: dict[str, Any],
    designs: dict[str, Design],
    trajectories: dict[str, Trajectory],
    out_dir: str | Path = ".",
) -> SectionResult:
    """The results files (``<reference>.csv``, metrics, sets, timing), the figures and one
    recording per reference."""
    res_dir, fig_dir, rrd = section_paths(out_dir, NAME)
    rec_dir = rrd.with_suffix("")  # recordings/ic_tracking/<reference>.rrd
    files: list[Path] = []
    metrics: dict[str, Any] = {}
    sets_out: dict[str, Any] = {}
    trajs: dict[str, Trajectory] = {}
    timings: dict[str, Any] = {}
    for name in REFERENCES:
        ref, model, design = designs[name]
        traj = trajectories[name]
        rr = model.reference
        trajs[name] = traj
        assert traj.c is not None
        E, u = traj.error, traj.u
        ref_in = ref.sample(traj.t[:-1]).inputs  # (v_r, omega_r) per step
        u_tr = np.column_stack(
            [ref_in[:, 0] * np.cos(E[:-1, 2]) - u[:, 0], ref_in[:, 1] - u[:, 1]]
        )  # the transformed inputs the IC chose
        Qd, Rd = np.diag(q["Q"]), np.diag(q["R"])
        full = np.linalg.norm(E, axis=1)
        c0 = np.flatnonzero(traj.c <= 0.0)
        w0, w1 = model.omega_bounds
        metrics[name] = {
            "steps": traj.steps,
            "tracking_cost": float(
                np.einsum("ki,ij,kj->", E[:-1], Qd, E[:-1])
                + np.einsum("ki,ij,kj->", u_tr, Rd, u_tr)
            ),
            "final_error": float(full[-1]),
            "max_error": float(full.max()),
            "settling_time": settling_time(traj.t, E),
            "state_margin": float(np.min(model.e_max - np.abs(E))),
            "input_margin_v": float(
                min(np.min(u[:, 0] - model.v_bounds[0]), np.min(model.v_bounds[1] - u[:, 0]))
            ),
            "input_margin_omega": float(min(np.min(u[:, 1] - w0), np.min(w1 - u[:, 1]))),
            "c_initial": float(traj.c[0]),
            "step_c_zero": int(c0[0]) if c0.size else -1,
            "c_nonincreasing": bool(np.all(np.diff(traj.c) <= 1e-9)),
            "volume_omega": float(design.Omega.volume),
            "volume_cn": float(design.C_N.volume),
            "volume_box": float(np.prod(2 * model.e_max)),
            "facets_cn": int(design.C_N.F.shape[0]),
            "vertices_cn": int(design.C_N.vertices.shape[0]),
            "w_max": model.w_max.tolist(),
            "omega_bounds": [w0, w1],
        }
        sets_out[name] = {
            "reference_range": {
                "v_min": rr.v_min,
                "v_max": rr.v_max,
                "omega_min": rr.omega_min,
                "omega_max": rr.omega_max,
                "dv_max": rr.dv_max,
                "domega_max": rr.domega_max,
            },
            "A": [a.tolist() for a in model.A],
            "B": [b.tolist() for b in model.B],
            "K": design.K.tolist(),
            "w_max": model.w_max.tolist(),
            "sets": {
                "X": set_record(model.X),
                "U": set_record(model.U),
                "Omega": set_record(design.Omega),
                "C_N": set_record(design.C_N),
            },
        }
        timings[name] = timing(traj)
        files.append(write_trajectory_csv(res_dir / f"{name}.csv", _columns(traj)))
        title = f"tracking IC: {TITLES[name]}"
        files += figures.save(
            figures.tracking_plane(traj, title=title), fig_dir, f"{name}_plane", NOTEBOOK
        )
        files += figures.save(
            figures.tracking_ic(traj, model.v_bounds, model.omega_bounds, title=title),
            fig_dir,
            f"{name}_errors",
            NOTEBOOK,
        )
        proj = projections(designs[name])
        about = (
            f"**Tracking IC, {TITLES[name]}**: robust IC (Algorithm 1, robust vertex control) on "
            f"the robot-frame error (e1 along-track, e2 lateral, e3 heading), N = {q['N']}, "
            f"{traj.steps} steps of {q['dt']:g} s. Phase plane: e1 against e2 with the "
            "projections of X, C_N and Omega on (e1, e2). Series: errors, inputs v and omega "
            "with their bounds, the coefficient c (never increases), the solve time."
        )
        files.append(
            record(
                rec_dir / f"{name}.rrd",
                f"{NAME}_{name}",
                traj,
                proj,
                title=title,
                params=params,
                input_bounds=(
                    np.array([model.v_bounds[0], w0]),
                    np.array([model.v_bounds[1], w1]),
                ),
                about=about,
                error_labels=ROBOT_FRAME_LABELS,
            )
        )
    # the three designs' sets in 3-D (the phase planes show projections only)
    panels = {
        TITLES[name]: {
            "X": designs[name][1].X,
            "C_N": designs[name][2].C_N,
            "Omega": designs[name][2].Omega,
        }
        for name in REFERENCES
    }
    files += figures.save(figures.sets_3d(panels), fig_dir, "sets_3d", NOTEBOOK)
    files.append(write_json(res_dir / "metrics.json", metrics))
    files.append(write_json(res_dir / "sets.json", sets_out))
    files.append(write_json(res_dir / "timing.json", timings, rounded=False))
    return SectionResult(
        NAME, params, trajs["line"], {}, metrics, files, extra={"trajectories": trajs}
    )
