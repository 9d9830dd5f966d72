"""Section 2.3, MPC2: the time-varying prediction along the reference."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ._mpc import run_mpc
from ._mpc import validate as _validate
from .common import SectionResult

NAME = "mpc2"
NOTEBOOK = "notebooks/05_mpc2.ipynb"


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.MPC2`)."""
    return _validate(p, NAME)


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    return run_mpc(
        NAME, NOTEBOOK, "time-varying", "MPC2 (time-varying prediction)", params, out_dir
    )


__all__ = ["NAME", "run", "validate"]
