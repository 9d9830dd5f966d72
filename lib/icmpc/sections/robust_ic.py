"""Section 1.3: robust interpolation control, v in [v_min, v_max] (eqs. (1.11)-(1.12))."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..control import InterpolationControl, design_ic
from ..control.interpolation import ICDesign
from ..models import polytopic_error_model, seed_constraints
from ..params import checked
from ..simulate import Trajectory, simulate_linear
from ._ic import ic_outputs
from .common import SectionResult

NAME = "robust_ic"
NOTEBOOK = "notebooks/02_robust_ic.ipynb"


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.RobustIC`; one-line
    ParameterError otherwise)."""
    return checked(NAME, p)


def design(q: dict[str, Any]) -> ICDesign:
    r"""The offline part of Section 1.3 from checked parameters ``q``: the polytopic model
    (1.11), :math:`(A, B) \in \operatorname{conv}\{(A_1, B_1), (A_2, B_2)\}` with
    :math:`A_i = [[1, v_i\,dt], [0, 1]]` at :math:`v_1 = v_{min}`, :math:`v_2 = v_{max}`, the
    robust LQR gain K, the maximal robust invariant set :math:`\Omega_{max}` (Algorithm 5)
    and the robust N-step controlled invariant set :math:`C_N` (Algorithm 6)."""
    As, Bs = polytopic_error_model(q["v_min"], q["v_max"], q["dt"])
    X, U = seed_constraints(q["x_max"], q["u_max"])
    return design_ic(As, Bs, X, U, N=q["N"], Q=q["Q"], R=q["R"])


def controller(d: ICDesign) -> InterpolationControl:
    """Algorithm 1 with the robust vertex control (Appendix B on the vertex systems)."""
    return InterpolationControl.from_design(d)


def speed_weights(q: dict[str, Any]) -> np.ndarray:
    """The random convex weights :math:`\alpha_k` of the vertex systems, one row per step (the
    same seeded draw as ``alpha="random"``), so that the speed sequence
    :math:`v(k) = \alpha_{1,k} v_{min} + \alpha_{2,k} v_{max}` (1.12) can be shown."""
    return np.random.default_rng(q["seed"]).dirichlet(np.ones(2), size=q["steps"])


def simulate(q: dict[str, Any], ctrl: InterpolationControl) -> tuple[Trajectory, np.ndarray]:
    """The closed loop (1.12) whose speed varies randomly (seeded) inside [v_min, v_max] at
    every step, and that speed sequence v(k)."""
    As, Bs = polytopic_error_model(q["v_min"], q["v_max"], q["dt"])
    W = speed_weights(q)
    traj = simulate_linear(ctrl, As, Bs, q["x0"], q["steps"], dt=q["dt"], alpha=W)
    return traj, W @ np.array([q["v_min"], q["v_max"]])


def write(
    params: dict[str, Any],
    q: dict[str, Any],
    d: ICDesign,
    ctrl: InterpolationControl,
    traj: Trajectory,
    speed: np.ndarray,
    out_dir: str | Path = ".",
) -> SectionResult:
    """The results files, the figures and the recording of the section."""
    As, Bs = polytopic_error_model(q["v_min"], q["v_max"], q["dt"])
    model = {"A": [A.tolist() for A in As], "B": [B.tolist() for B in Bs]}
    return ic_outputs(
        NAME,
        NOTEBOOK,
        params,
        d,
        ctrl,
        traj,
        q["Q"],
        q["R"],
        out_dir,
        "Robust IC (polytopic model)",
        model,
        speed=speed,
    )


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    """Robust sets (Algorithms 5 and 6), robust vertex control, and a closed loop whose speed
    varies randomly (seeded) inside [v_min, v_max] at every step: :func:`design`,
    :func:`controller`, :func:`simulate`, :func:`write` in order (the notebook's steps)."""
    q = validate(params)
    d = design(q)
    ctrl = controller(d)
    traj, speed = simulate(q, ctrl)
    return write(params, q, d, ctrl, traj, speed, out_dir)
