"""Matplotlib figures of the report (PDF with TrueType fonts for LaTeX, PNG for a look)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from .control.vertex import VertexControl
from .polytope import Polytope
from .simulate import Trajectory

__all__ = ["phase_plane", "save", "states_and_input", "tracking_errors", "tracking_plane"]

plt.rcParams.update(
    {
        "pdf.fonttype": 42,
        "ps.fonttype": 42,
        "font.size": 9,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "figure.dpi": 110,
        "savefig.bbox": "tight",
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


def states_and_input(
    traj: Trajectory, labels: tuple[str, ...] = ("$e_1 = y$", r"$e_2 = \theta$"), title: str = ""
) -> Figure:
    """Error states, input and (IC) the interpolation coefficient over time (Figs. 2-4)."""
    rows = 3 if traj.c is not None else 2
    fig, ax = plt.subplots(rows, 1, figsize=(6.0, 1.9 * rows), sharex=True)
    t = traj.t
    for i in range(traj.error.shape[1]):
        ax[0].plot(t, traj.error[:, i], label=labels[i] if i < len(labels) else f"$e_{i + 1}$")
    ax[0].set_ylabel("error state")
    ax[0].legend(loc="upper right")
    u = traj.u[:, -1]
    ax[1].step(t[:-1], u, where="post", color="C3")
    ax[1].set_ylabel(r"$u = \omega$")
    if traj.c is not None:
        ax[2].step(t[:-1], traj.c, where="post", color="C2")
        ax[2].set_ylabel("$c$")
        ax[2].set_ylim(-0.05, 1.05)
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
) -> Figure:
    """The sets (Omega, C_N, X) in the error plane, the closed-loop path, and the simplicial
    partition of vertex control (App. B)."""
    fig, ax = plt.subplots(figsize=(5.0, 4.2))
    styles = {"X": ("0.5", "--"), "C_N": ("C0", "-"), "C_max": ("C4", ":"), "Omega": ("C2", "-")}
    for name, P in sets.items():
        color, ls = styles.get(name, ("k", "-"))
        V = _closed(P.vertices)
        label = {"C_N": "$C_N$", "Omega": r"$\Omega_{max}$", "C_max": "$C_{max}$"}.get(name, name)
        ax.plot(V[:, 0], V[:, 1], color=color, ls=ls, lw=1.3, label=label)
        if name in ("Omega", "C_N"):
            ax.fill(V[:, 0], V[:, 1], color=color, alpha=0.08)
    if vertex_control is not None:
        Vc = vertex_control.C_N.vertices
        for v in Vc:
            ax.plot([0, v[0]], [0, v[1]], color="C0", lw=0.4, alpha=0.6)
    if traj is not None:
        E = traj.error
        ax.plot(E[:, 0], E[:, 1], ".-", color="C3", ms=2.5, lw=0.8, label="closed loop")
        ax.plot(E[0, 0], E[0, 1], "o", color="C3", ms=5)
    ax.set_xlabel("$e_1$")
    ax.set_ylabel("$e_2$")
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return fig


def tracking_plane(traj: Trajectory, title: str = "") -> Figure:
    """The robot's path against the reference in the plane (Figs. 5 and 7)."""
    assert traj.reference is not None
    fig, ax = plt.subplots(figsize=(5.0, 4.2))
    R, S = traj.reference, traj.state
    ax.plot(R[:, 0], R[:, 1], color="0.4", lw=1.2, ls="--", label="reference")
    ax.plot(S[:, 0], S[:, 1], color="C3", lw=1.2, label="robot")
    ax.plot(S[0, 0], S[0, 1], "o", color="C3", ms=5)
    step = max(1, len(S) // 25)
    ax.quiver(
        S[::step, 0],
        S[::step, 1],
        np.cos(S[::step, 2]),
        np.sin(S[::step, 2]),
        color="C3",
        scale=30,
        width=0.004,
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return fig


def tracking_errors(traj: Trajectory, title: str = "") -> Figure:
    """Tracking errors and inputs over time (Figs. 6 and 7)."""
    fig, ax = plt.subplots(2, 1, figsize=(6.0, 3.8), sharex=True)
    t = traj.t
    names = ["$x - x_r$", "$y - y_r$", r"$\theta - \theta_r$"]
    for i in range(traj.error.shape[1]):
        ax[0].plot(
            t, traj.error[:, i], label=names[i] if traj.error.shape[1] == 3 else f"$e_{i + 1}$"
        )
    ax[0].set_ylabel("tracking error")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].step(t[:-1], traj.u[:, 0], where="post", label="$v$")
    ax[1].step(t[:-1], traj.u[:, 1], where="post", label=r"$\omega$")
    ax[1].set_ylabel("input")
    ax[1].set_xlabel("time [s]")
    ax[1].legend(loc="upper right", fontsize=8)
    if title:
        ax[0].set_title(title)
    fig.align_ylabels(ax)
    return fig


def comparison(ic: Trajectory, mpc: Trajectory, e_ic: np.ndarray, e_mpc: np.ndarray) -> Figure:
    """IC and MPC on the same straight-line task: path, errors and turn rate."""
    fig, ax = plt.subplots(1, 3, figsize=(10.0, 3.0))
    assert ic.reference is not None
    ax[0].plot(ic.reference[:, 0], ic.reference[:, 1], color="0.4", ls="--", label="reference")
    ax[0].plot(ic.state[:, 0], ic.state[:, 1], color="C0", label="improved IC")
    ax[0].plot(mpc.state[:, 0], mpc.state[:, 1], color="C3", label="MPC1")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].legend(fontsize=7)
    ax[1].plot(ic.t, e_ic[:, 0], color="C0", label="IC lateral")
    ax[1].plot(mpc.t, e_mpc[:, 0], color="C3", label="MPC lateral")
    ax[1].plot(ic.t, e_ic[:, 1], color="C0", ls=":", label="IC heading")
    ax[1].plot(mpc.t, e_mpc[:, 1], color="C3", ls=":", label="MPC heading")
    ax[1].set_xlabel("time [s]")
    ax[1].legend(fontsize=7)
    ax[2].step(ic.t[:-1], ic.u[:, 1], where="post", color="C0", label="IC")
    ax[2].step(mpc.t[:-1], mpc.u[:, 1], where="post", color="C3", label="MPC")
    ax[2].set_ylabel(r"$\omega$")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    return fig
