"""Helpers for the notebooks: find the repository root, one-line errors, show results.

Notebooks orchestrate only: a ``parameters`` cell, :func:`run`, :func:`show`."""

from __future__ import annotations

import ast
from pathlib import Path
from typing import Any

from ..errors import IcmpcError
from . import run as run_section
from .common import ParameterError, SectionResult

__all__ = ["default_out", "injected_parameters", "root", "run", "setup", "show"]


def root(start: str | Path = ".") -> Path:
    """The repository root: the first folder upwards that holds ``params.yaml``."""
    here = Path(start).resolve()
    for d in (here, *here.parents):
        if (d / "params.yaml").is_file():
            return d
    raise IcmpcError(
        f"no params.yaml in {here} or above: run the notebook inside the icmpc repository"
    )


def setup() -> None:
    """Show icmpc's own errors as one line (``ParameterError: horizon must be ...``) instead
    of a traceback: the cell's error output is that line (so papermill's error ends with it);
    the cell still fails, so papermill and DVC stop."""
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover - not in IPython
        return
    ip = get_ipython()
    if ip is None:
        return

    def one_line(
        shell: Any, etype: type, value: BaseException, tb: Any, tb_offset: Any = None
    ) -> list[str]:
        stb = [f"{etype.__name__}: {value}"]
        show = getattr(shell, "_showtraceback", None)
        if show is not None:  # ipykernel: an error output with this line as the traceback
            show(etype, value, stb)
        else:  # pragma: no cover - plain IPython
            print(stb[0])
        return stb

    ip.set_custom_exc((IcmpcError,), one_line)


def injected_parameters() -> dict[str, Any]:
    """The names papermill injected (its ``# Parameters`` cell) with their values, read from
    the kernel's input history; empty outside a papermill run."""
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover
        return {}
    ip = get_ipython()
    if ip is None:
        return {}
    out: dict[str, Any] = {}
    for src in ip.user_ns.get("In", []):
        if not isinstance(src, str) or not src.lstrip().startswith("# Parameters"):
            continue
        try:
            tree = ast.parse(src)
        except SyntaxError:  # pragma: no cover - papermill writes valid Python
            continue
        for node in tree.body:
            if isinstance(node, ast.Assign):
                for t in node.targets:
                    if isinstance(t, ast.Name):
                        out[t.id] = ip.user_ns.get(t.id)
    return out


def default_out(section: str, base: Path) -> Path:
    """Where a one-off run writes: ``runs/<section>/`` under the repository root (ignored by
    git; the pipeline's own folders are written only when asked, with ``out_dir="."``)."""
    return base / "runs" / section


def run(
    section: str, params_file: str = "params.yaml", out_dir: str | None = None, **overrides: Any
) -> SectionResult:
    """Run ``section`` from the repository root with the notebook's overrides (None: keep
    the value in params.yaml). Parameters papermill injected that the section does not know
    are an error. ``out_dir`` None: ``runs/<section>/``; ``"."``: the repository root (the
    pipeline's results/, figures/, recordings/)."""
    from ..params import schema, yaml12_numbers

    known = set(schema(section).model_fields) | {"params_file", "out_dir"}
    unknown = sorted(set(injected_parameters()) - known)
    if unknown:
        raise ParameterError(
            f"unknown parameter {unknown[0]!r} for section {section!r}; "
            f"known: {sorted(known - {'params_file', 'out_dir'})}"
        )
    # papermill reads -y with YAML 1.1, where 1e-9 is a string: read numbers as YAML 1.2 does
    overrides = {k: yaml12_numbers(v) for k, v in overrides.items()}
    base = root()
    pf = Path(params_file)
    if out_dir is None:
        out = default_out(section, base)
    else:
        o = Path(out_dir)
        out = o if o.is_absolute() else base / o
    return run_section(section, pf if pf.is_absolute() else base / pf, out, **overrides)


def show(result: SectionResult) -> None:
    """The section's PNG figures and a metrics table, in the notebook."""
    from IPython.display import Image, Markdown, display

    rows = []

    def add(prefix: str, v: Any) -> None:  # nested metrics flattened to dotted names
        if isinstance(v, dict):
            for k2, v2 in v.items():
                add(f"{prefix}.{k2}" if prefix else str(k2), v2)
        else:
            rows.append(
                f"| {prefix} | {v:.6g} |" if isinstance(v, float) else f"| {prefix} | {v} |"
            )

    add("", result.metrics)
    display(Markdown("| metric | value |\n|---|---|\n" + "\n".join(rows)))
    for f in result.files:
        if f.suffix == ".png":
            display(Image(filename=str(f)))
