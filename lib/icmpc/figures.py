"""Matplotlib figures of the report (PDF with TrueType fonts for LaTeX, PNG for a look).

Every figure is made at the size it is printed at: :data:`HALF_WIDTH` for the figures the
report sets side by side (``width=0.49\\textwidth``, 3.16 in on A4 with 2.3 cm margins) and
:data:`FULL_WIDTH` for those at ``\\textwidth`` (6.46 in), with ``savefig.bbox`` left at the
figure's own size, so that the text is printed at its font size: at least
:data:`MIN_FONT_PT` (8 pt), which ``tests/test_figures.py`` checks against the include widths
in ``report/sections/*.tex``."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
from matplotlib.figure import Figure

from .control.vertex import VertexControl
from .errors import DimensionError
from .polytope import Polytope
from .simulate import Trajectory

__all__ = [
    "FULL_WIDTH",
    "HALF_WIDTH",
    "MIN_FONT_PT",
    "comparison",
    "phase_plane",
    "plot_set",
    "roa_map",
    "save",
    "sets_3d",
    "states_and_input",
    "study_runs",
    "timing_cdf",
    "tracking_errors",
    "tracking_plane",
    "variants",
]

HALF_WIDTH = 3.15  # inches: printed at 0.49 \textwidth = 3.16 in
FULL_WIDTH = 6.4  # inches: printed at \textwidth = 6.46 in
MIN_FONT_PT = 8.0

plt.rcParams.update(
    {
        "pdf.fonttype": 42,
        "ps.fonttype": 42,
        "font.size": 8.5,
        "axes.titlesize": 9,
        "axes.labelsize": 8.5,
        "xtick.labelsize": 8,
        "ytick.labelsize": 8,
        "legend.fontsize": 8,
        "legend.framealpha": 0.85,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "lines.linewidth": 1.2,
        "figure.dpi": 110,
        "figure.constrained_layout.use": True,
        # the PDF is the figure's own size (no tight bbox): printed at the include width
        # the text has its font size
        "savefig.bbox": None,
    }
)


def save(fig: Figure, out_dir: Path, name: str, source: str) -> list[Path]:
    """``out_dir/name.pdf`` (fonttype 42, no timestamps: reproducible) and ``name.png``.

    ``source`` (the notebook that makes the figure) goes into the PDF metadata."""
    from ._io import atomic_path  # each file written to a temporary, then renamed

    pdf, png = out_dir / f"{name}.pdf", out_dir / f"{name}.png"
    with atomic_path(pdf) as tmp:
        fig.savefig(
            tmp,
            format="pdf",
            metadata={"CreationDate": None, "Creator": f"icmpc ({source})", "Producer": None},
        )
    with atomic_path(png) as tmp:
        fig.savefig(tmp, format="png", dpi=130, metadata={"Software": f"icmpc ({source})"})
    plt.close(fig)
    return [pdf, png]


def _closed(V: np.ndarray) -> np.ndarray:
    return np.vstack([V, V[:1]])


def _ccw(V: np.ndarray) -> np.ndarray:
    """The vertices of a convex polygon in counter-clockwise order: ``V`` itself when it is
    already (a rotation of) that order, else sorted by their angle about the centroid."""
    ang = np.arctan2(V[:, 1] - V[:, 1].mean(), V[:, 0] - V[:, 0].mean())
    order = np.argsort(ang, kind="stable")
    k = int(np.flatnonzero(order == 0)[0])
    if np.array_equal(np.roll(order, -k), np.arange(len(V))):
        return V
    return V[order]


def plot_set(
    P: Polytope,
    ax: Any | None = None,
    *,
    color: Any = "C0",
    fill_alpha: float = 0.15,
    lw: float = 1.2,
    ls: Any = "-",
    label: str | None = None,
    zorder: float | None = None,
) -> Any:
    """Draw a polytope of 2 or 3 dimensions in one call, on ``ax`` (new axes when None, 3-D
    ones for a 3-D set), and return the axes.

    2-D: the boundary through its vertices in counter-clockwise order (``ls``, ``lw``) and,
    with ``fill_alpha > 0``, the filled polygon. 3-D: each facet as the convex polygon of its
    vertices (a Poly3DCollection), translucent with ``fill_alpha > 0``, else its edges only.
    The figures draw their sets with it (the phase plane, the 3-D sets).

    Raises
    ------
    DimensionError
        For a set of another dimension, or an empty or unbounded one (nothing to draw).
    """
    if not isinstance(P, Polytope) or P.dim not in (2, 3):
        raise DimensionError(
            f"plot_set draws a Polytope of 2 or 3 dimensions, got "
            f"{P.dim if isinstance(P, Polytope) else type(P).__name__}"
            + ("-D" if isinstance(P, Polytope) else "")
            + "; project it first (P.project([i, j]))"
        )
    if P.is_empty or not P.is_bounded:
        raise DimensionError(
            f"plot_set needs a nonempty bounded set, got {'an empty' if P.is_empty else 'an unbounded'} one"
        )
    z: dict[str, Any] = {} if zorder is None else {"zorder": zorder}
    if P.dim == 2:
        if ax is None:
            _, ax = plt.subplots(figsize=(HALF_WIDTH, 3.0))
        V = _closed(_ccw(P.vertices))
        ax.plot(V[:, 0], V[:, 1], color=color, ls=ls, lw=lw, label=label, **z)
        if fill_alpha > 0:
            ax.fill(V[:, 0], V[:, 1], color=color, alpha=fill_alpha, lw=0, **z)
        return ax
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

    new = ax is None
    if ax is None:
        ax = plt.figure(figsize=(HALF_WIDTH, 3.0)).add_subplot(projection="3d")
    coll = Poly3DCollection(
        _facet_polygons(P),
        facecolor=color if fill_alpha > 0 else "none",
        alpha=fill_alpha if fill_alpha > 0 else None,
        edgecolor=color,
        linewidths=0.1 if fill_alpha > 0 else 0.9,
        label=label,
        **z,
    )
    # the data limits from the vertices, not from the collection: matplotlib pads faces of
    # fewer vertices with uninitialized memory (np.empty) and its autolim reads the padding,
    # which once gave an infinite z limit ("Axis limits cannot be NaN or Inf" in CI)
    had = ax.has_data()
    ax.add_collection3d(coll, autolim=False)
    V = P.vertices
    ax.auto_scale_xyz(V[:, 0], V[:, 1], V[:, 2], had_data=had)
    if new:
        lo, hi = P.vertices.min(axis=0), P.vertices.max(axis=0)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
    return ax


ERROR_LABELS_2 = ("$e_1 = y$ [m]", r"$e_2 = \theta$ [rad]")
_BOUND = {"color": "0.35", "ls": (0, (4, 2)), "lw": 0.8}
RUN_COLORS = ("C3", "C1", "C4", "C5")  # closed loops: red, orange, ... (sets use C0, C2, grey)


def _bounds(ax: Any, lo: float | None, hi: float | None, label: str | None = None) -> None:
    """Dashed horizontal lines at an input's bounds."""
    first = True
    for b in (lo, hi):
        if b is not None and np.isfinite(b):
            ax.axhline(b, **_BOUND, label=label if first else None)
            first = False


