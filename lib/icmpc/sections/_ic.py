"""Shared body of the IC sections (nominal and robust, Sections 1.2 and 1.3)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import figures
from ..control import InterpolationControl
from ..control.interpolation import ICDesign
from ..metrics import constraint_margin, settling_time, timing, tracking_cost
from ..record import BROWN, Series, record
from ..simulate import Trajectory
from .common import (
    SectionResult,
    pad_last,
    section_paths,
    set_record,
    write_json,
    write_trajectory_csv,
)


def ic_outputs(
    name: str,
    notebook: str,
    params: dict[str, Any],
    d: ICDesign,
    ctrl: InterpolationControl,
    traj: Trajectory,
    Q: np.ndarray,
    R: np.ndarray,
    out_dir: str | Path,
    title: str,
    model: dict[str, Any],
    extra_metrics: dict[str, Any] | None = None,
    speed: np.ndarray | None = None,
) -> SectionResult:
    """Result files, figures and the recording of an IC section; ``speed`` is the speed
    sequence v(k) of a robust run (shown in the figure and the recording)."""
    res_dir, fig_dir, rrd = section_paths(out_dir, name)
    files: list[Path] = []
    u_max = float(np.max(d.U.vertices))
    cols: dict[str, np.ndarray] = {
        "step": np.arange(len(traj.t)),
        "t": traj.t,
        "e1": traj.error[:, 0],
        "e2": traj.error[:, 1],
        "u1": pad_last(traj.u[:, 0]),
        "c": pad_last(traj.c if traj.c is not None else np.zeros(traj.steps)),
    }
    if speed is not None:
        cols["v"] = pad_last(speed)
    files.append(write_trajectory_csv(res_dir / "trajectory.csv", cols))
    sets = {"X": d.X, "U": d.U, "Omega": d.Omega, "C_N": d.C_N}
    files.append(
        write_json(
            res_dir / "sets.json",
            {
                **model,
                "K": d.K.tolist(),
                "N": d.N,
                "sets": {k: set_record(v) for k, v in sets.items()},
                "params": params,
            },
        )
    )
    c = traj.c if traj.c is not None else np.zeros(traj.steps)
    zero = np.flatnonzero(c == 0.0)
    err = np.linalg.norm(traj.error, axis=1)
    metrics = {
        "steps": traj.steps,
        "tracking_cost": tracking_cost(traj.error[:-1], traj.u, Q, R),
        "max_error": float(err.max()),
        "settling_time": settling_time(traj.t, traj.error),
        "final_error": float(err[-1]),
        "state_margin": constraint_margin(d.X, traj.error),
        "input_margin": constraint_margin(d.U, traj.u),
        "area_omega": d.Omega.volume,
        "area_cn": d.C_N.volume,
        "facets_omega": d.Omega.n_constraints,
        "facets_cn": d.C_N.n_constraints,
        "c_initial": float(c[0]),
        "step_c_zero": int(zero[0]) if zero.size else -1,
        "c_nonincreasing": bool(np.all(np.diff(c) <= 1e-9)),
        **(extra_metrics or {}),
    }
    files.append(write_json(res_dir / "metrics.json", metrics))
    files.append(write_json(res_dir / "timing.json", timing(traj), rounded=False))
    files += figures.save(
        figures.states_and_input(traj, title=title, u_max=u_max, speed=speed),
        fig_dir,
        "states_input",
        notebook,
    )
    files += figures.save(
        figures.phase_plane(
            {"X": d.X, "C_N": d.C_N, "Omega": d.Omega}, traj, ctrl.vc, title=title + ": sets"
        ),
        fig_dir,
        "phase_plane",
        notebook,
    )
    extra = {}
    if speed is not None:
        extra["speed"] = (Series("v", "speed v(k) [m/s]", BROWN), speed)
    about = (
        f"**{title}**, N = {d.N}, {traj.steps} steps of {float(traj.t[1] - traj.t[0]):g} s. "
        "Phase plane (y up): the state box X, C_N and Ω_max of u = Kx; red: the closed loop "
        "from x0, the dot is the state at the selected time. Series: the errors, the input "
        f"u = ω with its bounds ±{u_max:g} rad/s, the interpolation coefficient c"
        + (", the random speed v(k)" if speed is not None else "")
        + " and the solve time per step."
    )
    files.append(
        record(
            rrd,
            name,
            traj,
            {"X": d.X, "C_N": d.C_N, "Omega": d.Omega},
            title=title,
            params=params,
            input_bounds=(np.array([-u_max]), np.array([u_max])),
            extra_series=extra,
            about=about,
        )
    )
    return SectionResult(name, params, traj, {"Omega": d.Omega, "C_N": d.C_N}, metrics, files)


__all__ = ["ic_outputs"]
