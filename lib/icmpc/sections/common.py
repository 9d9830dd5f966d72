"""What every report section shares: parameters from ``params.yaml``, validation with
one-line errors, and the result files (``results/<section>/...``)."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_path, atomic_write_text
from ..metrics import round_floats
from ..params import SCHEMAS, ParameterError, merged, read_params_file, schema, validate
from ..polytope import Polytope
from ..simulate import Trajectory

__all__ = [
    "ParameterError",
    "SectionResult",
    "atomic_path",
    "load_params",
    "set_record",
    "write_json",
    "write_trajectory_csv",
]

SECTIONS = tuple(SCHEMAS)


@dataclass(frozen=True)
class SectionResult:
    """What a section run produced: its trajectory, sets, metrics and the files written."""

    name: str
    params: dict[str, Any]
    trajectory: Trajectory | None
    sets: dict[str, Polytope]
    metrics: dict[str, Any]
    files: list[Path] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


def load_params(
    section: str,
    params_file: str | Path = "params.yaml",
    overrides: Mapping[str, Any] | None = None,
    none_keeps: bool = True,
) -> dict[str, Any]:
    """The section's parameters: ``shared`` merged with the section's keys from
    ``params_file``, then the ``overrides`` (e.g. a notebook's parameters cell, where None
    keeps the value in the file; with ``none_keeps=False`` None is a value, and an error),
    checked against the section's schema (:mod:`icmpc.params`)."""
    cls = schema(section)
    raw = merged(section, read_params_file(params_file), str(params_file))
    for k, v in (overrides or {}).items():
        if v is None and none_keeps:
            continue
        if k not in cls.model_fields:
            raise ParameterError(
                f"unknown parameter {k!r} for section {section!r}; known: {sorted(cls.model_fields)}"
            )
        raw[k] = v
    validate(section, raw)
    return raw


# ------------------------------------------------------------------ result files
def _fmt(v: Any) -> str:
    if isinstance(v, int | np.integer):
        return str(int(v))
    return f"{float(v):.10g}"


def pad_last(a: np.ndarray) -> np.ndarray:
    """Per-step values (inputs, c) padded to the K + 1 state rows by repeating the last one
    (the final state has no input of its own), so that no NaN is written."""
    return np.append(a, a[-1:], axis=0)


def write_trajectory_csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    """One row per step; floats with 10 significant digits (byte-identical reruns)."""
    names = list(columns)
    n = len(next(iter(columns.values())))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for k in range(n):
        w.writerow([_fmt(columns[c][k]) for c in names])
    return atomic_write_text(path, buf.getvalue())


def write_json(path: Path, obj: Any, rounded: bool = True) -> Path:
    data = round_floats(obj) if rounded else obj
    return atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


def set_record(P: Polytope) -> dict[str, Any]:
    """A polytope as ``{"F", "g", "vertices"}`` (minimal form; 2-D vertices counter-clockwise)."""
    M = P.minimal()
    return {"F": M.F.tolist(), "g": M.g.tolist(), "vertices": M.vertices.tolist()}


def section_paths(out_dir: str | Path, name: str) -> tuple[Path, Path, Path]:
    root = Path(out_dir)
    return root / "results" / name, root / "figures" / name, root / "recordings" / f"{name}.rrd"