def states_and_input(
    traj: Trajectory,
    labels: tuple[str, ...] = ERROR_LABELS_2,
    title: str = "",
    u_max: float | None = None,
    speed: np.ndarray | None = None,
) -> Figure:
    """Error states, the input u = ω with its bounds, (IC) the interpolation coefficient c
    and (robust IC) the speed sequence v(k) over time (Figs. 2-4)."""
    rows = 2 + (traj.c is not None) + (speed is not None)
    fig, axs = plt.subplots(rows, 1, figsize=(HALF_WIDTH, 0.35 + 1.15 * rows), sharex=True)
    ax = list(np.atleast_1d(axs))
    t = traj.t
    for i in range(traj.error.shape[1]):
        ax[0].plot(t, traj.error[:, i], label=labels[i] if i < len(labels) else f"$e_{i + 1}$")
    # the unit of each error is in its legend label ([m] and [rad] for the 2-D model)
    ax[0].set_ylabel("error [m], [rad]" if labels == ERROR_LABELS_2 else "error")
    ax[0].legend(loc="best", ncol=2)  # where it covers the least of the curves
    ax[1].step(t[:-1], traj.u[:, -1], where="post", color="C3", label=r"$u = \omega$")
    if u_max is not None:
        _bounds(ax[1], -u_max, u_max, r"$\pm u_{max}$")
        ax[1].set_ylim(-1.25 * u_max, 1.25 * u_max)
    ax[1].set_ylabel(r"$\omega$ [rad/s]")
    ax[1].legend(loc="best", ncol=2)
    r = 2
    if traj.c is not None:
        ax[r].step(t[:-1], traj.c, where="post", color="C2")
        ax[r].set_ylabel("$c$")
        ax[r].set_ylim(-0.05, 1.05)
        r += 1
    if speed is not None:
        ax[r].step(t[:-1], speed, where="post", color="C5", lw=0.8)
        ax[r].set_ylabel("$v(k)$ [m/s]")
    ax[-1].set_xlabel("time [s]")
    if title:
        ax[0].set_title(title)
    fig.align_ylabels(ax)
    return fig


