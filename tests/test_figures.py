"""Figures, recordings and report fragments, checked on small synthetic runs (fast).

- figure text is at least 8 pt *as printed*: font sizes read from the matplotlib objects,
  scaled by the width each figure is included at in report/sections/*.tex over the figure's
  width (the PDF's MediaBox, read back from the saved PDF);
- units on the error and input axes, input bounds drawn, the reference on top of the path,
  the vertex-control fan thinned, the robust speed panel;
- the recording helpers: y-up spaces, names with units (the legends: tests/test_rerun_views.py);
- the report's margin rounding and the conclusion's wording follow the numbers.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import matplotlib.text
import numpy as np
import pytest
import rerun as rr
from hypothesis import given
from hypothesis import strategies as st

from icmpc import figures, record, report
from icmpc.errors import DimensionError
from icmpc.metrics import settling_time
from icmpc.polytope import Polytope
from icmpc.simulate import Trajectory

ROOT = Path(__file__).resolve().parents[1]


def _ic_traj(steps: int = 30) -> Trajectory:
    t = np.arange(steps + 1) * 0.1
    e = np.column_stack([-4.0 * np.exp(-t), 2.0 * np.exp(-t) * np.cos(t)])
    return Trajectory(
        t=t,
        state=e,
        error=e,
        u=np.clip(-np.sin(t[:-1]), -1, 1)[:, None],
        solve_time=np.full(steps, 2e-5),
        status=("optimal",) * steps,
        c=np.maximum(0.0, 0.8 - 0.1 * np.arange(steps)),
    )


def _tracking_traj(steps: int = 30) -> Trajectory:
    t = np.arange(steps + 1) * 0.1
    ref = np.column_stack([np.cos(0.5 * t), np.sin(0.5 * t), 0.5 * t + np.pi / 2])
    pose = ref + np.exp(-t)[:, None] * np.array([0.3, -0.2, 0.1])
    err = pose - ref
    u = np.column_stack([0.5 + 0.1 * np.exp(-t[:-1]), 0.5 - 0.2 * np.exp(-t[:-1])])
    return Trajectory(
        t=t,
        state=pose,
        error=err,
        u=u,
        solve_time=np.full(steps, 1e-4),
        status=("optimal",) * steps,
        reference=ref,
    )


def _sets() -> dict[str, Polytope]:
    ang = np.linspace(0, 2 * np.pi, 92, endpoint=False)
    CN = np.column_stack([4.5 * np.cos(ang), 2.5 * np.sin(ang)])
    return {
        "X": Polytope.from_box([-5, -5], [5, 5]),
        "C_N": Polytope.from_vertices(CN),
        "Omega": Polytope.from_box([-1, -0.5], [1, 0.5]),
    }


def _make(name: str) -> object:
    ic, tr = _ic_traj(), _tracking_traj()
    if name == "states_input":
        return figures.states_and_input(ic, title="t", u_max=1.0, speed=np.full(ic.steps, 0.9))
    if name == "phase_plane":
        vc = SimpleNamespace(C_N=_sets()["C_N"])
        return figures.phase_plane(_sets(), ic, vc, title="t")  # type: ignore[arg-type]
    if name == "plane":
        return figures.tracking_plane(tr, title="t", others={"other": tr})
    if name == "errors_input":
        return figures.tracking_errors(tr, "t", np.array([0.0, -1.5]), np.array([2.0, 1.5]))
    if name == "variants":
        return figures.variants({"lifted": ic, "Minkowski": ic}, u_max=1.0)
    if name == "partition":
        tri = [np.array([[0, 0], [4, 0], [0, 2.0]]), np.array([[4, 0], [0, 2.0], [4, 2.0]])]
        return figures.partition(tri, _sets()["Omega"], _sets()["C_N"])
    if name.endswith("_plane"):  # the tracking IC's paths (line_plane, circle_plane, ...)
        return figures.tracking_plane(tr, title="t")
    if name.endswith("_errors"):  # the tracking IC (line_errors, circle_errors, ...)
        tic = Trajectory(**{**tr.__dict__, "c": np.maximum(0.0, 0.9 - 0.1 * np.arange(tr.steps))})
        return figures.tracking_ic(tic, (0.0, 2.0), (-0.25, 0.75), title="t")
    if name == "ic_vs_mpc":
        e = tr.error[:, 1:]
        return figures.comparison(tr, tr, e, e, u_max=1.0)
    if name.startswith("roa_"):  # the study's maps: 3 controllers x 2 slices, or 2 x 1 (seed)
        g = np.linspace(-1, 1, 9)
        P = np.array([(a, b) for a in g for b in g])
        outs = ["converged", "infeasible", "violated", "not_converged"] * 20 + ["converged"]
        slices = ["e1e2"] if name == "roa_seed" else ["e1e2", "e2e3"]
        ctrls = ["ic", "mpc1"] if name == "roa_seed" else ["ic", "mpc1", "mpc2"]
        maps = {c: {sl: (P, outs) for sl in slices} for c in ctrls}
        axes = {"e1e2": ("$e_1$ [m]", "$e_2$ [m]"), "e2e3": ("$e_2$ [m]", "$e_3$ [rad]")}
        cn = {sl: _sets()["Omega"] for sl in slices}
        return figures.roa_map(maps, cn, axes, {c: c.upper() for c in ctrls}, title="t")
    if name.startswith("runs_"):
        lo, hi = np.array([0.0, -1.5]), np.array([2.0, 1.5])
        return figures.study_runs(
            {"ic": tr, "mpc1": tr},
            {"ic": "IC", "mpc1": "MPC1"},
            (lo, hi),
            ("$v$", r"$\omega$"),
            title="t",
        )
    if name == "sets_3d":  # the tracking IC's sets in 3-D, three panels as in the report
        X = Polytope.from_box([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])
        C = Polytope.from_vertices(0.8 * np.vstack([np.eye(3), -np.eye(3)]))
        O = Polytope.from_box([-0.2, -0.3, -0.1], [0.2, 0.3, 0.1])
        return figures.sets_3d({t: {"X": X, "C_N": C, "Omega": O} for t in ("a", "b", "c")})
    if name == "timing":  # the side-by-side compute times, one panel per task
        rng = np.random.default_rng(2)
        times = {k: rng.lognormal(np.log(m), 0.4, 600) for k, m in (("ic", 20.0), ("mpc1", 30.0))}
        return figures.timing_cdf(
            {t: times for t in ("line", "circle", "figure eight")}, {"ic": "IC", "mpc1": "MPC1"}
        )
    raise KeyError(name)


def _includes() -> list[tuple[str, str, float]]:
    """(figure name, file, width as a fraction of \\textwidth) of every include."""
    out = []
    for tex in sorted((ROOT / "report" / "sections").glob("*.tex")):
        for frac, path in re.findall(
            r"\\includegraphics\[width=([0-9.]*)\\textwidth\]\{([^}]+)\}", tex.read_text()
        ):
            out.append((Path(path).stem, path, float(frac or 1.0)))
    return out


def _textwidth_in() -> float:
    """\\textwidth of report.tex: A4 (210 mm) minus the geometry margins."""
    src = (ROOT / "report" / "report.tex").read_text()
    assert "a4paper" in src
    margin_cm = float(re.search(r"margin=([0-9.]+)cm", src).group(1))  # type: ignore[union-attr]
    return (210.0 - 2 * 10 * margin_cm) / 25.4


def _pdf_width_in(fig: object) -> float:
    buf = io.BytesIO()
    fig.savefig(buf, format="pdf")  # type: ignore[attr-defined]
    box = re.search(rb"/MediaBox \[ *0 0 ([0-9.]+) ([0-9.]+) *\]", buf.getvalue())
    assert box is not None
    return float(box.group(1)) / 72.0


def test_every_included_figure_is_known():
    names = {n for n, _, _ in _includes()}
    assert names, "no \\includegraphics found in report/sections"
    for n in names:
        _make(n)  # raises KeyError for a figure this test does not cover


@pytest.mark.parametrize(("name", "path", "frac"), _includes())
def test_figure_text_is_at_least_8pt_as_printed(name, path, frac):
    fig = _make(name)
    fig.canvas.draw()  # type: ignore[attr-defined]
    width = _pdf_width_in(fig)
    # the PDF is the figure's own size (no tight bbox that would change the print scale)
    assert width == pytest.approx(fig.get_size_inches()[0], rel=1e-3)  # type: ignore[attr-defined]
    scale = frac * _textwidth_in() / width
    sizes = [
        (t.get_fontsize() * scale, t.get_text())
        for t in fig.findobj(matplotlib.text.Text)  # type: ignore[attr-defined]
        if t.get_visible() and t.get_text().strip()
    ]
    assert sizes
    small = [(round(s, 2), txt) for s, txt in sizes if s < figures.MIN_FONT_PT - 1e-9]
    assert not small, f"{path} at {frac}\\textwidth: text below 8 pt: {small[:5]}"
    figures.plt.close(fig)  # type: ignore[arg-type]


def _ylabels(fig) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes]


def _hlines(ax) -> set[float]:
    return {
        round(float(ln.get_ydata()[0]), 9)
        for ln in ax.get_lines()
        if len(set(np.asarray(ln.get_ydata(), dtype=float))) == 1
    }


def test_units_bounds_and_speed_panel():
    fig = _make("states_input")
    labels = _ylabels(fig)
    assert "[rad/s]" in labels[1] and labels[-1] == "$v(k)$ [m/s]"
    assert "[m]" in "".join(t.get_text() for t in fig.axes[0].get_legend().get_texts())
    assert {-1.0, 1.0} <= _hlines(fig.axes[1])
    fig = _make("errors_input")
    labels = _ylabels(fig)
    assert "[m]" in labels[0] and "[rad]" in labels[1]
    assert {0.0, 2.0, -1.5, 1.5} <= _hlines(fig.axes[2])
    fig = _make("ic_vs_mpc")
    assert all("[" in lab for lab in _ylabels(fig))
    figures.plt.close("all")


def test_reference_is_drawn_dashed_on_top_of_the_path():
    fig = _make("plane")
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    ref, robot = lines["reference"], lines["robot"]
    assert ref.get_zorder() > robot.get_zorder()
    assert ref.get_linestyle() not in ("-", "solid")
    figures.plt.close(fig)


def test_phase_plane_fan_is_thinned_and_says_so():
    fig = _make("phase_plane")
    ax = fig.axes[0]
    rays = [ln for ln in ax.get_lines() if ln.get_linewidth() == pytest.approx(0.4)]
    assert 0 < len(rays) <= 12
    legend = "".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "every 8th of 92 rays" in legend
    assert ax.get_title()
    figures.plt.close(fig)


# ------------------------------------------------------------------ recording helpers
def test_series_names_carry_units_and_distinct_colours():
    assert [s.key for s in record.input_series(1)] == ["u"]
    assert [s.key for s in record.input_series(2)] == ["v", "omega"]
    assert record.input_series(2)[1].label == "ω [rad/s]"
    for n in (2, 3):
        errs = record.error_series(n)
        assert all("[" in s.label for s in errs)
        cols = [np.array(s.color, dtype=float) for s in errs]
        assert min(np.linalg.norm(a - b) for i, a in enumerate(cols) for b in cols[i + 1 :]) > 100


def test_recording_spaces_are_y_up_with_axes(tmp_path):
    path = record.record(
        tmp_path / "r.rrd",
        "t",
        _tracking_traj(),
        title="test",
        params={"horizon": 5},
        input_bounds=(np.array([0.0, -1.5]), np.array([2.0, 1.5])),
        input_set=Polytope.from_box([0.0, -1.5], [2.0, 1.5]),
        context_sets={"X": Polytope.from_box([-5, -5], [5, 5])},
        context_note="not imposed",
        about="about",
    )
    summary = rr.chunk.RrdReader(str(path)).store().summary()
    rows = {ln.split()[0]: ln for ln in summary.splitlines() if ln.startswith("/")}
    for space in ("/world", "/phase", "/input_plane"):
        assert "Transform3D:scale" in rows[space]
        assert f"{space}/axes/names" in rows and f"{space}/axes/ticks" in rows
    for ent in ("/series/input/v", "/series/input/omega", "/series/input/v_bounds"):
        assert ent in rows
    assert "/phase/sets/X" in rows and "/input_plane/sets/U" in rows
    assert "RecordingInfo:name" in rows["/__properties"]


def test_bounds_and_ticks():
    b = record.Bounds.of([np.array([[0.0, -0.3], [0.4, 0.0]])])
    assert b.x0 < 0 < 0.4 < b.x1 and b.y0 < -0.3 and b.y1 > 0
    assert record._nice_step(0.5) in (0.1, 0.2)
    assert record._nice_step(10.0) == 2.0
    assert record._tick_text(-0.0, 0.1) == "0"


# ------------------------------------------------------------------ metrics and report
@given(
    st.floats(0.05, 5.0),
    st.floats(0.1, 10.0),
    st.integers(20, 300),
)
def test_settling_time_of_an_exponential(rate, e0, n):
    t = np.arange(n) * 0.1
    e = np.column_stack([e0 * np.exp(-rate * t), np.zeros(n)])
    # independent: the first sample with e0 exp(-rate t) <= 0.02 e0 (monotone decay)
    inside = np.flatnonzero(np.exp(-rate * t) <= 0.02)
    want = float(t[inside[0]]) if inside.size else float(t[-1])
    assert settling_time(t, e) == pytest.approx(want)


def test_settling_time_counts_a_late_excursion():
    t = np.arange(10.0)
    e = np.array([1.0, 0.01, 0.01, 0.5, 0.01, 0.01, 0.0, 0.0, 0.0, 0.0])
    assert settling_time(t, e[:, None]) == 4.0
    assert settling_time(t, np.zeros((10, 2))) == 0.0


def test_margins_round_at_the_solver_tolerance():
    assert report.fmt_margin(-7.73e-14) == report.fmt_margin(0.0)
    assert "active" in report.fmt_margin(-7.73e-14)
    assert report.fmt_margin(0.25) == "0.25"
    assert report.fmt_margin(-1e-3).startswith("-")  # a real violation shows


def _metrics(cost_ic: float, cost_mpc: float) -> tuple[dict, dict]:
    ic = {
        "final_error": 1e-3,
        "settling_time": 5.0,
        "state_margin": 0.0,
        "input_margin": 0.0,
        "area_cn": 50.0,
        "c_nonincreasing": True,
        "tracking_cost": 10.0,
        "c_initial": 0.7,
        "step_c_zero": 8,
        "minkowski_c_initial": 0.6,
        "minkowski_step_c_zero": 7,
        "minkowski_tracking_cost": 9.0,
    }
    m = {s: dict(ic) for s in ("nominal_ic", "robust_ic", "improved_ic", "mpc1", "mpc2")}
    cmp_ = {
        "original": {"ic": {"tracking_cost": cost_ic}, "mpc": {"tracking_cost": cost_mpc}},
        "study": _study(),
    }
    return m, cmp_


def _loop(conv: float, viol: float, cost: float, viol_in: int = 0) -> dict:
    return {
        "grid": {
            "share_converged": conv,
            "share_infeasible": 1 - conv - viol,
            "share_violated": viol,
            "share_not_converged": 0.0,
            "worst_margin": -0.01 if viol else 0.0,
        },
        "single": {"tracking_cost": cost, "settling_time": 3.0},
        "in_cn": {"starts": 40, "converged": 40 - viol_in, "infeasible": 0, "violated": viol_in},
    }


def _pair(median: float) -> dict:
    return {
        "starts": 40,
        "median_ratio": median,
        "min_ratio": median - 0.02,
        "max_ratio": median + 0.02,
        "share_lower": 0.1,
        "share_within": 0.8,
        "share_higher": 0.1,
    }


def _study(
    ic_viol: float = 0.0,
    mpc_viol: float = 0.05,
    eight_mpc1_over_mpc2: float = 0.9,
    viol_in: int = 0,
) -> dict:
    """A synthetic study: MPC converges from more starts and violates on the line (from
    starts outside the IC's C_N unless ``viol_in``); on the figure eight MPC1's cost over
    MPC2's has the given median."""
    out = {}
    for case in ("line", "circle", "figure_eight", "seed"):
        v = mpc_viol if case == "line" else 0.0
        e = {
            "share_in_cn": 0.4,
            "ic_converges_exactly_in_cn": True,
            "ic": _loop(0.4, ic_viol, 1.0),
            "mpc1": _loop(0.6 if case != "seed" else 0.4, v, 1.0, viol_in if v else 0),
            "ic_vs_mpc1": _pair(1.0 if case != "figure_eight" else 1.05),
        }
        if case != "seed":
            e["mpc2"] = _loop(0.6, v, 1.0)
            e["mpc2_same_outcomes_as_mpc1"] = case != "figure_eight"
            e["mpc1_vs_mpc2"] = (
                _pair(eight_mpc1_over_mpc2)
                if case == "figure_eight"
                else {**_pair(1.0), "min_ratio": 1.0, "max_ratio": 1.0}
            )
        out[case] = e
    return out


TIMING = {
    c: {"ic": {"median_us": 10.0, "p99_us": 50.0}, "mpc1": {"median_us": 40.0, "p99_us": 90.0}}
    for c in ("line", "circle", "figure_eight", "seed")
}


def test_conclusion_follows_the_numbers():
    m, c = _metrics(2.0, 1.0)
    text = report.conclusion(m, c, ratio_time=3.0, original={"N": 10, "horizon": 20})
    assert "MPC1's step takes $3$ times as long as the IC's" in text
    assert "improved IC with $N = 10$ against MPC1 with horizon $20$" in text
    assert "lower for the Minkowski variant" in text
    m, c = _metrics(1.0, 2.0)
    text = report.conclusion(m, c, ratio_time=0.5)
    assert "does not hold" in report.comparison_verdict(c["original"], 0.5)
    assert "(better)" in report.comparison_verdict(c["original"], 0.5)
    assert "(worse)" in report.comparison_verdict(_metrics(2.0, 1.0)[1]["original"], 3.0)
    m["nominal_ic"]["input_margin"] = -0.1
    assert "left $X$ or $U$" in report.conclusion(m, c, ratio_time=0.5)
    assert not re.search(r"\d\.\d{5,}", text)  # numbers are formatted, not raw floats


def test_study_claims_follow_the_numbers():
    text = report.study_claims(_study(), TIMING)
    assert "\\emph{IC is safer.} The claim holds only in part" in text
    assert "violated a constraint from $5\\,\\%$ of the line's starts, none of them inside" in text
    assert "every MPC converged from each of those starts too" in text
    assert "MPC1 converges from more grid starts than IC on line, circle, figure eight" in text
    assert "the same share on the 2-D problem" in text and "seed" not in text
    # the grid's times are shown, not judged (the side-by-side timing judges the claim)
    assert "Computation, as the sweep saw it.} The median MPC1 step takes" in text
    assert "do not judge the claim" in text
    assert "on the figure eight, higher (median ratio $1.05$ over the $40$ starts" in text
    assert "MPC1 and MPC2 on the grid.} On the same references the claim holds" in text
    assert "judged on five references where the two differ" in text
    assert "On the line and the circle they are the same controller" in text
    # the words change with the numbers
    text = report.study_claims(_study(viol_in=3), TIMING)
    assert "holds on these numbers, also from the starts that both accept" in text
    assert "$3$ of them inside the IC's $C_N$" in text
    text = report.study_claims(_study(ic_viol=0.1, mpc_viol=0.0, eight_mpc1_over_mpc2=1.1), TIMING)
    assert "does not hold: an IC closed loop violated a constraint" in text
    assert "Neither MPC violated a constraint" in text
    assert "on the grid.} On the same references the claim does not hold" in text
    text = report.study_claims(_study(mpc_viol=0.0, eight_mpc1_over_mpc2=1.0), TIMING)
    assert "holds only in the weak sense" in text
    assert "the claim does not hold: MPC1's cost against MPC2's is on the figure eight, " in text
    assert "practically equal" in text
    slow = {c: {"ic": {"median_us": 50.0}, "mpc1": {"median_us": 40.0}} for c in TIMING}
    assert "takes $0.8$ times as long" in report.study_claims(_study(), slow)
    table = report.study_table(_study(), TIMING)
    assert table.count(r"\\") == 2 + 3 * 3 + 2 and "2-D problem & IC" in table


def test_readme_screenshots_exist_and_are_small():
    readme = (ROOT / "README.md").read_text()
    shots = re.findall(r"\((docs/screenshots/[^)]+\.png)\)", readme)
    assert len(shots) >= 1
    for s in shots:
        data = (ROOT / s).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) < 200_000, s


