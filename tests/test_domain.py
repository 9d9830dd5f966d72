"""A design refuses what it was not built for (issue 19).

- ``reference_range`` works for any Reference: the four built-in references keep their
  closed-form / current results bit for bit; a user reference (a lemniscate of Bernoulli, a
  circle whose speed varies sinusoidally, a line that speeds up), defined here, gets a range
  that contains every sample of a 10 times denser sampling, and rate bounds that contain the
  finite-difference rates of that sampling.
- ``simulate_tracking(..., model=m)`` checks dt and the reference's range against the
  design before the first step: the issue's misuse cases (a faster circle, another sampling
  time, a line design on the circle, a user reference beyond its design's interval) each
  raise one DimensionError line; ``check_domain=False`` runs and says so in the result; a
  run inside the domain is unchanged.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest

from icmpc import DimensionError
from icmpc.control import InterpolationControl, design_tracking_ic
from icmpc.models import ReferenceRange, pose_from_error, reference_range, tracking_model
from icmpc.references import Circle, FigureEight, Reference, Sinusoid, StraightLine
from icmpc.simulate import simulate_tracking

Array = np.ndarray


# ---------------------------------------------------------------------- user references
@dataclass(frozen=True)
class Lemniscate(Reference):
    r"""Lemniscate of Bernoulli, :math:`x = a\cos s/(1 + \sin^2 s)`,
    :math:`y = a\sin s\cos s/(1 + \sin^2 s)`, :math:`s = 2\pi t/T`."""

    size: float = 2.0
    period: float = 60.0

    def cycle_time(self) -> float:
        return self.period

    def _derivatives(self, t: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        W = 2 * np.pi / self.period
        a, s = self.size, W * t
        S, C = np.sin(s), np.cos(s)
        D, D1, D2 = 1 + S**2, 2 * S * C, 2 * np.cos(2 * s)

        def quotient(g: Array, g1: Array, g2: Array) -> tuple[Array, Array, Array]:
            # f = g / D: f' = (g' - f D') / D, f'' = (g'' - 2 f' D' - f D'') / D (in s)
            f = g / D
            f1 = (g1 - f * D1) / D
            f2 = (g2 - 2 * f1 * D1 - f * D2) / D
            return f, W * f1, W**2 * f2

        x, dx, ddx = quotient(a * C, -a * S, -a * C)
        y, dy, ddy = quotient(a * S * C, a * np.cos(2 * s), -2 * a * np.sin(2 * s))
        return x, y, dx, dy, ddx, ddy


@dataclass(frozen=True)
class VaryingCircle(Circle):
    r"""A circle (a subclass of the built-in one) whose speed varies sinusoidally:
    :math:`v_r = v_0 + A\sin(2\pi t/T)`, :math:`\omega_r = v_r/R`."""

    swing: float = 0.1
    swing_period: float = 20.0

    def cycle_time(self) -> float:
        return self.swing_period

    def _derivatives(self, t: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        R, v0, A = self.radius, self.speed, self.swing
        Om = 2 * np.pi / self.swing_period
        a = self.phase + (v0 * t + A / Om * (1 - np.cos(Om * t))) / R
        a1 = (v0 + A * np.sin(Om * t)) / R
        a2 = A * Om * np.cos(Om * t) / R
        return (
            self.center[0] + R * np.cos(a),
            self.center[1] + R * np.sin(a),
            -R * a1 * np.sin(a),
            R * a1 * np.cos(a),
            -R * a2 * np.sin(a) - R * a1**2 * np.cos(a),
            R * a2 * np.cos(a) - R * a1**2 * np.sin(a),
        )


@dataclass(frozen=True)
class SpeedingLine(Reference):
    """The x axis at the speed v0 + acc t (no period)."""

    v0: float = 0.5
    acc: float = 0.02

    def _derivatives(self, t: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        z = np.zeros_like(t)
        return self.v0 * t + self.acc * t**2 / 2, z, self.v0 + self.acc * t, z, z + self.acc, z


USER = {
    "lemniscate": (Lemniscate(), None),
    "varying_circle": (VaryingCircle(radius=2.0, speed=0.5), None),
    "varying_circle_part": (VaryingCircle(radius=2.0, speed=0.5), (3.0, 11.0)),
    "speeding_line": (SpeedingLine(), (0.0, 30.0)),
}


@pytest.mark.parametrize("name", ["lemniscate", "varying_circle", "speeding_line"])
def test_the_test_references_are_consistent(name):
    """The hand-written derivatives agree with differences of the positions."""
    ref, _ = USER[name]
    t = np.linspace(0.0, 30.0, 300_001)
    h = t[1] - t[0]
    x, y, dx, dy, ddx, ddy = (np.broadcast_to(a, t.shape) for a in ref._derivatives(t))
    for f, d in ((x, dx), (y, dy), (dx, ddx), (dy, ddy)):
        fd = np.gradient(f, h)[1:-1]
        np.testing.assert_allclose(fd, d[1:-1], atol=1e-6 * max(1.0, float(np.abs(d).max())))


# ---------------------------------------------------------------------- reference_range
#: the current results (before issue 19) of the four built-in references, as float.hex
BUILT_IN = [
    (StraightLine(), ["0x1.0p+0", "0x1.0p+0", "0x0.0p+0", "0x0.0p+0", "0x0.0p+0", "0x0.0p+0"]),
    (
        StraightLine(speed=0.7, heading=1.0),
        [
            "0x1.6666666666666p-1",
            "0x1.6666666666666p-1",
            "0x0.0p+0",
            "0x0.0p+0",
            "0x0.0p+0",
            "0x0.0p+0",
        ],
    ),
    (Circle(), ["0x1.0p-1", "0x1.0p-1", "0x1.0p-2", "0x1.0p-2", "0x0.0p+0", "0x0.0p+0"]),
    (
        Circle(radius=3.0, speed=0.8),
        [
            "0x1.999999999999ap-1",
            "0x1.999999999999ap-1",
            "0x1.1111111111111p-2",
            "0x1.1111111111111p-2",
            "0x0.0p+0",
            "0x0.0p+0",
        ],
    ),
    (
        FigureEight(),
        [
            "0x1.a98e043113e24p-3",
            "0x1.c6f53146379bbp-2",
            "-0x1.fe1a8155f7a32p-2",
            "0x1.fe1a8155f7a34p-2",
            "0x1.06d41574e2954p-4",
            "0x1.56d1d2fa76a06p-3",
        ],
    ),
    (
        FigureEight(size=1.5, period=30.0),
        [
            "0x1.a98e043113e22p-3",
            "0x1.c6f53146379bcp-2",
            "-0x1.5411ab8ea5178p-1",
            "0x1.5411ab8ea517ap-1",
            "0x1.5e701c9be493ep-4",
            "0x1.30ba82a5c97e9p-2",
        ],
    ),
    (
        Sinusoid(),
        [
            "0x1.ffffa0984720ap-2",
            "0x1.2e56d86aa9851p-1",
            "-0x1.9443952f7b4d6p-3",
            "0x1.9443952f7b4d6p-3",
            "0x1.d1dc8a9ec7640p-6",
            "0x1.8fec89112e668p-5",
        ],
    ),
    (
        Sinusoid(speed=0.3, amplitude=0.5, wavelength=6.0),
        [
            "0x1.33330a78fdbf8p-2",
            "0x1.5ac36d592d96ap-2",
            "-0x1.50e300c3e7978p-3",
            "0x1.50e300c3e7978p-3",
            "0x1.8dbdd99823b40p-7",
            "0x1.52b1759bc3eb8p-5",
        ],
    ),
]


@pytest.mark.parametrize(("ref", "hexes"), BUILT_IN, ids=[repr(r)[:30] for r, _ in BUILT_IN])
def test_built_in_references_keep_their_ranges_bit_for_bit(ref, hexes):
    expected = ReferenceRange(*(float.fromhex(h) for h in hexes))
    got = reference_range(ref)
    assert got == expected
    assert [float(x).hex() for x in dataclasses.astuple(got)] == [
        float(x).hex() for x in dataclasses.astuple(expected)
    ]
    # an interval does not change them (their ranges hold on every interval)
    assert reference_range(ref, t_span=(2.0, 7.0)) == expected


def test_built_in_closed_forms():
    assert reference_range(StraightLine(speed=0.7)) == ReferenceRange(0.7, 0.7, 0.0, 0.0)
    assert reference_range(Circle(radius=3.0, speed=0.8)) == ReferenceRange(
        0.8, 0.8, 0.8 / 3.0, 0.8 / 3.0
    )
    # the figure eight's top speed, a W sqrt(2) at t = 0, is inside its range and close
    r = reference_range(FigureEight(size=2.0, period=40.0))
    top = 2.0 * 2 * np.pi / 40.0 * np.sqrt(2.0)
    assert 0.0 <= r.v_max - top <= 1e-5  # the pad: h/2 max|dv/dt| = 6.4e-6


def _dense(ref: Reference, span: tuple[float, float], n: int) -> tuple[Array, Array, float]:
    t = np.linspace(span[0], span[1], n)
    s = ref.sample(t)
    return s.v, s.omega, float(t[1] - t[0])


def _rates_inside(f: Array, h: float, bound: float) -> bool:
    """The finite-difference rates of samples f (spacing h) are within ``bound``, up to the
    rounding of the differences themselves (2 ulps of the samples over h: 1e-13 for a
    speed of 1 at h = 1e-3, where the true rate of the speeding line is exactly its
    bound)."""
    rounding = 4 * np.finfo(float).eps * float(np.max(np.abs(f))) / h
    return bool(np.max(np.abs(np.diff(f))) / h <= bound + rounding)


@pytest.mark.parametrize("name", list(USER))
@pytest.mark.parametrize("samples", [2001, 20_001])
def test_user_reference_range_contains_a_ten_times_denser_sampling(name, samples):
    ref, span = USER[name]
    rr = reference_range(ref, samples=samples, t_span=span)
    full = span if span is not None else (0.0, ref.cycle_time())
    v, w, h = _dense(ref, full, 10 * (samples - 1) + 1)
    assert rr.v_min <= v.min() and v.max() <= rr.v_max, (rr, v.min(), v.max())
    assert rr.omega_min <= w.min() and w.max() <= rr.omega_max, (rr, w.min(), w.max())
    assert _rates_inside(v, h, rr.dv_max), rr
    assert _rates_inside(w, h, rr.domega_max), rr
    # and not loose: within a few sample spacings' worth of the dense extremes
    H = (full[1] - full[0]) / (samples - 1)
    slack = 5 * H * max(rr.dv_max, rr.domega_max, 1e-3)
    assert v.min() - rr.v_min <= slack and rr.v_max - v.max() <= slack
    assert w.min() - rr.omega_min <= slack and rr.omega_max - w.max() <= slack


def test_user_reference_range_at_the_default_sampling_contains_a_ten_times_denser_one():
    ref = VaryingCircle(radius=2.0, speed=0.5, swing=0.1, swing_period=20.0)
    rr = reference_range(ref)
    v, w, h = _dense(ref, (0.0, 20.0), 2_000_001)
    assert rr.v_min <= v.min() and v.max() <= rr.v_max
    assert rr.omega_min <= w.min() and w.max() <= rr.omega_max
    assert _rates_inside(v, h, rr.dv_max)
    assert _rates_inside(w, h, rr.domega_max)
    # the closed form: v in [0.4, 0.6], omega = v / 2, |dv/dt| <= 0.1 * 2 pi / 20
    exact = ReferenceRange(0.4, 0.6, 0.2, 0.3, 0.1 * np.pi / 10, 0.05 * np.pi / 10)
    for got, want, sign in zip(
        dataclasses.astuple(rr), dataclasses.astuple(exact), (-1, 1, -1, 1, 1, 1), strict=True
    ):
        # outside the closed form, by at most the pad (h/2) |dv/dt| = 1.6e-6 at h = 1e-4
        assert 0.0 <= sign * (got - want) <= 2e-6, (rr, exact)


def test_a_subclass_of_a_built_in_reference_is_sampled_not_taken_as_the_built_in():
    rr = reference_range(VaryingCircle(radius=2.0, speed=0.5))
    assert rr.v_max > 0.59 and rr.dv_max > 0.03  # not Circle's constant (0.5, 0.5)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: reference_range(SpeedingLine()),
            "reference_range: SpeedingLine declares no period (its cycle_time() is None): give "
            "the interval the design must cover, e.g. reference_range(ref, t_span=(0.0, 60.0))",
        ),
        (
            lambda: reference_range(SpeedingLine(), t_span=(5.0, 1.0)),
            "reference_range: t_span must be two finite times (t0, t1) with t0 < t1, got "
            "[5.0, 1.0]",
        ),
        (
            lambda: reference_range(SpeedingLine(), t_span=(0.0, np.inf)),
            "reference_range: t_span must be two finite times",
        ),
        (
            lambda: reference_range(Lemniscate(), samples=10),
            "reference_range: samples must be an integer >= 1001, got 10",
        ),
        (
            lambda: reference_range(Lemniscate(), samples=2.5),
            "reference_range: samples must be a positive integer",
        ),
        (
            lambda: reference_range(Lemniscate(), safety=0.5),
            "reference_range: safety must be a factor >= 1, got 0.5",
        ),
        (
            lambda: reference_range("circle"),
            "reference_range: reference must be a Reference (StraightLine, Circle, ... or a "
            "subclass of your own), got str",
        ),
        (
            lambda: reference_range(SpeedingLine(v0=0.0), t_span=(0.0, 1.0)),
            "SpeedingLine has zero speed at t=0: its heading is undefined",
        ),
    ],
)
def test_reference_range_bad_arguments_are_one_line(call, message):
    with pytest.raises(DimensionError) as e:
        call()
    text = str(e.value)
    assert "\n" not in text
    assert text.startswith(message) or message in text, text


# ---------------------------------------------------------------------- the design's domain
def _design(ref: Reference, delta: float = 0.5, e_max=(1.0, 1.0, 1.0)):
    rr = reference_range(ref)
    m = tracking_model(
        rr, dt=0.1, e_max=e_max, omega_bounds=(rr.omega_min - delta, rr.omega_max + delta)
    )
    return m, design_tracking_ic(m, N=5, directions=60)


@pytest.fixture(scope="module")
def circle_design():
    """A circle design built for v_r = 0.5 (radius 2)."""
    return _design(Circle(radius=2.0, speed=0.5))


@pytest.fixture(scope="module")
def line_design():
    return _design(StraightLine(speed=1.0))


def _start(ref: Reference, design, scale: float = 0.9) -> Array:
    return pose_from_error(ref.sample(0.0).pose[0], scale * design.C_N.vertices[0])


def _refused(call) -> str:
    with pytest.raises(DimensionError) as e:
        call()
    text = str(e.value)
    assert "\n" not in text, text
    assert text.startswith("simulate_tracking: outside the design's domain: "), text
    assert text.endswith("pass check_domain=False to run without the design's guarantee"), text
    return text


@pytest.mark.parametrize("speed", [0.8, 0.55])
def test_a_circle_design_for_v_r_0_5_refuses_a_faster_circle(circle_design, speed):
    m, d = circle_design
    ref = Circle(radius=2.0, speed=speed)
    text = _refused(
        lambda: simulate_tracking(
            InterpolationControl.from_design(d), ref, _start(ref, d), 100, 0.1, model=m
        )
    )
    assert f"its speed v_r reaches {speed:g} m/s, outside the design's [0.5, 0.5] m/s" in text
    assert "turn rate omega_r reaches" in text
    assert "build the model for this reference with tracking_model(reference_range(" in text


@pytest.mark.parametrize("dt", [0.2, 0.3])
def test_a_model_built_at_dt_0_1_refuses_another_sampling_time(circle_design, dt):
    m, d = circle_design
    ref = Circle(radius=2.0, speed=0.5)
    text = _refused(
        lambda: simulate_tracking(
            InterpolationControl.from_design(d), ref, _start(ref, d), 50, dt, model=m
        )
    )
    assert f"dt = {dt:g} s is not the design's sampling time 0.1 s" in text
    fix = f"simulate at dt = 0.1, or build the model at this dt with tracking_model(..., dt={dt:g})"
    assert fix in text
    assert "(also:" not in text  # the reference itself is inside the design's range


def test_a_line_design_refuses_the_circle(line_design):
    m, d = line_design
    same_speed = Circle(radius=4.0, speed=1.0)  # omega_r 0.25, the line's speed
    text = _refused(
        lambda: simulate_tracking(
            InterpolationControl.from_design(d),
            same_speed,
            _start(same_speed, d),
            100,
            0.1,
            model=m,
        )
    )
    assert "its turn rate omega_r reaches 0.25 rad/s, outside the design's [0, 0] rad/s" in text
    circle = Circle(radius=2.0, speed=0.5)
    text = _refused(
        lambda: simulate_tracking(
            InterpolationControl.from_design(d), circle, _start(circle, d), 100, 0.1, model=m
        )
    )
    assert "its speed v_r drops to 0.5 m/s, outside the design's [1, 1] m/s" in text
    assert "(also: its turn rate omega_r reaches 0.25 rad/s" in text


def test_opting_out_runs_and_states_the_loss_of_the_guarantee(circle_design):
    m, d = circle_design
    ref = Circle(radius=2.0, speed=0.8)
    tr = simulate_tracking(
        InterpolationControl.from_design(d),
        ref,
        _start(ref, d),
        60,
        0.1,
        model=m,
        check_domain=False,
        on_infeasible="stop",
    )
    assert tr.domain_ok is False
    assert tr.domain_note.startswith(
        "check_domain=False: the design's guarantee does not hold for this run: the reference "
        "Circle(radius=2.0, speed=0.8"
    )
    assert "its speed v_r reaches 0.8 m/s" in tr.domain_note
    assert "leaves the design's range first at step 0 (t = 0 s)" in tr.domain_note
    assert "\n" not in tr.domain_note
    # another dt, opted out
    ok = Circle(radius=2.0, speed=0.5)
    tr = simulate_tracking(
        InterpolationControl.from_design(d),
        ok,
        _start(ok, d),
        20,
        0.2,
        model=m,
        check_domain=False,
        on_infeasible="stop",
    )
    assert (
        tr.domain_ok is False and "dt = 0.2 s is not the design's sampling time" in tr.domain_note
    )


def test_inside_the_domain_the_run_is_unchanged_and_says_so(circle_design):
    m, d = circle_design
    ref = Circle(radius=2.0, speed=0.5)
    runs = [
        simulate_tracking(
            InterpolationControl.from_design(d),
            ref,
            _start(ref, d),
            80,
            0.1,
            model=m,
            check_domain=flag,
        )
        for flag in (True, False)
    ]
    for tr in runs:
        assert tr.domain_ok is True and tr.domain_note == ""
    a, b = runs
    for f in ("t", "state", "error", "u", "reference", "c"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert a.status == b.status


class _FeedForward:
    """A controller that adds nothing to the reference's feed-forward (u = 0)."""

    def control(self, e: Array) -> SimpleNamespace:
        return SimpleNamespace(u=np.zeros(2), solve_time=0.0, status="optimal")


