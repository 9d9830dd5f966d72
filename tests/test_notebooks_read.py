"""The section notebooks read as their sections (issue 17, items 9-11), checked on the stored
notebooks without executing them (test_pipeline.py executes them).

Each notebook of sections 01-07: markdown introduces every step; the steps are the
section's own public functions, called in the order its ``run`` calls them; no code cell holds
algorithm code (a function, a loop, a comprehension); every code cell calls into ``icmpc`` or
prints; the parameters cell lists exactly the section's schema keys and passes each to
``notebook.start``; no cell holds an absolute path; figures have captions; the stored kernelspec
is the kernel ``make setup`` installs."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import nbformat
import pytest

from icmpc import params
from icmpc.sections import _mpc, get

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = {
    "nominal_ic": "01_nominal_ic",
    "robust_ic": "02_robust_ic",
    "improved_ic": "03_improved_ic",
    "mpc1": "04_mpc1",
    "mpc2": "05_mpc2",
    "comparison": "06_comparison",
    "ic_tracking": "07_ic_tracking",
}
#: the steps a notebook calls, one per cell, in the order of the section's run
STEPS = {
    "nominal_ic": ["design", "controller", "simulate", "write"],
    "robust_ic": ["design", "controller", "simulate", "write"],
    "improved_ic": ["design", "controllers", "simulate", "write"],
    "mpc1": ["reference", "controller", "simulate", "write"],
    "mpc2": ["reference", "controller", "simulate", "write"],
    "comparison": [
        "tasks",
        "start_loops",
        "feasible_sets",
        "single_runs",
        "original",
        "study",
        "write",
    ],
    "ic_tracking": ["design", "simulate", "write"],
}
ALGORITHM_NODES = (
    ast.FunctionDef,
    ast.AsyncFunctionDef,
    ast.Lambda,
    ast.ClassDef,
    ast.For,
    ast.While,
    ast.ListComp,
    ast.SetComp,
    ast.DictComp,
    ast.GeneratorExp,
)
ABSOLUTE = re.compile(r"(?<![\w.:/])(/(?:work|home|root|tmp|usr|opt|mnt|Users|var)/|[A-Z]:\\)")


def _nb(section: str) -> nbformat.NotebookNode:
    return nbformat.read(ROOT / "notebooks" / f"{NOTEBOOKS[section]}.ipynb", as_version=4)


def _is_params(cell: nbformat.NotebookNode) -> bool:
    return "parameters" in cell.metadata.get("tags", [])


def _calls(tree: ast.AST) -> list[tuple[str, str]]:
    """(root name, attribute) of every call, ``notebook.start(...)`` -> ("notebook", "start");
    a bare ``print(...)`` -> ("print", "")."""
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        if isinstance(f, ast.Name):
            out.append((f.id, ""))
        elif isinstance(f, ast.Attribute):
            base = f.value
            while isinstance(base, ast.Attribute | ast.Call | ast.Subscript):
                base = base.func if isinstance(base, ast.Call) else base.value
            if isinstance(base, ast.Name):
                out.append((base.id, f.attr))
    return out


def _icmpc_names(nb: nbformat.NotebookNode) -> set[str]:
    """The names the notebook imports from icmpc."""
    names: set[str] = set()
    for c in nb.cells:
        if c.cell_type != "code":
            continue
        for node in ast.walk(ast.parse(c.source)):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("icmpc"):
                names |= {a.asname or a.name for a in node.names}
    return names


def _step_cells(section: str, nb: nbformat.NotebookNode) -> list[tuple[int, str]]:
    """(cell index, step name) of each call of one of the section's steps, in cell order."""
    out = []
    for i, c in enumerate(nb.cells):
        if c.cell_type != "code":
            continue
        # one cell may hold at most one step: the steps are ordered cell by cell
        steps = [a for r, a in _calls(ast.parse(c.source)) if r == section and a in STEPS[section]]
        assert len(steps) <= 1, f"{section}: cell {i} runs several steps: {steps}"
        out += [(i, s) for s in steps]
    return out


@pytest.mark.parametrize("section", list(NOTEBOOKS))
def test_steps_are_the_ones_run_calls(section):
    # independent of the notebook: the calls in the source of the section's run, in order
    module = get(section)
    fn = _mpc.run_mpc if section in ("mpc1", "mpc2") else module.run
    tree = ast.parse(inspect.getsource(fn).lstrip())
    called = [
        n.func.id
        for n in sorted(
            (n for n in ast.walk(tree) if isinstance(n, ast.Call)),
            key=lambda n: (n.lineno, n.col_offset),  # source order (a step may be in a try)
        )
        if isinstance(n.func, ast.Name) and n.func.id in STEPS[section]
    ]
    assert called == STEPS[section], f"{section}: run calls {called}"
    for step in STEPS[section]:
        assert callable(getattr(module, step)), f"{section}.{step} is not public"
        assert getattr(module, step).__doc__, f"{section}.{step} has no docstring"
    nb = _nb(section)
    assert [s for _, s in _step_cells(section, nb)] == STEPS[section]


@pytest.mark.parametrize("section", list(NOTEBOOKS))
def test_markdown_introduces_each_step(section):
    nb = _nb(section)
    kinds = [c.cell_type for c in nb.cells]
    assert kinds[0] == "markdown" and nb.cells[0].source.startswith("# ")
    for i, step in _step_cells(section, nb):
        assert kinds[i - 1] == "markdown", f"{section}: no narrative before the {step} step"
        assert len(nb.cells[i - 1].source.split()) >= 8, f"{section}: {step}'s text is a stub"
    # the narrative states the equations it implements (display or inline math)
    md = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    assert md.count("$") >= 10, section
    assert "$$" in md, f"{section}: no displayed equation"
    assert sum(k == "markdown" for k in kinds) >= len(STEPS[section]) + 3


