"""Issue 16, items 5-7: MPC1 against MPC2 where they differ (a circle of varying speed, the
shared condensed QPs, the paired summary), every controller timed side by side on the same
states, and the original's five claims judged from synthetic metrics both ways."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from icmpc import DimensionError, report
from icmpc.control import TrackingMPC
from icmpc.models import reference_range, tracking_model
from icmpc.references import FigureEight, VaryingSpeedCircle, make_reference
from icmpc.sections import comparison
from icmpc.simulate import simulate_tracking
from icmpc.stats import paired_mean_difference, paired_proportion_difference, volume_estimate
from icmpc.study import (
    IMPLEMENTATIONS,
    PairCase,
    evaluate,
    pair_summary,
    time_controllers,
    timing_states,
)

from .test_study import eight, small_params

__all__ = ["eight"]  # the figure eight's design fixture, shared with test_study

Q3, R2 = np.diag([1.0, 1.0, 0.5]), np.diag([0.1, 0.1])


# ---------------------------------------------------------------- the circle of varying speed
@settings(max_examples=30, deadline=None)
@given(
    radius=st.floats(0.5, 5.0),
    speed=st.floats(0.2, 2.0),
    frac=st.floats(0.0, 0.9),
    period=st.floats(2.0, 60.0),
    t=st.floats(0.0, 100.0),
)
def test_varying_speed_circle_derivatives_by_finite_differences(radius, speed, frac, period, t):
    """The path's first and second derivatives against central differences of the path
    itself; the speed is the declared sine; the point stays on the circle."""
    ref = VaryingSpeedCircle(radius, speed, frac * speed, period)
    x, y, dx, dy, ddx, ddy = ref._derivatives(np.array([t]))
    h = 1e-4

    def pos(tt: float) -> np.ndarray:
        p = ref._derivatives(np.array([tt]))
        return np.array([p[0][0], p[1][0]])

    d1 = (pos(t + h) - pos(t - h)) / (2 * h)
    d2 = (pos(t + h) - 2 * pos(t) + pos(t - h)) / h**2
    scale = speed + speed**2 / radius + 1.0
    assert np.allclose([dx[0], dy[0]], d1, atol=1e-6 * scale)
    assert np.allclose([ddx[0], ddy[0]], d2, atol=1e-3 * scale)
    v = math.hypot(dx[0], dy[0])
    assert v == pytest.approx(speed + frac * speed * math.sin(2 * math.pi * t / period), abs=1e-9)
    assert math.hypot(x[0], y[0]) == pytest.approx(radius, rel=1e-12)


def test_varying_speed_circle_range_contains_dense_samples_and_refuses_bad_values():
    ref = VaryingSpeedCircle(2.0, 0.5, 0.1, 20.0)
    rr = reference_range(ref)
    s = ref.sample(np.linspace(0.0, 40.0, 40_001))
    assert rr.v_min <= s.v.min() and s.v.max() <= rr.v_max
    assert rr.omega_min <= s.omega.min() and s.omega.max() <= rr.omega_max
    assert rr.v_min == pytest.approx(0.4, abs=1e-4) and rr.v_max == pytest.approx(0.6, abs=1e-4)
    assert ref.cycle_time() == 20.0
    with pytest.raises(DimensionError, match="speed_amplitude must be below speed"):
        VaryingSpeedCircle(2.0, 0.5, 0.5, 20.0)
    assert isinstance(make_reference("varying_speed_circle", radius=3.0), VaryingSpeedCircle)


# ---------------------------------------------------------------- the shared condensed QPs
@pytest.mark.parametrize("prediction", ["frozen", "time-varying"])
def test_a_shared_qp_cache_changes_no_input(eight, prediction):
    """Closed loops with a cache shared across controllers give bit-identical inputs to
    loops with a private one; the cache fills once and the second loop condenses nothing."""
    ref, m, d = eight
    from icmpc.models import pose_from_error

    e0 = 0.5 * d.C_N.vertices[0]
    pose0 = pose_from_error(ref.sample(0.0).pose[0], e0)
    own = simulate_tracking(
        TrackingMPC(m, Q3, R2, d.N, d.Omega, prediction=prediction), ref, pose0, 25, 0.1, model=m
    )
    cache: dict = {}
    a = simulate_tracking(
        TrackingMPC(m, Q3, R2, d.N, d.Omega, prediction=prediction, qp_cache=cache),
        ref,
        pose0,
        25,
        0.1,
        model=m,
    )
    filled = len(cache)
    b = simulate_tracking(
        TrackingMPC(m, Q3, R2, d.N, d.Omega, prediction=prediction, qp_cache=cache),
        ref,
        pose0,
        25,
        0.1,
        model=m,
    )
    assert filled == 25  # one window per step on the figure eight
    assert len(cache) == filled  # the second loop found every window
    assert np.array_equal(own.u, a.u) and np.array_equal(a.u, b.u)


def test_a_shared_cache_keeps_other_designs_apart(eight):
    """Two MPCs of other weights on one cache: each gets its own QPs (the keys carry the
    design), so each gives what it gives alone."""
    ref, m, d = eight
    win = ref.sample(0.1 * np.arange(d.N + 1))
    e = 0.3 * d.C_N.vertices[1]
    cache: dict = {}
    u1 = TrackingMPC(m, Q3, R2, d.N, d.Omega, qp_cache=cache).control(e, win).u
    u2 = TrackingMPC(m, 10 * Q3, R2, d.N, d.Omega, qp_cache=cache).control(e, win).u
    alone = TrackingMPC(m, 10 * Q3, R2, d.N, d.Omega).control(e, win).u
    assert len(cache) == 2
    assert np.array_equal(u2, alone) and not np.allclose(u1, u2)
    with pytest.raises(DimensionError, match="qp_cache must be a mutable mapping"):
        TrackingMPC(m, Q3, R2, d.N, d.Omega, qp_cache=[])  # type: ignore[arg-type]


# ---------------------------------------------------------------- the pairs
@pytest.fixture(scope="module")
def pairs():
    q = small_params(pairs={"starts": 6})
    return comparison.pair_cases(q)


def test_pairs_are_the_four_references_where_mpc1_and_mpc2_differ(pairs):
    names = [p.name for p in pairs]
    assert names == ["sinusoid", "varying_speed_circle", "circle_world", "figure_eight_world"]
    assert [p.frame for p in pairs] == ["robot", "robot", "world", "world"]
    for p in pairs:
        E = p.starts(20, 3)
        lo, hi = p.box
        assert np.all(lo <= E) and np.all(hi >= E)
        assert np.array_equal(E, p.starts(20, 3))  # seeded


def test_mpc1_and_mpc2_differ_on_every_pair_and_classify_like_the_study(pairs):
    """From the same start, MPC1 and MPC2 give different inputs on each pair reference (on a
    constant circle they would coincide), and the loops are classified as in the study."""
    for p in pairs:
        # a start inside the terminal set (feasible for both) or a small pose offset
        e0 = 0.9 * p.terminal.vertices[0] if p.terminal is not None else 0.2 * p.box[1]
        t1, t2 = p.run("mpc1", e0), p.run("mpc2", e0)
        k = min(t1.steps, t2.steps)
        assert k > 0 and not np.allclose(t1.u[:k], t2.u[:k], atol=1e-9), p.name
        r = evaluate(p, "mpc1", e0)
        assert r["outcome"] in ("converged", "not_converged", "infeasible", "violated")
        if p.frame == "world":
            assert r["state_margin"] is None and r["margin"] == r["input_margin"]
        else:
            assert r["state_margin"] is not None
        assert r["mean_error"] >= 0 and math.isfinite(r["mean_error"])


def test_a_pair_needs_a_model_in_the_robot_frame():
    with pytest.raises(DimensionError, match="needs a model"):
        PairCase(
            "x", "x", FigureEight(), "robot", Q3, R2, 5, 0.1, 10, 0.01, (-np.ones(3), np.ones(3))
        )
    with pytest.raises(DimensionError, match="frame must be"):
        PairCase(
            "x", "x", FigureEight(), "moon", Q3, R2, 5, 0.1, 10, 0.01, (-np.ones(3), np.ones(3))
        )


def _result(outcome: str, cost: float | None, err: float) -> dict:
    return {"outcome": outcome, "tracking_cost": cost, "mean_error": err}


def test_pair_summary_counts_and_intervals_against_stats():
    """The summary's counts and intervals are those of icmpc.stats on the same arrays; the
    cost and error are over the starts where both ran every step."""
    rng = np.random.default_rng(4)
    n = 60
    a, b = [], []
    for i in range(n):
        ca, cb = 1.0 + rng.random(), 1.0 + rng.random()
        oa = "converged" if i % 3 else "not_converged"
        ob = "converged" if i % 4 else "not_converged"
        a.append(_result(oa, ca, 0.1 * ca))
        b.append(_result(ob, cb, 0.1 * cb))
    a[0] = _result("infeasible", None, 1.0)  # ran no further: out of the cost pairs
    s = pair_summary(a, b)
    conv_a = np.array([r["outcome"] == "converged" for r in a])
    conv_b = np.array([r["outcome"] == "converged" for r in b])
    assert s["converged"] == paired_proportion_difference(conv_a, conv_b)
    ran = [i for i in range(n) if a[i]["tracking_cost"] is not None]
    assert s["both_ran"] == len(ran) == n - 1
    ka = np.log([a[i]["tracking_cost"] for i in ran])
    kb = np.log([b[i]["tracking_cost"] for i in ran])
    assert s["log_cost_ratio"] == paired_mean_difference(ka, kb)
    assert s["violated"] == [0, 0]
    one = pair_summary(a[:2], b[:2])
    assert one["log_cost_ratio"] == {"n": 1}


# ---------------------------------------------------------------- side-by-side timing
@pytest.fixture(scope="module")
def circle_case(small_cases):
    return next(c for c in small_cases if c.name == "circle")


def test_every_controller_is_timed_on_the_same_states(circle_case):
    c = circle_case
    E = np.random.default_rng(0).uniform(-1, 1, (400, 3))
    states = timing_states(c, E, 12)
    assert len(states) == 12
    assert np.all(c.design.C_N.contains(states, tol=0.0))
    assert not np.any(c.design.Omega.contains(states, tol=0.0))
    t = time_controllers(c, states, rounds=2)
    assert set(t) == {"ic", "eic", "mpc1", "mpc2", "rcmpc", "tube", "ratios"}
    for k in ("ic", "eic", "mpc1", "mpc2", "rcmpc"):  # C_N is inside their feasible sets
        assert t[k]["refused_states"] == 0 and t[k]["calls"] == 24, k
        assert 0 < t[k]["median_us"] <= t[k]["p99_us"] <= t[k]["max_us"]
        assert t[k]["implementation"] == IMPLEMENTATIONS[k]
    assert t["tube"]["calls"] == 2 * (12 - t["tube"]["refused_states"])
    for name, r in t["ratios"].items():
        a, b = name.split("/")
        assert a in ("ic", "eic") and b in ("mpc1", "mpc2", "rcmpc", "tube")
        assert r["lo"] <= r["ratio"] <= r["hi"]
        if t[b]["median_us"] is not None:
            assert r["ratio"] == pytest.approx(t[a]["median_us"] / t[b]["median_us"], rel=1e-9)


def test_the_explicit_ic_gives_the_lp_ics_coefficient_on_the_timing_states(circle_case):
    """The two IC implementations timed side by side solve the same problem: the same
    interpolation coefficient c (the LP's optimal value, unique) and an input in U. (The
    input itself need not be the same: in 3-D a state has many convex decompositions over
    C_N's vertices; the explicit IC uses one triangulation, the LP another optimal vertex.)"""
    from icmpc.control import ExplicitInterpolationControl, InterpolationControl

    c = circle_case
    E = np.random.default_rng(1).uniform(-1, 1, (300, 3))
    states = timing_states(c, E, 10)
    lp = InterpolationControl.from_design(c.design)
    ex = ExplicitInterpolationControl.from_design(c.design)
    U = c.design.U
    for x in states:
        a, b = lp.control(x), ex.control(x)
        assert a.c == pytest.approx(b.c, abs=1e-7) and 0 < a.c <= 1 + 1e-9
        assert U.contains(a.u, tol=0.0) and U.contains(b.u, tol=0.0)


# ---------------------------------------------------------------- the claims, both ways
def _volume(share_ic: float, share_rc: float, viol_nominal: int = 2) -> dict:
    n = 400
    ic = np.zeros(n, bool)
    ic[: int(share_ic * n)] = True
    rc = np.zeros(n, bool)
    rc[: int(share_rc * n)] = True
    vol: dict = {"box_volume": 8.0}
    for k, x, v in (("ic", ic, 0), ("rcmpc", rc, 0), ("mpc1", ic, viol_nominal)):
        e = volume_estimate(x, 8.0)
        e.update(violated=v, refused_at_start=0, guaranteed=k != "mpc1", feasible_set_volume=None)
        vol[k] = e
    vol["mpc2"] = dict(vol["mpc1"])
    lr = paired_mean_difference(
        np.log(np.full(50, 0.9)) + np.linspace(-0.01, 0.01, 50), np.zeros(50)
    )
    vol["rcmpc_vs_ic"] = {"converged": paired_proportion_difference(rc, ic), "log_cost_ratio": lr}
    return {"circle": {"volume": vol, "skipped": {}}}


def _timing(ratio: tuple[float, float, float]) -> dict:
    r = {"ratio": ratio[0], "lo": ratio[1], "hi": ratio[2]}
    return {"circle": {"side_by_side": {"ratios": {"eic/mpc1": r, "eic/rcmpc": r}}}}


def _pairs(shift: float) -> dict:
    x = np.linspace(-0.02, 0.02, 40) + shift
    return {
        "sinusoid": {"mpc1_vs_mpc2": {"log_cost_ratio": paired_mean_difference(x, np.zeros(40))}}
    }


def _claim(cl: list[dict], name: str) -> dict:
    return next(c for c in cl if c["claim"] == name)


@pytest.mark.parametrize(
    ("ratio", "word"),
    [
        ((0.2, 0.18, 0.22), "holds"),
        ((3.0, 2.5, 3.5), "does not hold"),
        ((1.0, 0.9, 1.1), "not shown"),
    ],
)
def test_cheaper_claim_both_ways(ratio, word):
    cl = report.claims(_volume(0.5, 0.5), {}, _timing(ratio))
    c = _claim(cl, "IC is cheaper")
    assert c["verdict"] == word
    assert "bootstrap interval" in c["evidence"] and "IC (explicit)" in c["evidence"]


@pytest.mark.parametrize(
    ("shift", "word"), [(-0.1, "holds"), (0.1, "does not hold"), (0.0, "not shown")]
)
def test_mpc1_better_than_mpc2_claim_both_ways(shift, word):
    cl = report.claims(_volume(0.5, 0.5), _pairs(shift), {})
    c = _claim(cl, "MPC1 is better than MPC2")
    assert c["verdict"] == word
    assert "sinusoid" in c["evidence"] and "interval" in c["evidence"]


def test_practical_alternative_needs_safety_speed_and_region():
    fast = _timing((0.2, 0.18, 0.22))
    slow = _timing((3.0, 2.5, 3.5))
    ok = _claim(report.claims(_volume(0.5, 0.5), {}, fast), "IC is a practical alternative")
    assert ok["verdict"] == "holds"
    assert (
        _claim(report.claims(_volume(0.5, 0.5), {}, slow), "IC is a practical alternative")[
            "verdict"
        ]
        == "does not hold"
    )
    # the RC-MPC's region far larger than the IC's: not a practical alternative
    big = _claim(report.claims(_volume(0.3, 0.6), {}, fast), "IC is a practical alternative")
    assert big["verdict"] == "does not hold" and "not met" in big["evidence"]


def test_tracks_better_and_safer_claims_name_their_evidence():
    cl = report.claims(_volume(0.5, 0.5, viol_nominal=2), {}, {})
    assert _claim(cl, "MPC tracks better")["verdict"] == "holds"  # cost ratio 0.9
    s = _claim(cl, "IC is safer")
    assert s["verdict"] == "holds against the nominal MPCs only" and "400" in s["evidence"]
    s0 = _claim(report.claims(_volume(0.5, 0.5, viol_nominal=0), {}, {}), "IC is safer")
    assert s0["verdict"] == "not shown"


def test_tables_and_abstract_carry_the_claims():
    study, pairs, timing = _volume(0.5, 0.5), _pairs(-0.1), _timing((0.2, 0.18, 0.22))
    tab = report.claims_table(report.claims(study, pairs, timing))
    assert tab.count(r"\\") >= 5 and "IC is cheaper & holds" in tab
    abstract = report.guarantee_summary(study, pairs, timing)
    assert abstract.startswith(r"\textbf{Is interpolation control safer")
    items = abstract.split(r"\item ")[1:]
    assert len(items) == 6  # the region of attraction and the five claims, one item each
    assert any(it.startswith(r"\emph{MPC1 is better than MPC2:} holds.") for it in items)
    assert any(it.startswith(r"\emph{IC is cheaper:} holds.") for it in items)
    full = {
        "sinusoid": {
            "mpc1_vs_mpc2": {
                "starts": 40,
                "converged": paired_proportion_difference(np.ones(40, bool), np.ones(40, bool)),
                "log_cost_ratio": pairs["sinusoid"]["mpc1_vs_mpc2"]["log_cost_ratio"],
                "mean_error": paired_mean_difference(np.zeros(40) + 0.01, np.zeros(40)),
            }
        }
    }
    pt = report.pairs_table(full)
    assert "sinusoid & robot & $40/40$" in pt


# ---------------------------------------------------------------- the explicit IC in batch
def test_batch_volume_estimates_the_ic_cn_and_agrees_with_the_lp_ic(circle_case):
    """The explicit IC's batch volume: from 4,000 uniform starts its converged share's
    interval holds C_N's share of X (the IC converges exactly from C_N), its loops violate
    nothing, and on the study's own starts its outcomes are the LP-based IC's."""
    from icmpc.study import volume_starts

    c = circle_case
    E = volume_starts(c, 40, 5)
    per_start = [evaluate(c, "ic", e) for e in E]
    est = comparison.batch_volume(c, 4000, 9, per_start, E)
    V = c.X.vertices
    box = float(np.prod(V.max(axis=0) - V.min(axis=0)))
    assert est["starts"] == 4000 and est["violated"] == 0
    assert est["share_lo"] <= c.design.C_N.volume / box <= est["share_hi"]
    assert est["volume"] == pytest.approx(est["share"] * box)
    assert est["differs_from_lp_ic"] == 0 and est["checked_starts"] == 40
    assert est["feasible_set_volume"] == pytest.approx(c.design.C_N.volume)


def test_volume_table_shows_the_batch_row_after_the_ic():
    study = _volume(0.5, 0.5)
    e = volume_estimate(np.arange(100_000) % 2 == 0, 8.0)
    e.update(violated=0, refused_at_start=50_000, feasible_set_volume=4.0)
    study["circle"]["volume"]["ic_batch"] = e
    lines = report.volume_table(study).splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith("circle & IC &"))
    assert lines[at + 1].startswith(r" & IC, explicit ($100000$ starts, batch)")
    assert "$50\\,\\%$" in lines[at + 1] and "$4$" in lines[at + 1]