def test_the_bench_table_shows_the_worst_case_and_the_target_verdict():
    """The report's benchmark table (issue 9): median, p99 and max per controller, the target
    marked met or not met from the median, the anchors' ratios; baseline rows are not rows."""
    rows = [
        {
            "case": "fast_one",
            "method": "icmpc",
            "median_us": 2.5,
            "p99_us": 8.8,
            "max_us": 16.0,
            "target_us": 3,
            "ratio": {"cvxpy-rebuild": 1800.0},
        },
        {
            "case": "fast_one",
            "method": "cvxpy-rebuild",
            "median_us": 4500.0,
            "p99_us": 5000.0,
            "max_us": 5100.0,
        },
        {
            "case": "slow_one",
            "method": "icmpc",
            "median_us": 19.3,
            "p99_us": 22.5,
            "max_us": 35.2,
            "target_us": 15,
            "ratio": {},
        },
    ]
    tex = report.bench_table(rows)
    lines = tex.split("\\midrule\n", 1)[1].split("\n\\bottomrule", 1)[0].splitlines()
    assert len(lines) == 2
    fast, slow = lines
    # the controllers in words (issue 17, item 5), not as the benchmark's case keys
    assert fast.startswith("fast one &") and "_" not in fast
    named = report.bench_table([{**rows[0], "case": "mpc1_N20"}])
    assert "MPC1, $N = 20$ &" in named and "mpc1" not in named
    assert "$2.5$" in fast and "$8.8$" in fast and "$16$" in fast
    assert r"$\le 3$ met" in fast and r"$1800\times$" in fast
    assert r"$\le 15$ not met" in slow and "$35.2$" in slow
    assert "p99" in tex and "max" in tex


