"""Section 1.3: robust interpolation control, v in [v_min, v_max] (eqs. (1.11)-(1.12))."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..control import InterpolationControl, design_ic
from ..models import polytopic_error_model, seed_constraints
from ..params import checked
from ..simulate import simulate_linear
from ._ic import ic_outputs
from .common import SectionResult

NAME = "robust_ic"
NOTEBOOK = "notebooks/02_robust_ic.ipynb"


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.RobustIC`; one-line
    ParameterError otherwise)."""
    return checked(NAME, p)


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    """Robust sets (Algorithms 5 and 6), robust vertex control, and a closed loop whose speed
    varies randomly (seeded) inside [v_min, v_max] at every step."""
    q = validate(params)
    As, Bs = polytopic_error_model(q["v_min"], q["v_max"], q["dt"])
    X, U = seed_constraints(q["x_max"], q["u_max"])
    d = design_ic(As, Bs, X, U, N=q["N"], Q=q["Q"], R=q["R"])
    ctrl = InterpolationControl.from_design(d)
    # the random convex weights of the vertex systems (the same draw as alpha="random"),
    # drawn here so that the speed sequence v(k) = a1 v_min + a2 v_max can be shown
    W = np.random.default_rng(q["seed"]).dirichlet(np.ones(len(As)), size=q["steps"])
    traj = simulate_linear(ctrl, As, Bs, q["x0"], q["steps"], dt=q["dt"], alpha=W)
    speed = W @ np.array([q["v_min"], q["v_max"]])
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
        "Robust IC (Section 1.3)",
        model,
        speed=speed,
    )
