"""Section 1.4: improved IC with the implicit C_N (Algorithm 2) tracking a straight line with
the nonlinear unicycle (Section 1.4.2)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import figures
from ..control import ImprovedInterpolationControl, design_ic
from ..metrics import constraint_margin, timing, tracking_cost
from ..models import seed_constraints, straight_line_error_model
from ..params import checked
from ..record import record
from ..references import StraightLine
from ..simulate import simulate_tracking
from ._tracking import error_norms, write_tracking_csv
from .common import SectionResult, section_paths, set_record, write_json

NAME = "improved_ic"
NOTEBOOK = "notebooks/03_improved_ic.ipynb"


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.ImprovedIC`; one-line
    ParameterError otherwise)."""
    return checked(NAME, p)


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    q = validate(params)
    A, B = straight_line_error_model(q["v"], q["dt"])
    X, U = seed_constraints(q["x_max"], q["u_max"])
    d = design_ic(A, B, X, U, N=q["N"], Q=q["Q"], R=q["R"])
    ctrl = ImprovedInterpolationControl.from_design(d, variant=q["variant"])
    ref = StraightLine(speed=q["v"], heading=q["heading"])
    traj = simulate_tracking(ctrl, ref, q["pose0"], q["steps"], q["dt"])
    res_dir, fig_dir, rrd = section_paths(out_dir, NAME)
    files = [write_tracking_csv(res_dir / "trajectory.csv", traj)]
    sets = {"X": X, "U": U, "Omega": d.Omega, "C_N": d.C_N}
    files.append(
        write_json(
            res_dir / "sets.json",
            {
                "A": [A.tolist()],
                "B": [B.tolist()],
                "K": d.K.tolist(),
                "N": d.N,
                "lifted": {"F_N": ctrl.lifted.F_N.tolist(), "g_N": ctrl.lifted.g_N.tolist()},
                "sets": {k: set_record(v) for k, v in sets.items()},
                "params": params,
            },
        )
    )
    c = traj.c if traj.c is not None else np.zeros(traj.steps)
    zero = np.flatnonzero(c == 0.0)
    metrics = {
        "steps": traj.steps,
        "tracking_cost": tracking_cost(traj.error[:-1], traj.u[:, 1:], q["Q"], q["R"]),
        **error_norms(traj),
        "state_margin": constraint_margin(X, traj.error),
        "input_margin": constraint_margin(U, traj.u[:, 1:]),
        "area_omega": d.Omega.volume,
        "area_cn": d.C_N.volume,
        "lifted_variables": int(d.N * 1 + 2 + 1),
        "lifted_constraints": int(ctrl.lifted.F_N.shape[0]),
        "c_initial": float(c[0]),
        "step_c_zero": int(zero[0]) if zero.size else -1,
    }
    files.append(write_json(res_dir / "metrics.json", metrics))
    files.append(write_json(res_dir / "timing.json", timing(traj), rounded=False))
    files += figures.save(
        figures.states_and_input(traj, title="Improved IC (Algorithm 2)"),
        fig_dir,
        "states_input",
        NOTEBOOK,
    )
    files += figures.save(
        figures.tracking_plane(traj, title="Robot and reference"), fig_dir, "plane", NOTEBOOK
    )
    files += figures.save(
        figures.phase_plane({"X": X, "C_N": d.C_N, "Omega": d.Omega}, traj),
        fig_dir,
        "phase_plane",
        NOTEBOOK,
    )
    files.append(record(rrd, NAME, traj, {"X": X, "C_N": d.C_N, "Omega": d.Omega}))
    return SectionResult(NAME, params, traj, {"Omega": d.Omega, "C_N": d.C_N}, metrics, files)