def test_a_user_reference_design_is_accepted_on_its_reference():
    """A design from reference_range of a user reference (one period, 20 s) accepts runs on
    it, longer than the period too; a faster version of it is refused."""
    ref = VaryingCircle(radius=2.0, speed=0.5, swing=0.1, swing_period=20.0)
    rr = reference_range(ref)
    m = tracking_model(rr, dt=0.1, e_max=(0.5, 0.5, 0.5), omega_bounds=(0.0, 0.5))
    for steps in (50, 400):
        tr = simulate_tracking(_FeedForward(), ref, ref.sample(0.0).pose[0], steps, 0.1, model=m)
        assert tr.domain_ok is True and tr.domain_note == ""
    faster = dataclasses.replace(ref, swing=0.12)
    text = _refused(
        lambda: simulate_tracking(_FeedForward(), faster, [0.0, -2.0, 0.0], 50, 0.1, model=m)
    )
    assert "VaryingCircle(radius=2.0, speed=0.5" in text and "its speed v_r reaches 0.62" in text


def test_a_user_reference_beyond_its_design_interval_is_refused():
    """A design over t in [0, 10] s of a line that speeds up is refused on a 30 s run, and
    accepted on a 9 s one."""
    ref = SpeedingLine(v0=0.5, acc=0.02)
    rr = reference_range(ref, t_span=(0.0, 10.0))
    m = tracking_model(rr, dt=0.1, omega_bounds=(-0.5, 0.5))
    tr = simulate_tracking(_FeedForward(), ref, [0.0, 0.0, 0.0], 89, 0.1, model=m)
    assert tr.domain_ok is True
    text = _refused(
        lambda: simulate_tracking(_FeedForward(), ref, [0.0, 0.0, 0.0], 300, 0.1, model=m)
    )
    assert "over t in [0, 30.1] s: its speed v_r reaches 1.102 m/s, outside the design's" in text
    assert "tracking_model(reference_range(reference, t_span=(0, 30.1)), ...)" in text


