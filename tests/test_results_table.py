"""The report's cross-method results table and the tracking IC's table (issue 17, item 4).

Each cell is read back as a number (independently of :func:`icmpc.report.fmt`) and compared
with the section's ``metrics.json``: on small synthetic metrics, and on the built pipeline's
``results/`` (this checkout when it is up to date, else the tests' small build of it, so a
clean clone checks them too). Every metric is in a row (no
"other results" group for the real files), a dash marks a row that does not apply, "n.r." one
that applies but is not recorded, and a design quantity of the improved IC spans both of its
variants' columns.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from icmpc import report

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = ("nominal_ic", "robust_ic", "improved_ic", "mpc1", "mpc2")
COLUMNS = ("nominal_ic", "robust_ic", "lifted", "minkowski", "mpc1", "mpc2")


def _value(cell: str) -> Any:
    """A cell read back: ``yes``/``no``, a dash or ``n.r.`` as is, a number as (value, half
    a unit of its last printed digit) (``0 (active)`` is (0, 0); ``a\\times 10^{b}`` is
    a * 10**b), a list ``[a,\\ b]`` as a list of those."""
    cell = cell.strip()
    if cell in ("yes", "no"):
        return cell == "yes"
    if cell in (report.NOT_APPLICABLE, report.NOT_RECORDED):
        return cell
    assert cell.startswith("$") and cell.endswith("$"), cell
    body = cell[1:-1]
    if r"\text{(active)}" in body:
        return (0.0, 0.0)
    if body.startswith("["):
        return [_value(f"${x}$") for x in body[1:-1].split(r",\ ")]
    m = re.fullmatch(r"(-?[0-9.]+)(?:\\times 10\^\{(-?\d+)\})?", body)
    assert m, cell
    mant, exp = m.group(1), int(m.group(2) or 0)
    digits = len(mant.split(".")[1]) if "." in mant else 0
    return (float(mant) * 10.0**exp, 0.5 * 10.0 ** (exp - digits))


def _cells(row: str) -> list[str]:
    """The cells of a table row, a ``\\multicolumn{n}`` cell repeated n times."""
    out = []
    for cell in row.removesuffix(r"\\").strip().split(" & "):
        m = re.fullmatch(r"\\multicolumn\{(\d+)\}\{c\}\{(.*)\}", cell.strip())
        out.extend([m.group(2)] * int(m.group(1)) if m else [cell])
    return out


def _rows(tex: str) -> dict[str, list[str]]:
    """label -> cells, for the body rows of a generated table (group titles left out)."""
    body = tex.split(r"\midrule", 1)[1]
    out = {}
    for line in body.splitlines():
        if line.endswith(r"\\") and " & " in line:
            label, *cells = _cells(line)
            out[label] = cells
    return out


def _close(cell: Any, want: Any, key: str) -> bool:
    """The cell shows the metric to its printed digits (a margin within the solvers'
    tolerance as 0)."""
    if isinstance(want, bool):
        return cell is want
    if isinstance(want, list):
        return len(cell) == len(want) and all(
            _close(c, w, key) for c, w in zip(cell, want, strict=True)
        )
    got, half_unit = cell
    if "margin" in key and abs(want) < report.MARGIN_TOL:
        return got == 0.0
    return abs(got - want) <= half_unit * (1 + 1e-9) + 1e-15


def _metric(metrics: dict[str, dict[str, Any]], col: str, row: report.ResultRow, variant: str):
    sec = "improved_ic" if col in report.IMPROVED_VARIANTS else col
    return metrics[sec].get(report._variant_key(col, row, variant))


def _check_results_table(metrics: dict[str, dict[str, Any]], variant: str) -> str:
    tex = report.results_table(metrics, variant, {"mpc1": "circle", "mpc2": "figure eight"})
    rows = _rows(tex)
    specs = [r for _, group in report.RESULT_GROUPS for r in group]
    assert len(rows) >= len(specs)
    for r in specs:
        cells = rows[r.label]
        assert len(cells) == len(COLUMNS), r.label
        for col, cell in zip(COLUMNS, cells, strict=True):
            got = _value(cell)
            want = _metric(metrics, col, r, variant)
            if col not in r.columns:
                assert got == report.NOT_APPLICABLE, (r.label, col)
            elif want is None:
                assert got == report.NOT_RECORDED, (r.label, col)
            else:
                assert _close(got, want, r.key), (r.label, col, cell, want)
    return tex


def _synthetic() -> dict[str, dict[str, Any]]:
    ic = {
        "steps": 150,
        "tracking_cost": 1094.22074,
        "max_error": 6.52993109,
        "settling_time": 9.6,
        "final_error": 1.86261294e-05,
        "state_margin": 0.0,
        "input_margin": -7.7e-14,
        "area_omega": 10.3330026,
        "area_cn": 58.6322222,
        "facets_omega": 28,
        "facets_cn": 92,
        "c_initial": 0.890117997,
        "step_c_zero": 56,
        "c_nonincreasing": True,
    }
    mpc = {
        "final_error": 1.16e-11,
        "final_heading_error": 5.09e-4,
        "frozen_steps": 0,
        "input_margin": 0.1599,
        "max_error": 0.5,
        "mean_cost_per_step": 0.0565,
        "settling_time": 6.3,
        "steps": 400,
        "tracking_cost": 3.0989699,
    }
    improved = {
        **{k: v for k, v in ic.items() if not k.startswith("facets")},
        "area_cn": 23.8121278,
        "c_initial": 0.711722446,
        "final_heading_error": 1.84e-5,
        "lifted_variables": 13,
        "lifted_constraints": 88,
        "minkowski_tracking_cost": 433.6,
        "minkowski_final_error": 2e-5,
        "minkowski_input_margin": 0.0,
        "minkowski_c_initial": 0.6213,
        "minkowski_step_c_zero": 8,
    }
    nominal = {
        **ic,
        "explicit_regions": 116,
        "explicit_json_bytes": 125470,
        "explicit_header_bytes": 39149,
        "gauge_x0_cmax": 1.0,
        "gauge_x0_cmax_dt1": 1.07272727,
        "dt_limit_x0": 0.459,
    }
    return {
        "nominal_ic": nominal,
        "robust_ic": dict(ic),
        "improved_ic": improved,
        "mpc1": mpc,
        "mpc2": dict(mpc),
    }


def test_results_table_cells_are_the_metrics_dashes_and_not_recorded():
    m = _synthetic()
    tex = _check_results_table(m, "lifted")
    assert "other results" not in tex
    rows = _rows(tex)
    # the design's sets across both variants, the variants' own numbers apart
    assert r"\multicolumn{2}{c}{$23.81$}" in tex and "$58.63$ & $58.63$ &" in tex
    assert rows["initial $c$"][2:4] == ["$0.7117$", "$0.6213$"]
    # a quantity the other variant does not record, and one that does not apply
    heading = next(k for k in rows if k.startswith("final heading error"))
    assert rows[heading] == ["n.r.", "n.r.", "$1.84\\times 10^{-5}$", "n.r.", *rows[heading][4:]]
    assert rows["mean MPC cost $V$ per step"][:4] == ["--"] * 4
    # the rows in groups, in the order of the issue: sets, closed loop, constraints, methods
    titles = re.findall(r"\\emph\{([^}]*(?:\}[^}]*)*?)\}\} \\\\", tex)
    order = [t.split(",")[0].split(" (")[0] for t in titles]
    assert order == [
        "the sets",
        "the closed loop",
        "the constraints",
        "interpolation control",
        "model predictive control",
    ]
    # an error and a cost row each measure one thing: no row mixes the IC's and the MPC's
    for r in (r for _, g in report.RESULT_GROUPS for r in g):
        if r.key in ("final_error", "max_error", "settling_time", "tracking_cost"):
            assert set(r.columns) <= set(COLUMNS[:4]) or set(r.columns) <= set(COLUMNS[4:])


def test_results_table_with_the_minkowski_variant_recorded():
    m = _synthetic()
    imp = m["improved_ic"]
    # the same runs, recorded the other way round: lifted_* prefixed, minkowski bare
    swapped = {k: v for k, v in imp.items() if not k.startswith("minkowski_")}
    for k in ("tracking_cost", "final_error", "input_margin", "c_initial", "step_c_zero"):
        swapped[f"lifted_{k}"] = imp[k]
        swapped[k] = imp[f"minkowski_{k}"]
    m["improved_ic"] = swapped
    tex = _check_results_table(m, "minkowski")
    assert _rows(tex)["initial $c$"][2:4] == ["$0.7117$", "$0.6213$"]
    with pytest.raises(report.IcmpcError, match="variant"):
        report.results_table(m, "explicit")


def test_a_metric_without_a_row_is_listed_not_lost():
    m = _synthetic()
    m["mpc2"]["new_quantity"] = 2.5
    tex = report.results_table(m)
    assert "other results" in tex
    row = next(line for line in tex.splitlines() if line.startswith("new quantity &"))
    assert _cells(row)[1:] == ["--"] * 5 + ["$2.5$"]


def _real(root: Path, name: str) -> dict[str, Any]:
    """A section's metrics from the built pipeline (this checkout when it is up to date, else
    the tests' small build of it: the ``pipeline`` fixture, so a clean clone checks too)."""
    return json.loads((root / "results" / name / "metrics.json").read_text())