def test_a_shared_cache_keeps_other_input_boxes_apart(eight):
    """Two models of other speed bounds (another U) on one cache: each MPC gets its own QPs
    (the keys carry the corners, X and U), so each gives what it gives alone."""
    ref, m, d = eight
    rr = reference_range(ref)
    m2 = tracking_model(
        rr, 0.1, [0.5, 0.5, 0.5], (0.0, 1.2), (rr.omega_min - 0.2, rr.omega_max + 0.2)
    )
    assert not m2.U.equals(m.U, 1e-9)
    win = ref.sample(0.1 * np.arange(d.N + 1))
    e = 0.3 * d.C_N.vertices[1]
    cache: dict = {}
    TrackingMPC(m, Q3, R2, d.N, d.Omega, qp_cache=cache).control(e, win)
    u2 = TrackingMPC(m2, Q3, R2, d.N, d.Omega, qp_cache=cache).control(e, win).u
    alone = TrackingMPC(m2, Q3, R2, d.N, d.Omega).control(e, win).u
    assert len(cache) == 2 and np.array_equal(u2, alone)


def test_timing_with_no_state_times_nothing_and_says_so(circle_case):
    """A task whose starts hold no state of C_N outside Omega (a tiny run): no call is timed,
    the entries say so (no median), and no ratio is claimed."""
    t = time_controllers(circle_case, np.zeros((0, 3)))
    assert "ratios" not in t
    assert all(v["calls"] == 0 and v["median_us"] is None for v in t.values())