def test_without_a_model_there_is_no_domain(line_design):
    from icmpc.control import LQR

    tr = simulate_tracking(LQR(np.array([[-1.0, -1.5]])), StraightLine(), [0, 0.1, 0], 5, 0.1)
    assert tr.domain_ok is None and tr.domain_note == ""


def test_check_domain_must_be_a_bool(circle_design):
    m, d = circle_design
    ref = Circle(radius=2.0, speed=0.5)
    with pytest.raises(
        DimensionError, match=r"^simulate_tracking: check_domain must be True or False, got 'no'$"
    ):
        simulate_tracking(
            InterpolationControl.from_design(d),
            ref,
            _start(ref, d),
            5,
            0.1,
            model=m,
            check_domain="no",
        )


# ---------------------------------------------------------------------- TrackingMPC's window
def _tracking_mpc(design, prediction: str = "frozen", **kw):
    from icmpc.control import TrackingMPC

    m, d = design
    return TrackingMPC(m, [1.0, 1.0, 0.5], [0.1, 0.1], 5, d.Omega, prediction=prediction, **kw)


@pytest.mark.parametrize("prediction", ["frozen", "time-varying"])
def test_tracking_mpc_refuses_a_window_outside_its_design(line_design, prediction):
    """A line design's MPC called with the circle's window (turn rate 0.25 rad/s, outside the
    design's [0, 0]): one DimensionError line, from control and from is_feasible; with
    check_domain=False it solves (and the window's QP is the same as without the check)."""
    mpc = _tracking_mpc(line_design, prediction)
    win = Circle(radius=4.0, speed=1.0).sample(0.1 * np.arange(7))
    e = np.array([0.05, -0.05, 0.02])
    for call in (lambda: mpc.control(e, win), lambda: mpc.is_feasible(e, win)):
        with pytest.raises(DimensionError) as err:
            call()
        text = str(err.value)
        assert "\n" not in text, text
        assert text.startswith("TrackingMPC: the reference window is outside the design's "), text
        assert "its turn rate omega_r reaches 0.25 rad/s, outside the design's [0, 0] rad/s" in text
        assert text.endswith("pass check_domain=False to run without the design's guarantee")
    free = _tracking_mpc(line_design, prediction, check_domain=False)
    r = free.control(e, win)
    assert r.status in ("optimal", "feasible") and np.all(np.isfinite(r.u))
    # the design's own reference: accepted, the same input as without the check
    own = StraightLine(speed=1.0).sample(0.1 * np.arange(7))
    np.testing.assert_array_equal(mpc.control(e, own).u, free.control(e, own).u)