def test_sets_3d_draws_each_facet_as_a_convex_polygon_on_its_plane():
    """The 3-D sets figure (Section 7): the facets of a cube and of an octahedron (known
    counts: 6 squares, 8 triangles), each polygon's vertices on its facet plane and ordered
    around it (every turn the same way: a convex polygon, not a bow tie); one collection per
    set and panel."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from icmpc.figures import _facet_polygons, sets_3d

    cube = Polytope.from_box([-1.0, -2.0, -0.5], [1.0, 2.0, 0.5])
    octa = Polytope.from_vertices(0.4 * np.vstack([np.eye(3), -np.eye(3)]))
    for P, count, corners in ((cube, 6, 4), (octa, 8, 3)):
        polys = _facet_polygons(P)
        assert len(polys) == count and all(len(q) == corners for q in polys)
        M = P.minimal()
        for q in polys:
            rows = np.abs(q @ M.F.T - M.g).max(axis=0) < 1e-9
            assert rows.sum() == 1  # all its vertices on one facet plane
            e = np.roll(q, -1, axis=0) - q
            turns = np.cross(e, np.roll(e, -1, axis=0))
            assert np.all(turns @ turns[0] > 0)
    fig = sets_3d({"a": {"X": cube, "C_N": octa}, "b": {"X": cube}})
    colls = [c for ax in fig.axes for c in ax.collections if isinstance(c, Poly3DCollection)]
    assert len(colls) == 3
    assert [ax.get_title() for ax in fig.axes] == ["a", "b"]


def test_timing_cdf_is_each_controllers_empirical_distribution():
    """One step curve per controller and panel: it rises by 1/n at each of the n times, in
    sorted order, and ends at 1 at the slowest call; its median is the sample median."""
    t = {"ic": [5.0, 1.0, 3.0, 2.0], "mpc1": [10.0, 30.0, 20.0]}
    fig = figures.timing_cdf({"a": t, "b": {"ic": [7.0]}}, {"ic": "IC", "mpc1": "MPC1"})
    ax_a, ax_b = fig.axes[:2]
    assert ax_a.get_xscale() == "log" and ax_a.get_title() == "a"
    steps = [ln for ln in ax_a.get_lines() if ln.get_label() in ("IC", "MPC1")]
    assert [ln.get_label() for ln in steps] == ["IC", "MPC1"]
    x, y = steps[0].get_data()
    np.testing.assert_array_equal(x, [1.0, 2.0, 3.0, 5.0])
    np.testing.assert_allclose(y, [0.25, 0.5, 0.75, 1.0])
    x, y = steps[1].get_data()
    np.testing.assert_array_equal(x, [10.0, 20.0, 30.0])
    assert y[-1] == 1.0 and x[np.argmax(np.asarray(y) >= 0.5)] == 20.0
    assert len([ln for ln in ax_b.get_lines() if ln.get_label() == "IC"]) == 1
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["IC", "MPC1"]  # one entry per controller, below the panels
    # nothing timed (a small run): empty panels, no legend, no error
    empty = figures.timing_cdf({"a": {"ic": []}}, {"ic": "IC"})
    assert not empty.legends and not empty.axes[0].get_lines()[:-1]


def _shoelace(V: np.ndarray) -> float:
    x, y = V[:, 0], V[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_plot_set_2d_draws_the_boundary_counter_clockwise(seed):
    """The polygon drawn is closed, runs counter-clockwise through exactly the set's vertices
    (the signed area by the shoelace formula equals the set's volume, computed by the set
    core), whatever order the vertices come in; the fill is the same polygon."""
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(30, 2))
    P = Polytope.from_vertices(pts)
    fig, ax = plt.subplots()
    figures.plot_set(P, ax, color="C3", label="P")
    (line,) = ax.get_lines()
    x, y = line.get_data()
    V = np.column_stack([x, y])
    assert np.array_equal(V[0], V[-1])
    ring = V[:-1]
    assert {tuple(v) for v in ring} == {tuple(v) for v in P.vertices}
    assert _shoelace(ring) == pytest.approx(P.volume, rel=1e-12)
    assert line.get_label() == "P" and len(ax.patches) == 1  # the filled polygon
    # shuffled vertices (as a set of one's own might hold them): still counter-clockwise
    shuffled = figures._ccw(P.vertices[rng.permutation(len(P.vertices))])
    assert _shoelace(shuffled) == pytest.approx(P.volume, rel=1e-12)
    plt.close(fig)


def test_plot_set_3d_draws_each_facet_on_its_plane(monkeypatch):
    """A 3-D set: one polygon per facet, each on its facet's plane, and their areas add up to
    the surface area (a box 2 x 1 x 0.5: 2 (2 + 1 + 0.5) = 7); edges only without a fill."""
    from mpl_toolkits.mplot3d import art3d

    drawn: list = []

    class Spy(art3d.Poly3DCollection):  # type: ignore[misc]
        def __init__(self, verts, *a, **kw):
            drawn.append((verts, kw))
            super().__init__(verts, *a, **kw)

    monkeypatch.setattr(art3d, "Poly3DCollection", Spy)
    P = Polytope.from_box([-1.0, 0.0, 0.0], [1.0, 1.0, 0.5])
    ax = figures.plot_set(P, fill_alpha=0.0)
    assert len(ax.collections) == 1 and len(drawn) == 1
    faces, kw = drawn[0]
    assert kw["facecolor"] == "none"
    assert len(faces) == 6
    area = 0.0
    for F in faces:
        F = np.asarray(F)
        n = np.cross(F[1] - F[0], F[2] - F[0])
        n /= np.linalg.norm(n)
        assert np.allclose((F - F[0]) @ n, 0.0, atol=1e-12)  # planar
        assert np.all(P.contains(F))  # on the set's boundary
        area += 0.5 * np.linalg.norm(
            sum(np.cross(F[i], F[(i + 1) % len(F)]) for i in range(len(F)))
        )
    assert area == pytest.approx(7.0, rel=1e-12)
    plt.close(ax.figure)


def test_plot_set_refuses_what_it_cannot_draw():
    with pytest.raises(DimensionError, match="2 or 3 dimensions, got 4-D"):
        figures.plot_set(Polytope.from_box([0, 0, 0, 0], [1, 1, 1, 1]))
    with pytest.raises(DimensionError, match="nonempty bounded"):
        figures.plot_set(Polytope.empty(2))


def test_plot_set_3d_data_limits_are_the_sets_box():
    """Faces of different sizes (a prism: triangles and rectangles): the axes' data limits
    are the set's bounding box, read from its vertices (matplotlib pads the shorter faces
    with uninitialized memory, and its own autolim read it: once an infinite z limit)."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 2], [1, 0, 2], [0, 1, 2]], dtype=float)
    P = Polytope.from_vertices(V - [0.2, 0.3, 1.0])
    ax = figures.plot_set(P)
    fig2 = plt.figure()
    ax2 = fig2.add_subplot(projection="3d")
    figures.plot_set(P, ax2)  # on axes of one's own: the limits follow the set too
    for a in (ax, ax2):
        np.testing.assert_allclose(a.xy_dataLim.intervalx, [-0.2, 0.8], atol=1e-12)
        np.testing.assert_allclose(a.xy_dataLim.intervaly, [-0.3, 0.7], atol=1e-12)
        np.testing.assert_allclose(a.zz_dataLim.intervalx, [-1.0, 1.0], atol=1e-12)
    plt.close(ax.figure)
    plt.close(fig2)
