"""Section 2.3, MPC1: the model (2.4) frozen at the current reference point."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ._mpc import run_mpc
from ._mpc import validate as _validate
from .common import SectionResult

NAME = "mpc1"
NOTEBOOK = "notebooks/04_mpc1.ipynb"


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.MPC1`)."""
    return _validate(p, NAME)


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    return run_mpc(
        NAME, NOTEBOOK, "frozen", "MPC1 (model frozen at the reference point)", params, out_dir
    )


__all__ = ["NAME", "run", "validate"]