def test_tracking_mpc_takes_the_held_reference_of_freeze(circle_design):
    """simulate_tracking's on_infeasible='freeze' holds the reference (zero speed and turn
    rate, outside every design): the MPC takes that window (the run's ``frozen`` flags say
    where the guarantee was given up)."""
    from icmpc.simulate import _frozen

    mpc = _tracking_mpc(circle_design)
    held = _frozen(Circle(radius=2.0, speed=0.5).sample(0.1 * np.arange(7)), 7)
    r = mpc.control(np.array([0.05, -0.05, 0.02]), held)
    assert r.status in ("optimal", "feasible")


def test_a_frozen_reference_of_your_own_is_sampled_once_per_run_length():
    """The domain check of a reference of your own samples its range densely (about 0.1 s,
    more than a closed loop): a frozen dataclass reference is sampled once per (reference,
    run length, design) and the kept range is the one a fresh sampling gives."""
    from icmpc.models import reference_range
    from icmpc.references import VaryingSpeedCircle
    from icmpc.simulate import _kept_range, _range_over, _sampled_range_over

    ref = VaryingSpeedCircle(radius=2.0, speed=0.5, speed_amplitude=0.1, speed_period=20.0)
    design = reference_range(ref)
    _kept_range.cache_clear()
    first = _range_over(ref, 17.0, design)
    again = _range_over(VaryingSpeedCircle(2.0, 0.5, 0.1, 20.0), 17.0, design)  # equal value
    info = _kept_range.cache_info()
    assert (info.misses, info.hits) == (1, 1)
    assert first == again == _sampled_range_over(ref, 17.0, design)
    _range_over(ref, 3.0, design)  # another run length: sampled anew
    assert _kept_range.cache_info().misses == 2
