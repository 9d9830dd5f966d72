"""The pipeline as a user runs it: `dvc repro` in the checkout (the report PDF, recordings,
results), the notebooks through papermill with small parameters, bad parameters, and the
reproducibility of the results files."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import papermill as pm
import pytest
import rerun as rr
import yaml

from icmpc import sections

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
ENV = {
    **os.environ,
    "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
    "DVC_NO_ANALYTICS": "1",
}
NOTEBOOKS = {
    "nominal_ic": "01_nominal_ic",
    "robust_ic": "02_robust_ic",
    "improved_ic": "03_improved_ic",
    "mpc1": "04_mpc1",
    "mpc2": "05_mpc2",
    "comparison": "06_comparison",
    "ic_tracking": "07_ic_tracking",
}
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())


@pytest.fixture(scope="module")
def built(pipeline: Path) -> Path:
    """The pipeline's outputs, as `make report` leaves them: the checkout when it is up to
    date, else a copy built with a cheaper comparison sweep (tests/conftest.py)."""
    return pipeline


def _entities(path: Path) -> dict[str, int]:
    """Entity path -> number of rows on the timelines (static rows, e.g. a series' name and
    colour, not counted; a static-only entity maps to 1), from the recording read back
    (rerun-sdk 0.41)."""
    summary = rr.chunk.RrdReader(str(path)).store().summary()
    out: dict[str, int] = {}
    static: set[str] = set()
    for line in summary.splitlines():
        parts = line.split()
        if parts and parts[0].startswith("/"):  # one line per chunk: add them up
            if "static=True" in line:
                static.add(parts[0])
                continue
            out[parts[0]] = out.get(parts[0], 0) + int(parts[1].split("=")[1])
    for p in static - set(out):
        out[p] = 1
    return out


def test_report_pdf_has_sections_errata_and_comparison(built):
    pdf = built / "report" / "report.pdf"
    text = subprocess.run(
        ["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True
    ).stdout
    for title in (
        "Nominal interpolation control",
        "Robust interpolation control",
        "Improved interpolation control",
        "MPC1",
        "MPC2",
        "Errata and interpretation",
        "Beyond the report: interpolation control that tracks",
        "Comparison: IC against MPC on the same task",
        "median time per step",
        "tracking cost (same weights)",
        "A fair study",
        "IC is safer.",
        "MPC1 is better than MPC2.",
        "worst margin",
    ):
        assert title in text, title
    assert "??" not in text  # no unresolved reference
    # generated parameter tables (one per section), the conclusion, referenced tables
    for key in ("sampling time", "reference_params", "horizon", "pose0", "q_lateral", "seed"):
        assert key in text, key
    assert text.count("simulated steps") >= 6  # the steps row of each parameter table
    assert "Conclusion" in text and "Table 7" in text and "benchmark machine" in text
    assert "0 (active)" in text
    assert not re.search(r"−\d\.\d+ ?× ?10−1[0-9]", text)  # no -7.7e-14 "violations"
    # numbers in the text come from the results: the nominal C_N facet count appears
    m = json.loads((built / "results" / "nominal_ic" / "metrics.json").read_text())
    assert f"has {m['facets_cn']} facets" in text


@pytest.mark.parametrize("section", ["nominal_ic", "robust_ic", "improved_ic", "mpc1", "mpc2"])
def test_recordings_read_back(built, section):
    path = built / "recordings" / f"{section}.rrd"
    res = subprocess.run(
        [str(BIN / "rerun"), "rrd", "verify", str(path)], capture_output=True, text=True, env=ENV
    )
    assert res.returncode == 0, res.stderr
    ents = _entities(path)
    assert b"blueprint" in path.read_bytes()  # the layout is saved in the file
    steps = PARAMS[section]["steps"]
    assert ents["/series/error/e1"] == steps + 1
    inputs = ("u",) if section in ("nominal_ic", "robust_ic") else ("v", "omega")
    for key in inputs:  # named after the inputs (u = omega, or v and omega), not u1/u2
        assert ents[f"/series/input/{key}"] == steps
    assert "/series/input/u1" not in ents
    assert ents["/series/input/omega_bounds" if len(inputs) == 2 else "/series/input/u_bounds"] == 2
    assert ents["/series/solve_time_us"] == steps
    assert ents["/phase/path"] == steps + 1
    # y-up 2-D spaces (a flip transform), axes with tick labels and names
    assert ents["/phase"] == 1 and ents["/phase/axes/names"] == 1
    if section.endswith("_ic"):
        assert ents["/phase/sets/Omega"] == 1 and ents["/phase/sets/C_N"] == 1
        assert ents["/phase/set_labels/Omega"] == 1 and ents["/phase/set_labels/C_N"] == 1
        assert ents["/series/c"] == steps
    if section == "robust_ic":
        assert ents["/series/speed"] == steps  # the random speed v(k)
    if section in ("mpc1", "mpc2"):
        # no state or terminal sets in this MPC: the shared box X (labelled so) and U
        assert ents["/phase/sets/X"] == 1 and ents["/input_plane/sets/U"] == 1
        assert ents["/input_plane/u"] == steps
    if section in ("improved_ic", "mpc1", "mpc2"):
        assert ents["/world/robot"] == steps + 1 and ents["/world/reference"] == 1
        assert ents["/world"] == 1


def test_comparison_recording(built):
    path = built / "recordings" / "comparison.rrd"
    ents = _entities(path)
    steps = PARAMS["comparison"]["steps"]
    for who in ("ic", "mpc"):
        assert ents[f"/world/{who}/robot"] == steps + 1
        assert ents[f"/phase/{who}/path"] == steps + 1
        assert ents[f"/series/omega/{who}"] == steps
    assert ents["/phase/sets/C_N"] == 1
    # the fair study: one recording per task, every controller from the common start
    for task, ctrls in (("line", 3), ("circle", 3), ("figure_eight", 3), ("seed", 2)):
        p = built / "recordings" / "comparison" / f"{task}.rrd"
        res = subprocess.run(
            [str(BIN / "rerun"), "rrd", "verify", str(p)], capture_output=True, text=True, env=ENV
        )
        assert res.returncode == 0, res.stderr
        ents = _entities(p)
        for who in ("ic", "mpc1", "mpc2")[:ctrls]:
            assert ents[f"/world/{who}/robot"] == steps + 1, (task, who)
            assert ents[f"/series/omega/{who}"] == steps, (task, who)
        assert ents["/phase/sets/C_N"] == 1


def test_recording_is_named_and_carries_parameters(built):
    """The viewer shows the recording's name (not "unknown") and its parameters."""
    summary = rr.chunk.RrdReader(str(built / "recordings" / "mpc2.rrd")).store().summary()
    lines = {ln.split()[0]: ln for ln in summary.splitlines() if ln.startswith("/__properties")}
    assert "RecordingInfo:name" in lines["/__properties"]
    assert "'horizon'" in lines["/__properties/params"]