def variants(runs: Mapping[str, Trajectory], u_max: float | None = None, title: str = "") -> Figure:
    """Several runs of the same task over time (the improved IC's lifted (1.20)-(1.21) and
    Minkowski (1.22) variants): lateral and heading error, turn rate with its bounds, c."""
    has_c = any(tr.c is not None for tr in runs.values())
    rows = 3 + has_c
    fig, axs = plt.subplots(rows, 1, figsize=(HALF_WIDTH, 0.35 + 1.05 * rows), sharex=True)
    ax = list(axs)
    styles = ("-", (0, (3, 1.5)), ":", "-.")
    for j, (name, tr) in enumerate(runs.items()):
        ls, col = styles[j % len(styles)], RUN_COLORS[j % len(RUN_COLORS)]
        ax[0].plot(tr.t, tr.error[:, 0], color=col, ls=ls, label=name)
        ax[1].plot(tr.t, tr.error[:, 1], color=col, ls=ls, label=name)
        ax[2].step(tr.t[:-1], tr.u[:, -1], where="post", color=col, ls=ls, label=name)
        if tr.c is not None:
            ax[3].step(tr.t[:-1], tr.c, where="post", color=col, ls=ls, label=name)
    ax[0].set_ylabel(ERROR_LABELS_2[0].replace("$e_1 = y$", "$y$"))
    ax[1].set_ylabel(r"$\theta$ [rad]")
    ax[2].set_ylabel(r"$\omega$ [rad/s]")
    if u_max is not None:
        _bounds(ax[2], -u_max, u_max)
        ax[2].set_ylim(-1.25 * u_max, 1.25 * u_max)
    if has_c:
        ax[3].set_ylabel("$c$")
        ax[3].set_ylim(-0.05, 1.05)
    ax[0].legend(loc="lower right")
    ax[-1].set_xlabel("time [s]")
    if title:
        ax[0].set_title(title)
    fig.align_ylabels(ax)
    return fig


def phase_plane(
    sets: dict[str, Polytope],
    traj: Trajectory | None = None,
    vertex_control: VertexControl | None = None,
    title: str = "",
    others: Mapping[str, Trajectory] | None = None,
    max_rays: int = 12,
    labels: tuple[str, str] = ERROR_LABELS_2,
) -> Figure:
    """The sets (Omega, C_N, X) in the error plane, the closed-loop path(s), and the simplicial
    partition of vertex control (App. B), thinned to at most ``max_rays`` rays (every k-th
    vertex of C_N; the legend says which)."""
    fig, ax = plt.subplots(figsize=(HALF_WIDTH, 3.3))
    styles = {"X": ("0.45", "--"), "C_N": ("C0", "-"), "C_max": ("C4", ":"), "Omega": ("C2", "-")}
    for name, P in sets.items():
        color, ls = styles.get(name, ("k", "-"))
        label = {"C_N": "$C_N$", "Omega": r"$\Omega_{max}$", "C_max": "$C_{max}$"}.get(name, name)
        fill = 0.08 if name in ("Omega", "C_N") else 0.0
        plot_set(P, ax, color=color, ls=ls, lw=1.2, label=label, fill_alpha=fill)
    if vertex_control is not None:
        Vc = vertex_control.C_N.vertices
        k = max(1, int(np.ceil(len(Vc) / max_rays)))
        shown = Vc[::k]
        lab = "vertex-control partition" if k == 1 else f"partition: every {k}th of {len(Vc)} rays"
        for j, v in enumerate(shown):
            ax.plot(
                [0, v[0]], [0, v[1]], color="C0", lw=0.4, alpha=0.5, label=lab if j == 0 else None
            )
    runs: dict[str, Trajectory] = {}
    if traj is not None:
        runs["closed loop"] = traj
    runs.update(others or {})
    for j, (name, tr) in enumerate(runs.items()):
        E = tr.error
        col = RUN_COLORS[j % len(RUN_COLORS)]
        if j == 0:
            ax.plot(E[:, 0], E[:, 1], ".-", color=col, ms=2.0, lw=0.8, label=name)
        else:
            ax.plot(E[:, 0], E[:, 1], color=col, ls=(0, (3, 1.5)), lw=1.0, label=name)
        ax.plot(E[0, 0], E[0, 1], "o", color=col, ms=4)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    fig.legend(loc="outside lower center", ncol=2)
    if title:
        ax.set_title(title)
    return fig


