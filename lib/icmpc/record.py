"""Rerun recordings of a closed loop and its sets, with a blueprint saved into the file.

``rerun recordings/<section>.rrd`` opens straight into the layout: the robot's pose, trail
and reference in a 2-D view (tracking sections), the sets and the error path in a
phase-plane view, and time series of the errors, inputs, c and the solve time per step, on
the timelines ``step`` and ``time``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .polytope import Polytope
from .simulate import Trajectory

__all__ = ["record"]

_SET_COLORS = {
    "X": (128, 128, 128),
    "C_N": (31, 119, 180),
    "C_max": (148, 103, 189),
    "Omega": (44, 160, 44),
}


def _blueprint(tracking: bool, has_c: bool) -> rrb.Blueprint:
    series = [
        rrb.TimeSeriesView(origin="/series/error", name="errors"),
        rrb.TimeSeriesView(origin="/series/input", name="inputs"),
    ]
    if has_c:
        series.append(rrb.TimeSeriesView(origin="/series/c", name="interpolation coefficient c"))
    series.append(
        rrb.TimeSeriesView(origin="/series/solve_time_us", name="solve time per step [us]")
    )
    views: list[rrb.View | rrb.Container] = []
    if tracking:
        views.append(rrb.Spatial2DView(origin="/world", name="robot and reference"))
    views.append(rrb.Spatial2DView(origin="/phase", name="phase plane"))
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*views), rrb.Vertical(*series), column_shares=[3, 2]),
        collapse_panels=False,
    )


def record(
    path: Path, name: str, traj: Trajectory, sets: dict[str, Polytope] | None = None
) -> Path:
    """Write ``path`` (.rrd) for the run ``traj`` of section ``name``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tracking = traj.reference is not None
    rec = rr.RecordingStream("icmpc", recording_id=f"icmpc-{name}", send_properties=False)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")  # atomic: renamed when complete
    rec.save(tmp, default_blueprint=_blueprint(tracking, traj.c is not None))
    for sname, P in (sets or {}).items():
        V = P.vertices
        rec.log(
            f"phase/sets/{sname}",
            rr.LineStrips2D(
                [np.vstack([V, V[:1]])], colors=[_SET_COLORS.get(sname, (0, 0, 0))], labels=[sname]
            ),
            static=True,
        )
    if tracking:
        assert traj.reference is not None
        rec.log(
            "world/reference",
            rr.LineStrips2D([traj.reference[:, :2]], colors=[(120, 120, 120)]),
            static=True,
        )
    E = traj.error
    n_in = traj.u.shape[1]
    for k in range(len(traj.t)):
        rec.set_time("step", sequence=k)
        rec.set_time("time", duration=float(traj.t[k]))
        rec.log("phase/error", rr.Points2D([E[k, :2]], colors=[(214, 39, 40)], radii=[0.06]))
        rec.log("phase/path", rr.LineStrips2D([E[: k + 1, :2]], colors=[(214, 39, 40)]))
        for i in range(E.shape[1]):
            rec.log(f"series/error/e{i + 1}", rr.Scalars([float(E[k, i])]))
        if tracking:
            S = traj.state
            rec.log("world/robot", rr.Points2D([S[k, :2]], colors=[(214, 39, 40)], radii=[0.08]))
            rec.log(
                "world/heading",
                rr.Arrows2D(
                    origins=[S[k, :2]], vectors=[0.4 * np.array([np.cos(S[k, 2]), np.sin(S[k, 2])])]
                ),
            )
            rec.log("world/trail", rr.LineStrips2D([S[: k + 1, :2]], colors=[(214, 39, 40)]))
            assert traj.reference is not None
            rec.log(
                "world/target",
                rr.Points2D([traj.reference[k, :2]], colors=[(60, 60, 60)], radii=[0.06]),
            )
        if k < traj.steps:
            for i in range(n_in):
                rec.log(f"series/input/u{i + 1}", rr.Scalars([float(traj.u[k, i])]))
            if traj.c is not None:
                rec.log("series/c", rr.Scalars([float(traj.c[k])]))
            rec.log("series/solve_time_us", rr.Scalars([float(traj.solve_time[k] * 1e6)]))
    rec.flush()
    rec.disconnect()
    os.replace(tmp, path)
    return path