@pytest.mark.parametrize("section", list(NOTEBOOKS))
def test_code_cells_hold_no_algorithm_and_call_icmpc(section):
    nb = _nb(section)
    lib = _icmpc_names(nb)
    assert {"notebook", section} <= lib, f"{section}: imports {sorted(lib)}"
    for i, c in enumerate(nb.cells):
        if c.cell_type != "code" or _is_params(c):
            continue
        tree = ast.parse(c.source)
        bad = [type(n).__name__ for n in ast.walk(tree) if isinstance(n, ALGORITHM_NODES)]
        assert not bad, f"{section}: cell {i} holds {bad}:\n{c.source}"
        roots = {r for r, _ in _calls(tree)}
        assert roots & (lib | {"print"}), f"{section}: cell {i} calls nothing of icmpc"


@pytest.mark.parametrize("section", list(NOTEBOOKS))
def test_parameters_cell_is_the_schema(section):
    nb = _nb(section)
    pcells = [c for c in nb.cells if c.cell_type == "code" and _is_params(c)]
    assert len(pcells) == 1
    tree = ast.parse(pcells[0].source)
    names = [t.id for n in tree.body if isinstance(n, ast.Assign) for t in n.targets]  # type: ignore[attr-defined]
    keys = set(params.schema(section).model_fields)
    assert set(names) - {"params_file", "out_dir"} == keys
    assert len(names) == len(set(names))
    for n in tree.body:  # None keeps params.yaml's value; the defaults are not absolute paths
        assert isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant)
        assert n.value.value in (None, "params.yaml"), ast.unparse(n)
    # the parameters reach the section: notebook.start gets every key by name, once
    starts = [
        n
        for c in nb.cells
        if c.cell_type == "code"
        for n in ast.walk(ast.parse(c.source))
        if isinstance(n, ast.Call)
        and isinstance(n.func, ast.Attribute)
        and n.func.attr == "start"
        and isinstance(n.func.value, ast.Name)
        and n.func.value.id == "notebook"
    ]
    assert len(starts) == 1
    call = starts[0]
    assert isinstance(call.args[0], ast.Constant) and call.args[0].value == section
    assert [ast.unparse(a) for a in call.args[1:]] == ["params_file", "out_dir"]
    kw = {k.arg: ast.unparse(k.value) for k in call.keywords}
    assert kw == {k: k for k in keys}


@pytest.mark.parametrize("section", list(NOTEBOOKS))
def test_no_absolute_path_and_figures_have_captions(section):
    nb = _nb(section)
    for i, c in enumerate(nb.cells):
        assert not ABSOLUTE.search(c.source), f"{section}: cell {i} has an absolute path"
        if c.cell_type != "code":
            continue
        for n in ast.walk(ast.parse(c.source)):
            if isinstance(n, ast.Constant) and isinstance(n.value, str):
                assert not n.value.startswith("/"), f"{section}: cell {i}: {n.value!r}"
            if (
                isinstance(n, ast.Call)
                and isinstance(n.func, ast.Attribute)
                and n.func.attr in ("figure", "plot")
                and isinstance(n.func.value, ast.Name)
                and n.func.value.id == "notebook"
            ):
                caption = n.args[-1]
                text = caption.value if isinstance(caption, ast.Constant) else ast.unparse(caption)
                assert isinstance(text, str) and len(text.split()) >= 5, (section, i)


@pytest.mark.parametrize("section", list(NOTEBOOKS))
def test_metrics_table_after_the_figures_and_outputs_printed(section):
    nb = _nb(section)
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    where = {
        what: [i for i, s in enumerate(code) if f"notebook.{what}(" in s]
        for what in ("figure", "table", "outputs")
    }
    assert where["figure"] and len(where["table"]) == 1 and len(where["outputs"]) == 1
    assert where["table"][0] > max(where["figure"]), f"{section}: the table is before a figure"
    assert where["outputs"][0] < min(where["figure"])
    assert "notebook.show(" not in "".join(code), f"{section}: the flat table is back"
    # the table's rows are metrics the section writes (their keys are in the section code)
    src = "".join(p.read_text() for p in (ROOT / "lib/icmpc/sections").glob("*.py"))
    call = next(
        n
        for n in ast.walk(ast.parse(code[where["table"][0]]))
        if isinstance(n, ast.Call) and getattr(n.func, "attr", "") == "table"
    )
    rows = call.args[1]
    assert isinstance(rows, ast.Dict) and 4 <= len(rows.keys) <= 15
    for k in rows.keys:
        assert isinstance(k, ast.Constant) and f'"{k.value}"' in src, (section, k)


def _setup_kernel() -> dict[str, str]:
    """The kernel `make setup` installs, read from the Makefile."""
    text = (ROOT / "Makefile").read_text()
    m = re.search(r'ipykernel install --sys-prefix --name (\S+) --display-name "([^"]+)"', text)
    assert m, "the Makefile's setup target no longer installs a named kernel"
    return {"name": m.group(1), "display_name": m.group(2), "language": "python"}


@pytest.mark.parametrize("section", list(NOTEBOOKS))
def test_kernelspec_is_the_installed_kernel(section):
    nb = _nb(section)
    assert dict(nb.metadata.kernelspec) == _setup_kernel()
    assert nb.metadata.language_info["name"] == "python"


def test_jupyter_lab_runs_as_root_from_the_readme():
    # item 11: the README's `jupyter lab` line works as root: the setup target allows it
    text = (ROOT / "Makefile").read_text()
    setup = text.split("$(STAMP): pyproject.toml", 1)[1].split("\n\n", 1)[0]
    assert "allow_root = True" in setup and "jupyter_server_config" in setup
