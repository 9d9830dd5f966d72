"""The robot-frame tracking error model of the tracking IC: its polytopic (LPV) embedding is
sound for the exact unicycle step on every reference.

Soundness (issue 7): for 10^5 random (e, u, reference time) per reference, with e in X and u
in U, the error after one exact unicycle step (robot and reference integrated exactly, the
error recomputed from the poses) lies in conv{A_i e + B_i u} + W. The membership is shown
constructively: the convex weights of the four corner systems come from the sample's own
turn rate and sigma = v_r sin(e3)/e3, and the remainder must lie in the box W."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from icmpc import DimensionError
from icmpc.models import (
    reference_range,
    robot_frame_error,
    tracking_model,
    unicycle_step,
)
from icmpc.references import Circle, FigureEight, Sinusoid, StraightLine

REFERENCES = {
    "line": (StraightLine(speed=1.0), (-0.5, 0.5)),
    "circle": (Circle(radius=2.0, speed=0.5), (-0.25, 0.75)),
    "figure_eight": (FigureEight(size=2.0, period=40.0), (-1.0, 1.0)),
    "sinusoid": (Sinusoid(speed=0.5, amplitude=1.0, wavelength=10.0), (-0.8, 0.8)),
}


def step_arc(pose: np.ndarray, v: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """The exact unicycle step for rows of poses (the arc of a circle), written here."""
    h = 0.5 * w * dt
    chord = v * dt * np.sinc(h / np.pi)
    return np.column_stack(
        [
            pose[:, 0] + chord * np.cos(pose[:, 2] + h),
            pose[:, 1] + chord * np.sin(pose[:, 2] + h),
            pose[:, 2] + w * dt,
        ]
    )


def test_vectorized_step_is_unicycle_step():
    rng = np.random.default_rng(0)
    P = rng.normal(size=(20, 3))
    v, w = rng.uniform(0, 2, 20), rng.uniform(-1, 1, 20)
    ours = step_arc(P, v, w, 0.1)
    for k in range(20):
        np.testing.assert_allclose(ours[k], unicycle_step(P[k], [v[k], w[k]], 0.1), atol=1e-14)


def test_robot_frame_error_definition():
    # robot at the origin heading +y; reference at (1, 2) heading 0: e1 = y_r, e2 = -x_r
    e = robot_frame_error([0.0, 0.0, np.pi / 2], [1.0, 2.0, 0.0])
    np.testing.assert_allclose(e, [2.0, -1.0, -np.pi / 2], atol=1e-15)


@pytest.mark.parametrize("name", list(REFERENCES))
def test_embedding_is_sound_for_the_exact_unicycle_step(name):
    ref, omega_bounds = REFERENCES[name]
    rr = reference_range(ref)
    m = tracking_model(
        rr, dt=0.1, e_max=(1.0, 1.0, 1.0), v_bounds=(0.0, 2.0), omega_bounds=omega_bounds
    )
    rng = np.random.default_rng(1)
    K = 100_000
    lo, hi = m.U.vertices.min(axis=0), m.U.vertices.max(axis=0)
    e = rng.uniform(-m.e_max, m.e_max, size=(K, 3))
    e[:8, 2] = [1, -1, 1, -1, 1, -1, 1, -1]  # the corners of the heading range too
    u = rng.uniform(lo, hi, size=(K, 2))
    u[:4] = [lo, hi, [lo[0], hi[1]], [hi[0], lo[1]]]
    period = 40.0 if name == "figure_eight" else 20.0
    t = rng.uniform(0, period, size=K)
    r0, r1 = ref.sample(t), ref.sample(t + m.dt)
    # the robot's pose from the error: theta = theta_r - e3, p = p_r - R(theta) [e1, e2]
    th = r0.theta - e[:, 2]
    c, s = np.cos(th), np.sin(th)
    pose = np.column_stack(
        [r0.x - (c * e[:, 0] - s * e[:, 1]), r0.y - (s * e[:, 0] + c * e[:, 1]), th]
    )
    np.testing.assert_allclose(robot_frame_error(pose, r0.pose), e, atol=1e-12)
    v = r0.v * np.cos(e[:, 2]) - u[:, 0]
    w = r0.omega - u[:, 1]
    assert np.all((v >= m.v_bounds[0] - 1e-12) & (v <= m.v_bounds[1] + 1e-12))
    assert np.all((w >= m.omega_bounds[0] - 1e-12) & (w <= m.omega_bounds[1] + 1e-12))
    e_next = robot_frame_error(step_arc(pose, v, w, m.dt), r1.pose)
    sigma = r0.v * np.sinc(e[:, 2] / np.pi)
    alpha = m.weights(w, sigma)
    assert np.all(alpha >= -1e-12) and np.allclose(alpha.sum(axis=1), 1.0)
    pred = sum(alpha[:, [i]] * (e @ m.A[i].T + u @ m.B[i].T) for i in range(4))
    excess = np.abs(e_next - pred) - m.w_max
    assert excess.max() <= 1e-9, (name, excess.max(axis=0), m.w_max)
    # and W is not wildly loose: the samples reach a good part of it in e1 and e2
    reach = np.abs(e_next - pred).max(axis=0)[:2] / m.w_max[:2]
    assert np.all(reach > 0.3), reach


def test_tightened_inputs_keep_v_and_omega_in_their_bounds():
    m = tracking_model(reference_range(Circle(radius=2.0, speed=0.5)), omega_bounds=(-0.25, 0.75))
    for u in m.U.vertices:
        for e3 in (-1.0, 0.0, 1.0):
            v, w = m.plant_inputs([0, 0, e3], 0.5, 0.25, u)
            assert -1e-12 <= v <= 2 + 1e-12 and -0.25 - 1e-12 <= w <= 0.75 + 1e-12
            np.testing.assert_allclose(m.transformed_inputs([0, 0, e3], 0.5, 0.25, v, w), u)


@settings(max_examples=30, deadline=None)
@given(
    v=st.floats(0.2, 1.5),
    r=st.floats(1.0, 10.0),
    dt=st.floats(0.02, 0.2),
)
def test_circle_range_is_exact_and_w_shrinks_with_dt(v, r, dt):
    rr = reference_range(Circle(radius=r, speed=v))
    assert rr.v_min == rr.v_max == pytest.approx(v) and rr.omega_min == pytest.approx(v / r)
    wm = v / r
    m1 = tracking_model(rr, dt=dt, v_bounds=(0.0, 2.0), omega_bounds=(wm - 0.5, wm + 0.5))
    m2 = tracking_model(rr, dt=dt / 2, v_bounds=(0.0, 2.0), omega_bounds=(wm - 0.5, wm + 0.5))
    assert np.all(m2.w_max[:2] < m1.w_max[:2])  # the remainder is O(dt^2)
    assert m1.w_max[2] <= 1e-11  # exact heading step (constant turn rate): rounding floor only


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"e_max": (1.0, 1.0, 2.0)}, "below pi/2"),
        ({"e_max": (1.0, -1.0, 1.0)}, "3 positive numbers"),
        ({"v_bounds": (0.0, 0.9)}, "no room for feedback: u1"),
        ({"omega_bounds": (0.1, 0.5)}, "no room for feedback: u2"),
        ({"v_bounds": (2.0, 0.0)}, "bad input bounds"),
        ({"dt": -0.1}, "sampling time"),
    ],
)
def test_bad_model_arguments(kw, match):
    rr = reference_range(StraightLine(speed=1.0))
    with pytest.raises(DimensionError, match=match):
        tracking_model(rr, **kw)


@settings(max_examples=300, deadline=None)
@given(
    pose=st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    ref=st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    v=st.floats(0, 3),
    w=st.one_of(st.just(0.0), st.floats(-3, 3), st.floats(-1e-12, 1e-12)),
)
def test_one_pose_paths_equal_the_array_formulas_bit_for_bit(pose, ref, v, w):
    """The scalar fast paths of a closed loop's step: unicycle_step equals the array
    formula with np.sinc, and robot_frame_error of one pose equals its batched path (rows),
    bit for bit (so results files do not move), including omega = 0 and tiny omega."""
    p, r = np.array(pose), np.array(ref)
    h = 0.5 * w * 0.1
    s = v * 0.1 * np.sinc(h / np.pi)
    arrays = np.array([p[0] + s * np.cos(p[2] + h), p[1] + s * np.sin(p[2] + h), p[2] + w * 0.1])
    assert np.array_equal(unicycle_step(p, [v, w], 0.1), arrays)
    assert np.array_equal(robot_frame_error(p, r), robot_frame_error(p[None], r[None])[0])


def test_one_pose_paths_check_their_inputs():
    with pytest.raises(DimensionError, match="expects a pose"):
        unicycle_step([0.0, 0.0], [1.0, 0.0], 0.1)
    with pytest.raises(DimensionError, match="sampling time"):
        unicycle_step([0.0, 0.0, 0.0], [1.0, 0.0], float("nan"))
    with np.errstate(invalid="ignore"):  # not finite: the array path, NaN out, no exception
        assert np.isnan(robot_frame_error([0.0, 0.0, np.inf], [1.0, 1.0, 1.0])).all()
