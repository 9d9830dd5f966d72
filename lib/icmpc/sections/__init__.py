"""One module per report section: ``run(params, out_dir) -> SectionResult``.

A notebook and the ``icmpc`` command are two faces of the same functions; parameters come from
``params.yaml`` (:func:`load_params`), results go to ``results/<section>/``, figures to
``figures/<section>/`` and the Rerun recording to ``recordings/<section>.rrd``.
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path
from types import ModuleType
from typing import Any

from .._io import output_lock
from .common import SECTIONS, ParameterError, SectionResult, load_params

__all__ = ["SECTIONS", "ParameterError", "SectionResult", "get", "load_params", "run"]


def get(name: str) -> ModuleType:
    """The section module by name."""
    if name not in SECTIONS:
        raise ParameterError(f"unknown section {name!r}; sections are {list(SECTIONS)}")
    try:
        return import_module(f"icmpc.sections.{name}")
    except ModuleNotFoundError as e:
        if e.name != f"icmpc.sections.{name}":
            raise
        raise ParameterError(
            f"section {name!r} has a parameter schema (icmpc.params) but no module "
            f"icmpc/sections/{name}.py"
        ) from e


def run(
    name: str, params_file: str | Path = "params.yaml", out_dir: str | Path = ".", **overrides: Any
) -> SectionResult:
    """Load the section's parameters (with overrides; None keeps the file's value), run it and
    write its files under ``out_dir`` (``results/<name>/``, ``figures/<name>/``,
    ``recordings/<name>.rrd``), holding the folder's lock for the section meanwhile."""
    params = load_params(name, params_file, overrides)
    module = get(name)
    with output_lock(out_dir, name):
        result: SectionResult = module.run(params, out_dir)
    return result
