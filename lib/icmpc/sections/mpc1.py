"""Section 2.3, MPC1: the model (2.4) frozen at the current reference point."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..control import MPC
from ..references import Reference
from ..simulate import Trajectory
from . import _mpc
from ._mpc import validate as _validate
from .common import SectionResult

NAME = "mpc1"
NOTEBOOK = "notebooks/04_mpc1.ipynb"


def validate(p: dict[str, Any]) -> dict[str, Any]:
    """Checked, typed parameters (schema :class:`icmpc.params.MPC1`)."""
    return _validate(p, NAME)


PREDICTION = "frozen"
TITLE = "MPC1 (frozen prediction)"


def reference(q: dict[str, Any]) -> Reference:
    """The reference trajectory of checked parameters ``q``."""
    return _mpc.reference(q)


def controller(q: dict[str, Any]) -> MPC:
    """The MPC with the frozen prediction (:func:`icmpc.sections._mpc.controller`)."""
    return _mpc.controller(q, PREDICTION)


def simulate(q: dict[str, Any], ref: Reference, mpc: MPC) -> Trajectory:
    """The closed loop on the nonlinear unicycle from the reference's first pose + offset."""
    return _mpc.simulate(q, ref, mpc)


def write(
    params: dict[str, Any],
    q: dict[str, Any],
    ref: Reference,
    traj: Trajectory,
    out_dir: str | Path = ".",
) -> SectionResult:
    """The results files, the figures and the recording of the section."""
    return _mpc.write(NAME, NOTEBOOK, TITLE, params, q, ref, traj, out_dir)


def run(params: dict[str, Any], out_dir: str | Path = ".") -> SectionResult:
    """:func:`reference`, :func:`controller`, :func:`simulate`, :func:`write` in order (the
    notebook's steps)."""
    return _mpc.run_mpc(NAME, NOTEBOOK, PREDICTION, TITLE, params, out_dir)


__all__ = ["NAME", "controller", "reference", "run", "simulate", "validate", "write"]
