"""IC against MPC on the same task: tracking a straight line with the nonlinear unicycle from
the same start, with the same weights on lateral error, heading error and turn rate.

Reported (deterministic): the tracking cost of each, the final errors, and the size of the
region of starts from which each closed loop converges without leaving X or U, estimated on
a grid of starting errors (for IC it is C_N, which the grid estimate must match). The
compute time per step is measured by ``benchmarks/bench_control.py`` (its committed JSON),
not here: timings are not reproducible byte for byte.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .. import figures
from ..control import MPC, ImprovedInterpolationControl, design_ic
from ..errors import InfeasibleError
from ..models import line_error, seed_constraints, straight_line_error_model
from ..params import checked
from ..polytope import Polytope
from ..record import record_comparison
from ..references import StraightLine
from ..simulate import Trajectory, simulate_tracking
from .common import SectionResult, pad_last, section_paths, write_json, write_trajectory_csv

NAME = "comparison"
NOTEBOOK = "notebooks/06_comparison.ipynb"


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.Comparison`)."""
    return checked(NAME, p)


def _line_cost(traj: Trajectory, q: dict[str, Any]) -> tuple[float, np.ndarray]:
    e = np.array([line_error(s, (0.0, 0.0), 0.0) for s in traj.state])
    cost = float(
        np.sum(
            q["q_lateral"] * e[:-1, 0] ** 2
            + q["q_heading"] * e[:-1, 1] ** 2
            + q["r_omega"] * traj.u[:, 1] ** 2
        )
    )
    return cost, e


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    q = validate(params)
    A, B = straight_line_error_model(q["v"], q["dt"])
    X, U = seed_constraints(q["x_max"], q["u_max"])
    d = design_ic(
        A, B, X, U, N=q["N"], Q=np.diag([q["q_lateral"], q["q_heading"]]), R=[[q["r_omega"]]]
    )
    ic = ImprovedInterpolationControl.from_design(d)
    # MPC on the same task: along-track error weighted too (the MPC also steers the speed,
    # bounded to [0, 2 v]); |omega| <= u_max as for IC
    mpc = MPC(
        q["dt"],
        np.diag([q["q_lateral"], q["q_lateral"], q["q_heading"]]),
        np.diag([q["r_omega"], q["r_omega"]]),
        N=q["horizon"],
        prediction="frozen",
        u_min=[0.0, -q["u_max"]],
        u_max=[2 * q["v"], q["u_max"]],
    )
    ref = StraightLine(speed=q["v"])
    runs = {
        "ic": simulate_tracking(ic, ref, q["pose0"], q["steps"], q["dt"]),
        "mpc": simulate_tracking(mpc, ref, q["pose0"], q["steps"], q["dt"]),
    }
    metrics: dict[str, Any] = {
        "task": "straight line, nonlinear unicycle",
        "pose0": q["pose0"].tolist(),
    }
    errs = {}
    for key, tr in runs.items():
        cost, e = _line_cost(tr, q)
        errs[key] = e
        metrics[key] = {
            "tracking_cost": cost,
            "final_error": float(np.linalg.norm(e[-1])),
            "max_abs_omega": float(np.max(np.abs(tr.u[:, 1]))),
        }
    # region of attraction on a grid of starting errors (e1, e2) in X with |e2| < pi (a
    # heading error is an angle: larger ones wrap around)
    h_max = min(q["x_max"], 3.0)
    g1 = np.linspace(-q["x_max"], q["x_max"], q["grid"])
    g2 = np.linspace(-h_max, h_max, q["grid"])
    ok = {"ic": 0, "mpc": 0}
    for e1 in g1:
        for e2 in g2:
            pose = np.array([0.0, e1, e2])
            for key, ctrl in (("ic", ic), ("mpc", mpc)):
                try:
                    tr = simulate_tracking(ctrl, ref, pose, q["steps"], q["dt"])
                except InfeasibleError:
                    continue
                _, e = _line_cost(tr, q)
                inside = bool(np.all(X.contains(e, tol=1e-6))) and bool(
                    np.all(np.abs(tr.u[:, 1]) <= q["u_max"] + 1e-6)
                )
                if inside and np.linalg.norm(e[-1]) < 1e-2:
                    ok[key] += 1
    total = q["grid"] ** 2
    area_x = float(2 * q["x_max"] * 2 * h_max)
    for key in ok:
        metrics[key]["region_fraction"] = ok[key] / total
        metrics[key]["region_area_estimate"] = area_x * ok[key] / total
    metrics["ic"]["area_cn"] = (
        d.C_N.intersect(Polytope.from_box([-q["x_max"], -h_max], [q["x_max"], h_max]))
        .minimal()
        .volume
    )
    metrics["grid"] = q["grid"]
    res_dir, fig_dir, rrd = section_paths(out_dir, NAME)
    files = [write_json(res_dir / "metrics.json", metrics)]
    cols = {"step": np.arange(q["steps"] + 1), "t": runs["ic"].t}
    for key in runs:
        cols[f"e1_{key}"], cols[f"e2_{key}"] = errs[key][:, 0], errs[key][:, 1]
        cols[f"omega_{key}"] = pad_last(runs[key].u[:, 1])
    files.append(write_trajectory_csv(res_dir / "trajectory.csv", cols))
    fig = figures.comparison(runs["ic"], runs["mpc"], errs["ic"], errs["mpc"], u_max=q["u_max"])
    files += figures.save(fig, fig_dir, "ic_vs_mpc", NOTEBOOK)
    files.append(
        record_comparison(
            rrd,
            runs,
            errs,
            {"C_N": d.C_N, "Omega": d.Omega},
            labels={"ic": f"improved IC (N = {q['N']})", "mpc": f"MPC1 (horizon {q['horizon']})"},
            params=params,
            omega_max=q["u_max"],
            about=(
                "**IC against MPC on the same task**: both track the x axis from the same "
                f"start pose {q['pose0'].tolist()} with the same weights. Plane (y up): the two "
                "paths and the reference. Phase plane: (lateral, heading) error of both with "
                "the IC's C_N and Ω_max. Series: errors, ω with its bound, solve time."
            ),
        )
    )
    return SectionResult(
        NAME, params, runs["ic"], {"C_N": d.C_N}, metrics, files, extra={"mpc": runs["mpc"]}
    )
