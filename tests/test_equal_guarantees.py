"""The equal-guarantees study (issue 16): the robust MPCs in the study's tasks, the volume
estimates from uniform starts, and the verdicts worded from synthetic metrics both ways."""

from __future__ import annotations

import numpy as np
import pytest

from icmpc import report
from icmpc.sections import comparison
from icmpc.stats import paired_proportion_difference, volume_estimate
from icmpc.study import CONTROLLERS, GUARANTEED, evaluate, volume_starts, volume_summary


@pytest.fixture(scope="module")
def cases(small_cases):
    return small_cases


def test_every_tracking_task_has_the_guaranteed_mpcs_and_the_seed_does_not(cases):
    for c in cases:
        if c.model is None:
            assert c.controllers == ("ic", "mpc1")
        else:
            skipped = dict(c.skipped)
            assert set(c.controllers) | set(skipped) == set(CONTROLLERS), c.name
            assert "rcmpc" in c.controllers, c.name
    assert set(GUARANTEED) == {"ic", "rcmpc", "tube"}


def test_volume_rows_give_every_controller_the_same_starts_inside_the_box(cases):
    rows, what, starts = comparison.volume_rows(cases, 25, 7)
    again, _, starts2 = comparison.volume_rows(cases, 25, 7)
    assert np.array_equal(rows, again)  # deterministic for a seed
    other, _, _ = comparison.volume_rows(cases, 25, 8)
    assert not np.array_equal(rows, other)
    for ci, c in enumerate(cases):
        E = starts[c.name]
        assert np.array_equal(E, starts2[c.name])
        lo, hi = (c.X.vertices.min(0), c.X.vertices.max(0)) if c.grid_box is None else c.grid_box
        assert np.all(lo <= E) and np.all(hi >= E)
        n = c.X.dim
        for key in c.controllers:
            sel = [i for i, w in enumerate(what) if w[0] == c.name and w[1] == key]
            assert len(sel) == 25
            np.testing.assert_array_equal(rows[sel, 2 : 2 + n], E)
            assert np.all(rows[sel, 0] == ci)
            assert np.all(rows[sel, 1] == CONTROLLERS.index(key))


def test_guaranteed_mpcs_never_violate_and_refuse_only_where_infeasible(cases):
    """Closed loops of the robust MPCs from uniform starts on the circle: no violation; a
    start is refused at the first step exactly when the controller's own feasibility test
    (a cold LP) says so."""
    c = next(x for x in cases if x.name == "circle")
    E = volume_starts(c, 12, 3)
    for key in ("rcmpc", "tube"):
        if key not in c.controllers:
            continue
        ctrl = c.controller(key)
        win = c.reference.sample(c.dt * np.arange(c.N + 1))
        for e in E:
            r = evaluate(c, key, e)
            assert r["outcome"] != "violated", (key, e, r["margin"])
            feas = ctrl.is_feasible(e, win) if key == "rcmpc" else ctrl.is_feasible(e)
            assert (r["infeasible_at"] == 0) == (not feas), (key, e)


def _results(outcomes, costs=None):
    costs = costs if costs is not None else [1.0] * len(outcomes)
    return [
        {
            "outcome": o,
            "infeasible_at": 0 if o == "infeasible" else -1,
            "tracking_cost": c if o == "converged" else None,
        }
        for o, c in zip(outcomes, costs, strict=True)
    ]


def test_volume_summary_counts_intervals_and_paired_differences(cases):
    c = next(x for x in cases if x.name == "line")
    ic = ["converged"] * 30 + ["infeasible"] * 70
    rc = ["converged"] * 45 + ["infeasible"] * 55
    res = {"ic": _results(ic, [2.0] * 100), "rcmpc": _results(rc, [1.0] * 100)}
    out = volume_summary(c, res, {"ic": 1.5, "rcmpc": 1.7})
    box = float(np.prod(2 * np.asarray(c.model.e_max)))
    assert out["box_volume"] == pytest.approx(box)
    assert out["ic"]["hits"] == 30 and out["rcmpc"]["hits"] == 45
    assert out["ic"]["refused_at_start"] == 70
    assert out["ic"]["share_lo"] < 0.3 < out["ic"]["share_hi"]
    assert out["ic"]["volume"] == pytest.approx(0.3 * box)
    assert out["ic"]["feasible_set_volume"] == 1.5 and out["ic"]["guaranteed"]
    p = out["rcmpc_vs_ic"]["converged"]
    assert p["a_only"] == 15 and p["b_only"] == 0 and p["difference"] == pytest.approx(0.15)
    assert p["difference_lo"] > 0  # 15 discordant pairs, all one way
    lr = out["rcmpc_vs_ic"]["log_cost_ratio"]
    assert lr["n"] == 30 and lr["mean"] == pytest.approx(np.log(0.5))