def test_results_table_of_the_pipeline_matches_its_metrics(pipeline):
    metrics = {s: _real(pipeline, s) for s in SECTIONS}
    params = report.section_params(pipeline)
    tex = _check_results_table(metrics, params["improved_ic"]["variant"])
    assert "other results" not in tex, "a metric of Sections 2-6 has no row in the table"


def test_tracking_table_of_the_pipeline_matches_its_metrics(pipeline):
    m = _real(pipeline, "ic_tracking")
    tex = report.tracking_table(m)
    assert "other results" not in tex, "a metric of the tracking IC has no row in the table"
    rows = _rows(tex)
    for r in (r for _, g in report.TRACKING_GROUPS for r in g):
        for ref, cell in zip(report.TRACKING_REFS, rows[r.label], strict=True):
            assert _close(_value(cell), m[ref][r.key], r.key), (r.label, ref, cell)
    for i in range(3):
        label = next(k for k in rows if k.startswith(rf"remainder bound $\bar w_{i + 1}$"))
        for ref, cell in zip(report.TRACKING_REFS, rows[label], strict=True):
            assert _close(_value(cell), m[ref]["w_max"][i], "w_max")


def test_a_task_that_leaves_a_controller_out_says_so_in_its_caption():
    assert report.left_out({"skipped": {}}) == "" and report.left_out({}) == ""
    one = report.left_out({"skipped": {"tube": "its QP has 24172 rows"}})
    assert one.startswith("; the tube MPC is left out") and "dagger" not in one
    two = report.left_out({"skipped": {"tube": "r", "mpc2": "r"}})
    assert "the tube MPC and the MPC2 are left out" in two