def tracking_plane(
    traj: Trajectory,
    title: str = "",
    others: Mapping[str, Trajectory] | None = None,
    name: str = "robot",
) -> Figure:
    """The robot's path against the reference in the plane (Figs. 5 and 7). The reference is
    drawn dashed and dark on top of the robot's (wider, lighter) path, so it stays visible
    where the robot tracks it."""
    if traj.reference is None:
        raise ValueError("tracking_plane needs a tracking run (a Trajectory with a reference)")
    R, S = traj.reference, traj.state
    span = np.ptp(np.vstack([R[:, :2], S[:, :2]]), axis=0)
    aspect = float(np.clip(span[1] / max(span[0], 1e-9), 0.35, 1.0))
    fig, ax = plt.subplots(figsize=(HALF_WIDTH, 0.9 + 2.4 * aspect))
    runs = {name: traj, **(others or {})}
    for j, (run, tr) in enumerate(runs.items()):
        col = RUN_COLORS[j % len(RUN_COLORS)]
        P = tr.state
        ax.plot(
            P[:, 0],
            P[:, 1],
            color=col,
            lw=2.2 if j == 0 else 1.2,
            ls="-" if j == 0 else (0, (3, 1.5)),
            alpha=0.55 if j == 0 else 0.9,
            label=run,
            zorder=2,
        )
        ax.plot(P[0, 0], P[0, 1], "o", color=col, ms=4, zorder=3)
    step = max(1, len(S) // 12)
    ax.quiver(
        S[::step, 0],
        S[::step, 1],
        np.cos(S[::step, 2]),
        np.sin(S[::step, 2]),
        color="C3",
        scale=25,
        width=0.006,
        zorder=3,
    )
    ax.plot(R[:, 0], R[:, 1], color="k", lw=1.0, ls=(0, (4, 2)), label="reference", zorder=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x$ [m]")
    ax.set_ylabel("$y$ [m]")
    ax.legend(loc="best")
    if title:
        ax.set_title(title)
    return fig


def tracking_errors(
    traj: Trajectory,
    title: str = "",
    u_min: np.ndarray | None = None,
    u_max: np.ndarray | None = None,
) -> Figure:
    """Tracking errors (position [m], heading [rad]) and inputs (v [m/s], ω [rad/s]) with
    their bounds over time (Figs. 6 and 7)."""
    fig, axs = plt.subplots(3, 1, figsize=(HALF_WIDTH, 3.9), sharex=True)
    ax = list(axs)
    t, E = traj.t, traj.error
    if E.shape[1] == 3:
        ax[0].plot(t, E[:, 0], color="C0", label="$x - x_r$")
        ax[0].plot(t, E[:, 1], color="C1", label="$y - y_r$")
        ax[0].set_ylabel("position error [m]")
        ax[1].plot(t, E[:, 2], color="C2", label=r"$\theta - \theta_r$")
        ax[1].set_ylabel(r"$\theta - \theta_r$ [rad]")
    else:
        ax[0].plot(t, E[:, 0], color="C0")
        ax[0].set_ylabel("$y$ [m]")
        ax[1].plot(t, E[:, 1], color="C2")
        ax[1].set_ylabel(r"$\theta$ [rad]")
    ax[0].legend(loc="best", ncol=2)  # where it covers the least of the curves
    names = ("$v$ [m/s]", r"$\omega$ [rad/s]")
    for i, col in enumerate(("C3", "C4")):
        ax[2].step(t[:-1], traj.u[:, i], where="post", color=col, label=names[i])
        lo = None if u_min is None else float(np.asarray(u_min)[i])
        hi = None if u_max is None else float(np.asarray(u_max)[i])
        for b in (lo, hi):
            if b is not None:
                ax[2].axhline(b, color=col, ls=(0, (4, 2)), lw=0.8, alpha=0.7)
    ax[2].set_ylabel("input (- - bounds)")
    ax[2].legend(loc="best", ncol=2)
    ax[2].set_xlabel("time [s]")
    if title:
        ax[0].set_title(title)
    fig.align_ylabels(ax)
    return fig


def partition(
    regions: Sequence[np.ndarray], Omega: Polytope, C_N: Polytope, title: str = ""
) -> Figure:
    """Explicit IC (Algorithm 1's output): the simplicial regions of C_N \\ Omega, each with
    its own affine law, coloured by region, and Omega (u = K x) in grey."""
    fig, ax = plt.subplots(figsize=(HALF_WIDTH, 3.3))
    cmap = plt.get_cmap("tab20")
    colours = [cmap(i) for i in range(20) if i not in (14, 15)]  # no greys: Omega is grey
    for k, V in enumerate(regions):
        ax.fill(V[:, 0], V[:, 1], color=colours[k % len(colours)], lw=0.3, ec="white", alpha=0.9)
    O = _closed(Omega.vertices)
    ax.fill(O[:, 0], O[:, 1], color="0.75", ec="k", lw=0.6, label=r"$\Omega_{max}$: $u = Kx$")
    C = _closed(C_N.vertices)
    ax.plot(C[:, 0], C[:, 1], color="k", lw=0.8, label="$C_N$")
    ax.set_xlabel(ERROR_LABELS_2[0])  # as the phase plane beside it (e1 = y, e2 = theta)
    ax.set_ylabel(ERROR_LABELS_2[1])
    ax.legend(
        loc="upper center",
        bbox_to_anchor=(0.5, -0.2),
        ncol=2,
        title=f"{len(regions)} regions, one affine law each",
    )
    ax.set_title(title or "explicit IC: the partition of $C_N$")
    return fig


def tracking_ic(
    traj: Trajectory,
    v_bounds: tuple[float, float],
    omega_bounds: tuple[float, float],
    title: str = "",
) -> Figure:
    """The tracking IC's closed loop: the robot-frame errors (along-track e1, lateral e2 [m],
    heading e3 [rad]), the inputs v [m/s] and ω [rad/s] with their bounds, and the
    interpolation coefficient c over time."""
    fig, axs = plt.subplots(4, 1, figsize=(HALF_WIDTH, 4.9), sharex=True)
    ax = list(axs)
    t, E = traj.t, traj.error
    ax[0].plot(t, E[:, 0], color="C0", label="$e_1$ along-track")
    ax[0].plot(t, E[:, 1], color="C1", label="$e_2$ lateral")
    ax[0].set_ylabel("$e_1$, $e_2$ [m]")
    ax[0].legend(loc="best")  # where it covers the least of the curves
    ax[1].plot(t, E[:, 2], color="C2")
    ax[1].set_ylabel("$e_3$ [rad]")
    ax[2].step(t[:-1], traj.u[:, 0], where="post", color="C3", label="$v$ [m/s]")
    ax[2].step(t[:-1], traj.u[:, 1], where="post", color="C4", label=r"$\omega$ [rad/s]")
    for b in v_bounds:
        ax[2].axhline(b, color="C3", ls=(0, (4, 2)), lw=0.8, alpha=0.7)
    for b in omega_bounds:
        ax[2].axhline(b, color="C4", ls=(0, (4, 2)), lw=0.8, alpha=0.7)
    ax[2].set_ylabel("input (- - bounds)")
    ax[2].legend(loc="best", ncol=2)
    if traj.c is not None:
        ax[3].step(t[:-1], traj.c, where="post", color="k")
    ax[3].set_ylabel("$c$")
    ax[3].set_ylim(-0.05, 1.05)
    ax[3].set_xlabel("time [s]")
    if title:
        ax[0].set_title(title)
    fig.align_ylabels(ax)
    return fig


def comparison(
    ic: Trajectory,
    mpc: Trajectory,
    e_ic: np.ndarray,
    e_mpc: np.ndarray,
    u_max: float | None = None,
) -> Figure:
    """IC and MPC on the same straight-line task: path, lateral and heading error, turn rate
    with its bound."""
    if ic.reference is None:
        raise ValueError("comparison needs tracking runs (Trajectories with a reference)")
    fig, axs = plt.subplots(2, 2, figsize=(FULL_WIDTH, 4.2))
    a = axs.ravel()
    a[0].plot(ic.state[:, 0], ic.state[:, 1], color="C0", label="improved IC")
    a[0].plot(mpc.state[:, 0], mpc.state[:, 1], color="C3", label="MPC1")
    a[0].plot(
        ic.reference[:, 0], ic.reference[:, 1], color="k", lw=1.0, ls=(0, (4, 2)), label="reference"
    )
    a[0].set_xlabel("$x$ [m]")
    a[0].set_ylabel("$y$ [m]")
    a[0].legend()
    for k, (ylab, col) in enumerate((("lateral error [m]", 0), ("heading error [rad]", 1))):
        ax = a[1 + k]
        ax.plot(ic.t, e_ic[:, col], color="C0", label="improved IC")
        ax.plot(mpc.t, e_mpc[:, col], color="C3", ls=(0, (3, 1.5)), label="MPC1")
        ax.set_ylabel(ylab)
        ax.set_xlabel("time [s]")
        ax.legend()
    a[3].step(ic.t[:-1], ic.u[:, 1], where="post", color="C0", label="improved IC")
    a[3].step(mpc.t[:-1], mpc.u[:, 1], where="post", color="C3", ls=(0, (3, 1.5)), label="MPC1")
    if u_max is not None:
        _bounds(a[3], -u_max, u_max, r"$\pm u_{max}$")
    a[3].set_ylabel(r"$\omega$ [rad/s]")
    a[3].set_xlabel("time [s]")
    a[3].legend()
    return fig


#: outcome -> (marker, colour, label) of the region-of-attraction maps (icmpc.study.OUTCOMES)
OUTCOME_STYLE = {
    "converged": ("o", "C2", "converges"),
    "infeasible": ("x", "0.45", "infeasible"),
    "violated": ("^", "C3", "violates a constraint"),
    "not_converged": ("s", "C1", "does not converge"),
}


def roa_map(
    maps: Mapping[str, Mapping[str, tuple[np.ndarray, Sequence[str]]]],
    cn: Mapping[str, Polytope | None],
    axes: Mapping[str, tuple[str, str]],
    labels: Mapping[str, str],
    title: str = "",
    own: Mapping[str, Mapping[str, Polytope | None]] | None = None,
) -> Figure:
    """Region-of-attraction maps: for each controller (``maps[ctrl][slice] = (starts (K, 2),
    outcomes)``) and 2-D slice of the starting error, the outcome of the closed loop from
    each start, with the slice of the IC's C_N drawn on top (``cn[slice]``) and, dashed, the
    slice of the controller's own feasible set where given (``own[ctrl][slice]``). One row
    per controller and one column per slice; with a single slice, one column per
    controller."""
    ctrls = list(maps)
    slices = list(next(iter(maps.values())))
    one = len(slices) == 1
    nr, nc = (1, len(ctrls)) if one else (len(ctrls), len(slices))
    fig, axs = plt.subplots(
        nr, nc, figsize=(FULL_WIDTH, 2.6 if one else 1.45 * nr + 0.55), squeeze=False
    )
    seen: set[str] = set()
    for i, ctrl in enumerate(ctrls):
        for j, sl in enumerate(slices):
            ax = axs[0, i] if one else axs[i, j]
            P, outcomes = maps[ctrl][sl]
            k = max(math.isqrt(len(outcomes)), 2)
            size = float(np.clip(2400.0 / (k * k), 3.0, 40.0))
            for o, (mk, col, lab) in OUTCOME_STYLE.items():
                sel = np.array([x == o for x in outcomes], dtype=bool)
                if sel.any():
                    ax.scatter(
                        P[sel, 0],
                        P[sel, 1],
                        marker=mk,
                        s=size,
                        color=col,
                        lw=0.8,
                        label=lab if o not in seen else None,
                        zorder=2,
                    )
                    seen.add(o)
            S = cn.get(sl)
            if S is not None:
                V = _closed(S.vertices)
                ax.plot(
                    V[:, 0],
                    V[:, 1],
                    color="k",
                    lw=1.0,
                    zorder=3,
                    label="IC's $C_N$" if "cn" not in seen else None,
                )
                seen.add("cn")
            T = (own or {}).get(ctrl, {}).get(sl)
            if T is not None:
                V = _closed(T.vertices)
                ax.plot(
                    V[:, 0],
                    V[:, 1],
                    color="C1",
                    lw=1.0,
                    ls=(0, (4, 2)),
                    zorder=3,
                    label="its feasible set" if "own" not in seen else None,
                )
                seen.add("own")
            ax.set_xlabel(axes[sl][0])
            ax.set_ylabel(axes[sl][1])
            ax.set_title(labels[ctrl] + ("" if one else f" ({sl[:2]}-{sl[2:]})"), fontsize=8.5)
    handles, labs = [], []
    for ax in axs.ravel():
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labs += lab
    fig.legend(handles, labs, loc="outside lower center", ncol=len(labs))
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def study_runs(
    runs: Mapping[str, Trajectory],
    labels: Mapping[str, str],
    input_bounds: tuple[np.ndarray, np.ndarray],
    input_names: Sequence[str],
    title: str = "",
) -> Figure:
    """The study's closed loops from one common start: the full error norm (log scale) and
    each applied input with its bounds, one line per controller."""
    m = len(input_names)
    fig, axs = plt.subplots(1, 1 + m, figsize=(FULL_WIDTH, 2.6))
    styles = ("-", (0, (4, 1.5)), (0, (1, 1)), (0, (6, 1.5, 1, 1.5)), (0, (2, 2)))
    colors = ("C0", "C3", "C4", "C2", "C1")
    for k, (ctrl, tr) in enumerate(runs.items()):
        ls = styles[k % len(styles)]
        col = colors[k % len(colors)]
        e = np.maximum(np.linalg.norm(tr.error, axis=1), 1e-16)
        axs[0].semilogy(tr.t, e, color=col, ls=ls, label=labels[ctrl])
        for i in range(m):
            axs[1 + i].step(tr.t[:-1], tr.u[:, -m + i], where="post", color=col, ls=ls)
    axs[0].set_ylabel(r"$\|e\|$ (m and rad mixed)")
    axs[0].set_xlabel("time [s]")
    # below the panels, off the data (on the left panel it hid the curves and the label)
    fig.legend(loc="outside lower center", ncol=min(len(runs), 3))
    lo, hi = input_bounds
    for i in range(m):
        _bounds(axs[1 + i], float(lo[i]), float(hi[i]), "bounds" if i == 0 else None)
        axs[1 + i].set_ylabel(input_names[i])
        axs[1 + i].set_xlabel("time [s]")
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def timing_cdf(
    panels: Mapping[str, Mapping[str, Sequence[float]]],
    labels: Mapping[str, str],
) -> Figure:
    r"""Compute time per call as distributions: one panel per task (its title: its key),
    one empirical CDF per controller (the share of its calls that took at most t, against t
    [us] on a log scale), in the study's colour and line style per controller
    (:func:`study_runs`); a controller's curve ends at 1 at its slowest call, and its
    median is where the curve crosses 1/2 (the dotted line)."""
    fig, axs = plt.subplots(1, max(1, len(panels)), figsize=(FULL_WIDTH, 2.5), sharey=True)
    axs = np.atleast_1d(axs)
    styles = ("-", (0, (4, 1.5)), (0, (1, 1)), (0, (6, 1.5, 1, 1.5)), (0, (2, 2)), "-")
    colors = ("C0", "C3", "C4", "C2", "C1", "C5")
    order = list(labels)
    for ax, (title, times) in zip(axs, panels.items(), strict=False):
        for key, t in times.items():
            v = np.sort(np.asarray(t, dtype=float))
            if v.size == 0:
                continue
            j = order.index(key) if key in order else len(order)
            share = np.arange(1, v.size + 1) / v.size
            ax.step(
                v,
                share,
                where="post",
                color=colors[j % len(colors)],
                ls=styles[j % len(styles)],
                label=labels.get(key, key),
            )
        ax.set_xscale("log")
        ax.axhline(0.5, color="0.6", lw=0.6, ls=":")
        ax.set_xlabel(r"time per call $t$ [$\mu$s]")
        ax.set_title(title, fontsize=9)
    axs[0].set_ylabel(r"share of calls $\leq t$")
    axs[0].set_ylim(0, 1.02)
    handles, labs = [], []
    for ax in axs:  # one legend entry per controller, below the panels
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labs:
                handles.append(h)
                labs.append(lab)
    if labs:  # (a small run may have timed nothing)
        fig.legend(handles, labs, loc="outside lower center", ncol=min(len(labs), 3))
    return fig


def _facet_polygons(P: Polytope, tol: float = 1e-7) -> list[np.ndarray]:
    """The facets of a 3-D polytope as polygons: for each row of its minimal form, the
    vertices on that plane (within ``tol`` times the set's scale), ordered by their angle
    about the facet's centroid in the plane (a convex polygon)."""
    M = P.minimal()
    V = M.vertices
    scale = max(1.0, float(np.max(np.abs(V))))
    out = []
    for f, g in zip(M.F, M.g, strict=True):
        n = f / np.linalg.norm(f)
        on = V[np.abs(V @ f - g) <= tol * scale * max(1.0, float(np.linalg.norm(f)))]
        if len(on) < 3:
            continue
        c = on.mean(axis=0)
        a = np.linalg.svd(np.eye(3) - np.outer(n, n))[0][:, :2]  # a basis of the plane
        xy = (on - c) @ a
        out.append(on[np.argsort(np.arctan2(xy[:, 1], xy[:, 0]))])
    return out


def sets_3d(
    panels: Mapping[str, Mapping[str, Polytope]],
    labels: tuple[str, str, str] = ("$e_1$ [m]", "$e_2$ [m]", "$e_3$ [rad]"),
) -> Figure:
    """Three-dimensional sets, one panel per entry of ``panels`` (its title: its key): the
    box X as edges, C_N and Omega as translucent polyhedra (each facet a polygon of its
    vertices, :func:`_facet_polygons`); each panel's axes span its X (ticks at half its bounds
    and 0, clear of the corners where two axes end; the labels say which error is which:
    e1 along-track, e2 lateral, e3 heading), each set drawn by :func:`plot_set`."""
    styles = {"X": ("0.25", 0.0), "C_N": ("C0", 0.16), "Omega": ("C2", 0.6)}
    names = {"X": "$X$", "C_N": "$C_N$", "Omega": r"$\Omega$"}
    # the 3-D axes place themselves: no constrained layout (it squeezes them and clips the
    # labels), each box drawn a little smaller than its cell so the z labels fit
    fig = plt.figure(figsize=(FULL_WIDTH, 2.5), layout="none")
    fig.subplots_adjust(left=0.0, right=0.96, bottom=0.13, top=0.93, wspace=0.08)
    handles: dict[str, Any] = {}
    for j, (title, sets) in enumerate(panels.items()):
        ax = fig.add_subplot(1, len(panels), j + 1, projection="3d")
        for name, P in sets.items():
            color, alpha = styles.get(name, ("k", 0.2))
            plot_set(P, ax, color=color, fill_alpha=alpha)
            handles.setdefault(
                name,
                matplotlib.patches.Patch(
                    facecolor=color if alpha > 0 else "none",
                    edgecolor=color,
                    alpha=max(alpha, 0.5) if alpha > 0 else 1.0,
                    label=names.get(name, name),
                ),
            )
        box = sets.get("X")
        if box is not None:
            lo, hi = box.vertices.min(axis=0), box.vertices.max(axis=0)
            for k, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):
                # ticks inside the bounds: at the box's corners two axes' end labels met
                axis.set_ticks([lo[k] / 2, 0.0, hi[k] / 2])
                axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(lo[2], hi[2])
        ax.set_xlabel(labels[0], labelpad=-4)
        ax.set_ylabel(labels[1], labelpad=-4)
        ax.set_zlabel(labels[2], labelpad=-4)
        ax.tick_params(pad=-2)
        ax.set_title(title, pad=0)
        ax.view_init(elev=22, azim=-58)
        ax.set_box_aspect(None, zoom=0.86)
    fig.legend(handles=list(handles.values()), loc="lower center", ncol=len(handles))
    return fig