def test_a_feasible_set_known_by_bounds_is_shown_as_its_interval(cases):
    """The tube MPC's feasible-set volume is an interval (inner and outer polytope): kept as
    such in the summary, printed as [lo, hi] in the volume table, compared with C_N in the
    region-of-attraction verdict."""
    c = next(x for x in cases if x.name == "line")
    ic = ["converged"] * 30 + ["infeasible"] * 70
    tb = ["converged"] * 10 + ["infeasible"] * 90
    res = {"ic": _results(ic), "tube": _results(tb)}
    out = volume_summary(c, res, {"ic": 4.0, "tube": (0.98, 1.03)})
    assert out["tube"]["feasible_set_volume"] is None
    assert out["tube"]["feasible_set_volume_bounds"] == [0.98, 1.03]
    assert "feasible_set_volume_bounds" not in out["ic"]
    study = {"line": {"volume": out, "skipped": {}}}
    table = report.volume_table(study)
    row = next(r for r in table.splitlines() if "&" in r and r.split("&")[1].strip() == "tube MPC")
    assert "[0.98, 1.03]" in row, row
    text = report.guarantee_verdicts(study, {})
    para = next(p for p in text.split("\n\n") if "converges from more starts" in p)
    assert "between $0.98$ and $1.03$" in para and "$24.5$ to $25.75" in para
    assert "(smaller than $C_N$)" in para, para


def _study(diff: int, viol_nominal: int = 3) -> dict:
    """A synthetic study: the RC-MPC converges from ``diff`` more (or fewer) of 400 starts
    than IC, with 40 discordant pairs in all."""
    n = 400
    ic = np.zeros(n, bool)
    ic[:200] = True
    rc = ic.copy()
    a_only = (40 + diff) // 2
    b_only = 40 - a_only
    rc[200 : 200 + a_only] = True
    rc[:b_only] = False
    vol: dict = {"box_volume": 8.0}
    for k, x, viol in (("ic", ic, 0), ("rcmpc", rc, 0), ("mpc1", ic, viol_nominal)):
        e = volume_estimate(x, 8.0)
        e.update(
            violated=viol, refused_at_start=0, guaranteed=k != "mpc1", feasible_set_volume=None
        )
        vol[k] = e
    vol["rcmpc_vs_ic"] = {"converged": paired_proportion_difference(rc, ic), "log_cost_ratio": {}}
    vol["mpc2"] = dict(vol["mpc1"])
    return {"circle": {"volume": vol, "skipped": {}}}


@pytest.mark.parametrize(
    ("diff", "word"), [(40, "holds"), (-40, "does not hold"), (0, "is not shown")]
)
def test_region_of_attraction_verdict_both_ways(diff, word):
    text = report.guarantee_verdicts(_study(diff), {})
    para = next(p for p in text.split("\n\n") if "converges from more starts" in p)
    assert f"The claim {word}:" in para, para
    assert "400" in para  # the evidence: the number of starts
    assert "interval" in para


def test_safety_verdict_names_the_nominal_violations():
    text = report.guarantee_verdicts(_study(0, viol_nominal=3), {})
    para = next(p for p in text.split("\n\n") if "IC is safer" in p)
    assert "Against the nominal MPCs the claim holds" in para
    assert "is not shown: neither violates a constraint" in para
    text0 = report.guarantee_verdicts(_study(0, viol_nominal=0), {})
    para0 = next(p for p in text0.split("\n\n") if "IC is safer" in p)
    assert "Against the nominal MPCs the claim is not shown" in para0


def test_abstract_states_the_question_and_the_verdicts():
    s = report.guarantee_summary(_study(40))
    assert s.startswith(r"\textbf{Is interpolation control safer")
    assert "percentage points more of the box $X$ than IC" in s and "$400$ uniform" in s
    s2 = report.guarantee_summary(_study(-40))
    assert "percentage points less of the box $X$ than IC" in s2


def test_slice_ignores_rows_of_rounding_noise_along_the_fixed_axis():
    """A facet normal along the fixed axis leaves a row of rounding noise in the slice (the
    tracking IC's C_N has two, |F_k| ~ 1e-15 |F|): the slice is the box's face, not None
    (it was None, and the maps lacked the IC's C_N on the e1-e2 slice)."""
    from icmpc.polytope import Polytope
    from icmpc.study import slice_polytope

    B = Polytope.from_box([-1.0, -2.0, -1.0], [1.0, 2.0, 1.0])
    F = B.F.copy()
    F[np.abs(F[:, 2]) > 0.5, 0] = 1.7e-15  # the e3 facets, with noise in e1
    S = slice_polytope(Polytope(F, B.g), 2)
    assert S is not None
    assert S.equals(Polytope.from_box([-1.0, -2.0], [1.0, 2.0]), tol=1e-9)
    # a slice beyond the set along the fixed axis is empty
    assert slice_polytope(Polytope(F, B.g), 2, value=1.5) is None