def test_results_are_byte_identical_on_rerun(built, tmp_path):
    for section in ("nominal_ic", "mpc2"):
        sections.run(section, ROOT / "params.yaml", tmp_path)
        for f in ("trajectory.csv", "metrics.json", "sets.json"):
            a = (built / "results" / section / f).read_bytes()
            b = (tmp_path / "results" / section / f).read_bytes()
            assert a == b, f"{section}/{f} differs between runs"


def test_results_files_schema(built):
    m = json.loads((built / "results" / "nominal_ic" / "metrics.json").read_text())
    for k in (
        "tracking_cost",
        "max_error",
        "final_error",
        "state_margin",
        "input_margin",
        "steps",
        "area_omega",
        "area_cn",
        "step_c_zero",
    ):
        assert k in m
    s = json.loads((built / "results" / "robust_ic" / "sets.json").read_text())
    assert len(s["A"]) == 2 and set(s["sets"]["C_N"]) == {"F", "g", "vertices"}
    header = (built / "results" / "mpc2" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["step", "t"] and {
        "x",
        "y",
        "theta",
        "x_ref",
        "y_ref",
        "theta_ref",
        "e3",
        "u2",
    } <= set(header)
    t = json.loads((built / "results" / "mpc1" / "timing.json").read_text())
    assert {"median_us", "p90_us", "max_us", "per_step_us"} <= set(t)


def test_notebooks_are_stripped_and_parameters_match_params_yaml():
    for section, name in NOTEBOOKS.items():
        nb = nbformat.read(ROOT / "notebooks" / f"{name}.ipynb", as_version=4)
        code = [c for c in nb.cells if c.cell_type == "code"]
        for c in code:
            assert c.outputs == [] and c.execution_count is None, f"{name}: outputs not stripped"
        pcells = [c for c in code if "parameters" in c.metadata.get("tags", [])]
        assert len(pcells) == 1, name
        names = {
            line.split("=")[0].strip() for line in pcells[0].source.splitlines() if "=" in line
        }
        keys = set(PARAMS["shared"]) | set(PARAMS[section])
        assert names - {"params_file", "out_dir"} == keys, name
        assert "icmpc.sections" in "".join(c.source for c in code)


SMALL = {
    "nominal_ic": {"steps": 12},
    "robust_ic": {"steps": 12},
    "improved_ic": {"steps": 12},
    "mpc1": {"steps": 12, "horizon": 8},
    "mpc2": {"steps": 12, "horizon": 8},
    "comparison": {
        "steps": 12,
        "grid": 2,
        "N": 3,
        "directions": 30,
        "workers": 1,
        "volume_starts": 10,
        "pairs": {"starts": 4},
        "batch_starts": 2000,
        "timing_states": 5,
        "tube_volume_lps": 8,
    },
    "ic_tracking": {"steps": 12, "N": 3, "directions": 30},
}


@pytest.mark.parametrize("section", list(NOTEBOOKS))
def test_notebook_runs_with_small_parameters(section, tmp_path):
    name = NOTEBOOKS[section]
    pm.execute_notebook(
        str(ROOT / "notebooks" / f"{name}.ipynb"),
        str(tmp_path / f"{name}.ipynb"),
        parameters={**SMALL[section], "out_dir": str(tmp_path)},
        cwd=str(ROOT),
        progress_bar=False,
        kernel_name="python3",
    )
    m = json.loads((tmp_path / "results" / section / "metrics.json").read_text())
    if section == "comparison":
        assert m["grid"] == 2 and "tracking_cost" in m["original"]["ic"]
        for case in ("line", "circle", "figure_eight", "seed"):
            assert m["study"][case]["ic"]["grid"]["starts"] == (4 if case == "seed" else 8)
            assert m["study"][case]["ic"]["single"]["steps_run"] == 12
    elif section == "ic_tracking":
        for ref in ("line", "circle", "figure_eight"):
            assert m[ref]["steps"] == 12 and m[ref]["c_nonincreasing"] is True
            rrd = tmp_path / "recordings" / "ic_tracking" / f"{ref}.rrd"
            assert _entities(rrd)["/series/error/e1"] == 13
    else:
        assert m["steps"] == 12
        assert _entities(tmp_path / "recordings" / f"{section}.rrd")["/series/error/e1"] == 13


@pytest.mark.parametrize(
    ("name", "params", "message"),
    [
        ("04_mpc1", {"horizon": -3}, "ParameterError: horizon must be a positive integer, got -3"),
        ("01_nominal_ic", {"x0": [9.0, 0.0]}, "ParameterError: x0 = [9.0, 0.0] is outside X"),
        ("05_mpc2", {"R": [0.1, -1.0]}, "ParameterError: R must be positive definite"),
    ],
)
def test_bad_parameters_fail_with_one_line(name, params, message, tmp_path):
    out = tmp_path / "out.ipynb"
    with pytest.raises(pm.PapermillExecutionError):
        pm.execute_notebook(
            str(ROOT / "notebooks" / f"{name}.ipynb"),
            str(out),
            parameters={**params, "out_dir": str(tmp_path)},
            cwd=str(ROOT),
            progress_bar=False,
            kernel_name="python3",
        )
    nb = nbformat.read(out, as_version=4)
    texts = [
        "\n".join(o.get("traceback", [])) if o.output_type == "error" else o.get("text", "")
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
    ]
    joined = "".join(texts)
    assert message in joined
    assert "Traceback" not in joined and "numpy" not in joined
    assert len([t for t in texts if t.strip()]) == 1  # the one line, once
