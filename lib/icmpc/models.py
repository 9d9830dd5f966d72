r"""Models of the report.

- The unicycle (1.2) with exact integration over a sampling interval, and the wheel speeds
  (1.1) with the corrected relation :math:`\omega = (v_r - v_l)/L` (DESIGN.md errata).
- The straight-line tracking-error model (1.4)–(1.5) and its polytopic uncertain version
  (1.11)–(1.12). The state is :math:`x = [e_1, e_2] = [y, \theta]` (lateral error and heading
  error), the input :math:`u = \omega`.
- The linearized tracking-error model (2.3)–(2.4) with the corrected Jacobians.

Error frame. The tracking error of Section 2 is the seed's *world-frame* error
:math:`\bar\xi = \xi - \xi_r = [x - x_r, y - y_r, \theta - \theta_r]` (the heading
difference wrapped to :math:`(-\pi, \pi]`); the input error is :math:`\bar u = u - u_r`.
The robot-frame error of the literature (Kanayama et al., 1990) is the option
``MPC(..., frame="robot")`` (:func:`icmpc.control.mpc.robot_frame_model`).

Sampling time. The report never states :math:`\Delta t`. Its initial state
:math:`x_0 = [-5, 4.2]` (Section 1.2.2) lies outside the maximal controlled invariant set for
:math:`\Delta t = 1` and inside it only for :math:`\Delta t \lesssim 0.56`: from heading 4.2 the
lateral error grows by about :math:`4.2^2/2 + 2.1\,\Delta t` while :math:`|\omega| \le 1` turns
the heading back, and the budget from :math:`y = -5` to :math:`y = 5` is 10. We take
:data:`DEFAULT_DT` = 0.1 s: well inside that range (x0 has a clear margin), fine enough to
resolve the closed-loop transients of the report's figures, and the value at which the set
benchmarks are stated.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._check import as_float_array, positive_float, positive_int, real_float, show
from .errors import DimensionError
from .polytope import Polytope
from .references import Circle, FigureEight, Reference, Sinusoid, StraightLine

__all__ = [
    "DEFAULT_DT",
    "RANGE_SAFETY",
    "ReferenceRange",
    "TrackingModel",
    "body_velocity",
    "line_error",
    "polytopic_error_model",
    "pose_from_error",
    "reference_range",
    "robot_frame_error",
    "seed_constraints",
    "straight_line_error_model",
    "tracking_error_jacobians",
    "tracking_error_model",
    "tracking_error_prediction",
    "tracking_model",
    "unicycle_rhs",
    "unicycle_step",
    "wheel_speeds",
    "wrap_angle",
]

Array = NDArray[np.float64]

#: default sampling time [s] (see the module docstring for why)
DEFAULT_DT = 0.1


def _check_dt(dt: float) -> None:
    if not np.isfinite(dt) or dt <= 0:
        raise DimensionError(f"the sampling time dt must be a finite positive number, got {dt}")


def straight_line_error_model(v: float = 1.0, dt: float = DEFAULT_DT) -> tuple[Array, Array]:
    r"""Euler discretization (1.5) of the error model (1.4):

    .. math::

        A = I + \Delta t \begin{bmatrix} 0 & v \\ 0 & 0 \end{bmatrix}, \qquad
        B = \Delta t \begin{bmatrix} 0 \\ 1 \end{bmatrix}.
    """
    _check_dt(dt)
    if not np.isfinite(v):
        raise DimensionError(f"the speed v must be finite, got {v}")
    A = np.array([[1.0, dt * v], [0.0, 1.0]])
    B = np.array([[0.0], [dt]])
    return A, B


def polytopic_error_model(
    v_min: float = 0.8, v_max: float = 1.0, dt: float = DEFAULT_DT
) -> tuple[list[Array], list[Array]]:
    r"""Vertex systems (1.12) of the error model for :math:`v \in [v_{min}, v_{max}]`:
    :math:`A_1 = A(v_{min}), A_2 = A(v_{max})`, :math:`B_1 = B_2 = B`. (The report's printed
    :math:`A_1, A_2` of Section 1.3.2 are an erratum: their second row must be [0, 1].)"""
    if not v_min <= v_max:
        raise DimensionError(f"need v_min <= v_max, got v_min={v_min}, v_max={v_max}")
    A1, B = straight_line_error_model(v_min, dt)
    A2, _ = straight_line_error_model(v_max, dt)
    return [A1, A2], [B, B.copy()]


def seed_constraints(x_max: float = 5.0, u_max: float = 1.0) -> tuple[Polytope, Polytope]:
    """The report's constraints |x_i| <= 5 (X) and |u| <= 1 (U), Section 1.2.2."""
    if x_max <= 0 or u_max <= 0:
        raise DimensionError(f"x_max and u_max must be positive, got {x_max}, {u_max}")
    return (
        Polytope.from_box([-x_max, -x_max], [x_max, x_max]),
        Polytope.from_box([-u_max], [u_max]),
    )


# ---------------------------------------------------------------------- the unicycle
_TWO_PI = 2.0 * math.pi


def wrap_angle(a: ArrayLike) -> Array:
    """Angles wrapped to (-pi, pi]."""
    a_ = np.asarray(a, dtype=float)
    return np.asarray(np.pi - np.mod(np.pi - a_, 2.0 * np.pi))


def wheel_speeds(v: float, omega: float, L: float) -> tuple[float, float]:
    r"""Left and right wheel speeds for body speed v and turn rate omega, wheel base L:
    :math:`v_l = v - \omega L/2,\ v_r = v + \omega L/2` (inverse of (1.1), corrected)."""
    if not L > 0:
        raise DimensionError(f"the wheel base L must be positive, got {L}")
    return v - omega * L / 2.0, v + omega * L / 2.0


def body_velocity(v_l: float, v_r: float, L: float) -> tuple[float, float]:
    r"""(1.1), corrected: :math:`v = (v_l + v_r)/2`, :math:`\omega = (v_r - v_l)/L`.

    The seed prints :math:`\omega = (v_l - v_r)/2`: no wheel base, and a sign that makes a
    faster right wheel turn the robot clockwise, against (1.2)'s counter-clockwise
    :math:`\theta`."""
    if not L > 0:
        raise DimensionError(f"the wheel base L must be positive, got {L}")
    return (v_l + v_r) / 2.0, (v_r - v_l) / L


def unicycle_rhs(state: ArrayLike, u: ArrayLike) -> Array:
    r"""Right-hand side of (1.2): :math:`[v\cos\theta, v\sin\theta, \omega]`."""
    x = np.asarray(state, dtype=float)
    v, w = np.asarray(u, dtype=float)
    return np.array([v * np.cos(x[2]), v * np.sin(x[2]), w])


def unicycle_step(state: ArrayLike, u: ArrayLike, dt: float) -> Array:
    r"""Exact solution of (1.2) over ``dt`` for constant :math:`u = (v, \omega)`.

    With :math:`h = \omega\,\Delta t / 2`,

    .. math::

        x^+ = x + v\Delta t\,\mathrm{sinc}(h)\cos(\theta + h), \quad
        y^+ = y + v\Delta t\,\mathrm{sinc}(h)\sin(\theta + h), \quad
        \theta^+ = \theta + \omega\Delta t,

    :math:`\mathrm{sinc}(h) = \sin h / h`: the arc of a circle, and a straight segment in the
    limit :math:`\omega \to 0` (no division by zero: ``np.sinc`` is analytic there).

    Computed in scalar floats, the same operations as ``np.sinc`` (its argument replaced by
    1e-20 at 0): a closed loop calls this once per step, where array overhead would cost more
    than the arithmetic."""
    if not (math.isfinite(dt) and dt > 0):
        _check_dt(dt)
    x_, u_ = np.asarray(state, dtype=float), np.asarray(u, dtype=float)
    if x_.shape != (3,) or u_.shape != (2,):
        raise DimensionError(
            f"unicycle_step expects a pose (x, y, theta) and an input (v, omega), got shapes "
            f"{x_.shape} and {u_.shape}"
        )
    (x0, y0, th), (v, w) = x_.tolist(), u_.tolist()
    h = 0.5 * w * dt
    z = math.pi * (h / math.pi if h != 0.0 else 1.0e-20)
    s = v * dt * (math.sin(z) / z)
    return np.array([x0 + s * math.cos(th + h), y0 + s * math.sin(th + h), th + w * dt])


def line_error(state: ArrayLike, point: ArrayLike, heading: float) -> Array:
    r"""Error of Section 1.4.2 with respect to a straight line through ``point`` with angle
    ``heading``: :math:`[e_1, e_2]` = [signed lateral distance, wrapped heading error]. For the
    x axis this is :math:`[y, \theta]`, the state of (1.4)."""
    x = np.asarray(state, dtype=float)
    p = np.asarray(point, dtype=float)
    c, s = np.cos(heading), np.sin(heading)
    e1 = -s * (x[0] - p[0]) + c * (x[1] - p[1])
    return np.array([e1, float(wrap_angle(x[2] - heading))])


# ---------------------------------------------------------------------- linearized (2.3)-(2.4)
def tracking_error_jacobians(theta_r: float, v_r: float) -> tuple[Array, Array]:
    r"""Jacobians of (1.2) at a reference point (eq. (2.3), corrected):

    .. math::

        \frac{\partial f}{\partial \xi} = \begin{bmatrix} 0 & 0 & -v_r\sin\theta_r \\
        0 & 0 & v_r\cos\theta_r \\ 0 & 0 & 0 \end{bmatrix}, \qquad
        \frac{\partial f}{\partial u} = \begin{bmatrix} \cos\theta_r & 0 \\
        \sin\theta_r & 0 \\ 0 & 1 \end{bmatrix}.

    The seed's (2.3) has :math:`-v_r\cos\theta_r` in the second row and sin/cos swapped in
    the input matrix (DESIGN.md errata)."""
    c, s = np.cos(theta_r), np.sin(theta_r)
    Ac = np.array([[0.0, 0.0, -v_r * s], [0.0, 0.0, v_r * c], [0.0, 0.0, 0.0]])
    Bc = np.array([[c, 0.0], [s, 0.0], [0.0, 1.0]])
    return Ac, Bc


def tracking_error_model(theta_r: ArrayLike, v_r: ArrayLike, dt: float) -> tuple[Array, Array]:
    r"""Euler discretization (2.4) along reference samples: :math:`A_k = I + \Delta t\,
    \partial f/\partial \xi`, :math:`B_k = \Delta t\,\partial f/\partial u`.

    ``theta_r`` and ``v_r`` are scalars or arrays of K samples; returns arrays of shape
    (K, 3, 3) and (K, 3, 2) (or (3, 3) and (3, 2) for scalars)."""
    _check_dt(dt)
    th = np.asarray(theta_r, dtype=float)
    vr = np.asarray(v_r, dtype=float)
    scalar = th.ndim == 0
    th, vr = np.broadcast_arrays(np.atleast_1d(th), np.atleast_1d(vr))
    c, s = np.cos(th), np.sin(th)
    K = th.shape[0]
    A = np.zeros((K, 3, 3))
    A[:, 0, 0] = A[:, 1, 1] = A[:, 2, 2] = 1.0
    A[:, 0, 2] = -dt * vr * s
    A[:, 1, 2] = dt * vr * c
    B = np.zeros((K, 3, 2))
    B[:, 0, 0] = dt * c
    B[:, 1, 0] = dt * s
    B[:, 2, 1] = dt
    if scalar:
        return A[0], B[0]
    return A, B


def tracking_error_prediction(theta_r: ArrayLike, v_r: ArrayLike, dt: float) -> tuple[Array, Array]:
    r"""Prediction matrices :math:`[e_1; \dots; e_N] = \Phi e_0 + \Gamma \bar{\mathbf u}` of the
    time-varying model (2.4) along N reference samples, in closed form.

    :math:`A_t = I + M_t` with :math:`M_t` nonzero only in the heading column of the position
    rows (:math:`a_t = -\Delta t v_t \sin\theta_t`, :math:`b_t = \Delta t v_t \cos\theta_t`), so
    :math:`M_s M_t = 0` and :math:`A_{t-1} \cdots A_j = I + \sum_{l=j}^{t-1} M_l`. With the
    cumulative sums :math:`S^a_t, S^b_t`,

    .. math::

        \Phi_t = I + S_t, \qquad \Gamma_{t,j} = B_j + \begin{bmatrix} 0 & \Delta t (S^a_t -
        S^a_j) \\ 0 & \Delta t (S^b_t - S^b_j) \\ 0 & 0 \end{bmatrix} \quad (j \le t),

    (row block t holds :math:`e_{t+1}`; :math:`S_t = \sum_{l \le t} M_l`). Equal to the
    generic :func:`icmpc.control.condense_loop` of :func:`tracking_error_model`; written out
    because the per-step MPC time is dominated by this construction."""
    _check_dt(dt)
    th = np.atleast_1d(np.asarray(theta_r, dtype=float))
    N = th.shape[0]
    c, s = np.cos(th), np.sin(th)
    dv = dt * np.asarray(v_r, dtype=float)
    Sa = np.cumsum(-dv * s)
    Sb = np.cumsum(dv * c)
    Phi = np.zeros((N, 3, 3))
    Phi[:, _DIAG3, _DIAG3] = 1.0
    Phi[:, 0, 2] = Sa
    Phi[:, 1, 2] = Sb
    low = _tril(N)
    G = np.zeros((N, 3, N, 2))
    np.multiply(dt * c, low, out=G[:, 0, :, 0])
    np.multiply(dt * s, low, out=G[:, 1, :, 0])
    np.multiply(dt, low, out=G[:, 2, :, 1])
    np.multiply(np.subtract.outer(Sa, Sa), dt * low, out=G[:, 0, :, 1])
    np.multiply(np.subtract.outer(Sb, Sb), dt * low, out=G[:, 1, :, 1])
    return Phi.reshape(3 * N, 3), G.reshape(3 * N, 2 * N)


_DIAG3 = np.arange(3)


@functools.lru_cache(maxsize=16)
def _tril(N: int) -> Array:
    low = np.tril(np.ones((N, N)))
    low.setflags(write=False)
    return low


# ---------------------------------------------------------------------- robot-frame error (IC)
def robot_frame_error(pose: ArrayLike, ref_pose: ArrayLike) -> Array:
    r"""The robot-frame tracking error (Kanayama et al., 1990) of poses (rows) against
    reference poses:

    .. math::

        e_1 = \cos\theta\,(x_r - x) + \sin\theta\,(y_r - y), \quad
        e_2 = -\sin\theta\,(x_r - x) + \cos\theta\,(y_r - y), \quad
        e_3 = \theta_r - \theta

    (along-track, lateral, heading; :math:`e_3` wrapped to :math:`(-\pi, \pi]`). Works on one
    pose (shape (3,)) or on K poses (shape (K, 3))."""
    p = np.asarray(pose, dtype=float)
    r = np.asarray(ref_pose, dtype=float)
    if p.shape == (3,) and r.shape == (3,):  # one pose (a closed loop's step): scalar floats
        (x, y, th), (xr, yr, thr) = p.tolist(), r.tolist()
        if math.isfinite(x + y + th + xr + yr + thr):  # the same operations as below
            dx, dy = xr - x, yr - y
            c, s = math.cos(th), math.sin(th)
            return np.array(
                [c * dx + s * dy, -s * dx + c * dy, math.pi - (math.pi - (thr - th)) % _TWO_PI]
            )
    if p.shape[-1:] != (3,) or r.shape[-1:] != (3,):
        raise DimensionError(
            f"robot_frame_error expects poses (x, y, theta), got shapes {p.shape} and {r.shape}"
        )
    dx, dy = r[..., 0] - p[..., 0], r[..., 1] - p[..., 1]
    c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(r[..., 2] - p[..., 2])], -1)


def pose_from_error(ref_pose: ArrayLike, e: ArrayLike) -> Array:
    r"""The robot pose whose robot-frame error (:func:`robot_frame_error`) against
    ``ref_pose`` is e: :math:`\theta = \theta_r - e_3`,
    :math:`p = p_r - R(\theta)\,[e_1, e_2]^T`."""
    r = np.asarray(ref_pose, dtype=float).reshape(-1)
    e_ = np.asarray(e, dtype=float).reshape(-1)
    if r.shape != (3,) or e_.shape != (3,) or not np.all(np.isfinite(np.r_[r, e_])):
        raise DimensionError(
            f"pose_from_error expects a finite pose and error of 3 numbers, got {r} and {e_}"
        )
    th = r[2] - e_[2]
    c, s = np.cos(th), np.sin(th)
    return np.array([r[0] - (c * e_[0] - s * e_[1]), r[1] - (s * e_[0] + c * e_[1]), th])


@dataclass(frozen=True)
class ReferenceRange:
    r"""What a robust tracking design needs of a reference: the ranges of its speed
    :math:`v_r` and turn rate :math:`\omega_r`, and bounds on their rates of change
    :math:`|\dot v_r|`, :math:`|\dot\omega_r|` (zero for the line and the circle)."""

    v_min: float
    v_max: float
    omega_min: float
    omega_max: float
    dv_max: float = 0.0
    domega_max: float = 0.0

    @property
    def omega_mid(self) -> float:
        return 0.5 * (self.omega_min + self.omega_max)

    def outside(self, actual: ReferenceRange, rtol: float = 1e-9) -> list[str]:
        r"""What of ``actual`` (a reference's range) lies outside this one (a design's): one
        phrase per quantity, e.g. ``"its speed v_r reaches 0.8 m/s, outside the design's
        [0.5, 0.5] m/s"``, in the order speed, turn rate, :math:`|\dot v_r|`,
        :math:`|\dot\omega_r|`; empty when ``actual`` lies inside.

        A bound b is exceeded when the value passes it by more than
        ``rtol * max(1, |b|)`` (relative, with an absolute floor for bounds near 0, so that
        rounding in a computed range is not a violation)."""

        def tol(b: float) -> float:
            return rtol * max(1.0, abs(b))

        out: list[str] = []
        for what, unit, (lo, hi), (a_lo, a_hi) in (
            ("speed v_r", "m/s", (self.v_min, self.v_max), (actual.v_min, actual.v_max)),
            (
                "turn rate omega_r",
                "rad/s",
                (self.omega_min, self.omega_max),
                (actual.omega_min, actual.omega_max),
            ),
        ):
            rng = f"[{_num(lo, a_lo)}, {_num(hi, a_hi)}] {unit}"
            if a_hi > hi + tol(hi):
                out.append(
                    f"its {what} reaches {_num(a_hi, hi)} {unit}, outside the design's {rng}"
                )
            elif a_lo < lo - tol(lo):
                out.append(
                    f"its {what} drops to {_num(a_lo, lo)} {unit}, outside the design's {rng}"
                )
        for what, unit, b, a in (
            ("|dv_r/dt|", "m/s^2", self.dv_max, actual.dv_max),
            ("|domega_r/dt|", "rad/s^2", self.domega_max, actual.domega_max),
        ):
            if a > b + tol(b):
                out.append(
                    f"its rate {what} reaches {_num(a, b)} {unit}, above the design's bound "
                    f"{_num(b, a)} {unit}"
                )
        return out


def _num(x: float, other: float) -> str:
    """x for a message: 6 significant digits, more if that would print it equal to
    ``other``."""
    text = f"{x:.6g}"
    return text if text != f"{other:.6g}" else f"{x:.15g}"


#: the safety factor of :func:`reference_range` on a reference of your own: the sampled
#: maximum of a second derivative, times this, is taken as its bound between samples
RANGE_SAFETY = 2.0

_BUILT_IN = (StraightLine, Circle, FigureEight, Sinusoid)


def reference_range(
    reference: Reference,
    samples: int = 200_001,
    t_span: tuple[float, float] | None = None,
    safety: float = RANGE_SAFETY,
) -> ReferenceRange:
    r"""The (v_r, omega_r) ranges of a reference, and bounds on their rates of change.

    Parameters
    ----------
    reference
        Any :class:`~icmpc.references.Reference`: one of the four built-in references or
        a subclass of your own.
    samples
        The number of sample times (an integer >= 1001) where the range is sampled.
    t_span
        The time interval ``(t0, t1)`` [s] the range must cover, for a reference of your
        own; default: one period, ``(0, T)`` with T from its
        :meth:`~icmpc.references.Reference.cycle_time` (an error if it declares none).
        The four built-in references ignore it: their ranges hold on every interval.
    safety
        The safety factor :math:`\kappa \ge 1` of the pad on a reference of your own
        (below).

    Returns
    -------
    ReferenceRange
        ``v_min, v_max, omega_min, omega_max`` and the rate bounds ``dv_max``,
        ``domega_max``.

    Notes
    -----
    **The four built-in references** (these exact classes; a subclass of them is a
    reference of your own). Line and circle: exact (constant speed and turn rate), on
    every interval. Figure eight and sinusoid: over one period, from ``samples`` samples;
    each range is widened by the sampling gap, the sample spacing h times half the largest
    difference quotient of the sampled function (a bound on what the maximum between two
    samples can add, for these smooth periodic references); :math:`\dot v_r`,
    :math:`\dot\omega_r` by central differences with the same widening. Their
    :math:`(v_r, \omega_r)` repeat with that period, so the range holds on every interval.

    **A reference of your own**, on :math:`[t_0, t_1]` sampled at M = ``samples``
    uniform times :math:`t_k` with spacing :math:`h`. At the samples: :math:`v_k`,
    :math:`\omega_k` (:meth:`~icmpc.references.Reference.sample`), the exact
    :math:`\dot v_k = (\dot x\ddot x + \dot y\ddot y)/v` from the derivatives, and by
    second-order differences (``np.gradient``, one-sided at the ends)
    :math:`\dot\omega_k` and the second derivatives :math:`\ddot v_k`,
    :math:`\ddot\omega_k`. For :math:`f \in \{v_r, \omega_r\}` the rate bound is

    .. math::

        D_f = \max_k |\dot f_k| + \kappa\,\frac h2 \max_k |\ddot f_k|,

    and the range is

    .. math::

        \Big[\min_k f_k - \frac h2 D_f,\ \max_k f_k + \frac h2 D_f\Big]

    (``v_min`` clipped at 0). Why: every time of the interval lies within :math:`h/2` of
    a sample, so :math:`|f(t) - f_k| \le (h/2) \sup|\dot f|` and
    :math:`\sup|\dot f| \le \max_k |\dot f_k| + (h/2) \sup|\ddot f|`. These two steps are
    exact; the one estimate is :math:`\sup|\ddot f| \le \kappa \max_k |\ddot f_k|` (with
    the difference quotients :math:`\dot\omega_k` accurate to what the factor leaves).
    So the bound is certified for every reference whose second derivatives of
    :math:`v_r, \omega_r` are resolved by the sampling (their largest value on any gap at
    most :math:`\kappa` times the largest sampled one): true for smooth references whose
    features are long against :math:`h` (at the default 200,001 samples, :math:`h` is
    1/200,000 of the interval). It is not a proof for an arbitrary function (a spike
    narrower than :math:`h` escapes every finite sampling): give more ``samples`` for a
    reference with fast features, or check the range with a denser sampling (the tests
    do, at 10 times the density).

    Raises
    ------
    DimensionError
        For something other than a Reference, bad ``samples``, ``t_span`` or ``safety``,
        a reference of your own without an interval or a period, or a reference whose
        speed vanishes or whose derivatives are not finite on the interval.
    """
    span = _t_span(t_span)
    if type(reference) not in _BUILT_IN:
        return _sampled_range(reference, samples, span, safety)
    if isinstance(reference, StraightLine):
        return ReferenceRange(reference.speed, reference.speed, 0.0, 0.0)
    if isinstance(reference, Circle):
        w = reference.speed / reference.radius
        return ReferenceRange(reference.speed, reference.speed, w, w)
    if isinstance(reference, FigureEight):
        period = reference.period
    elif isinstance(reference, Sinusoid):
        period = reference.wavelength / reference.speed
    else:  # not reached: the four built-in types are handled above
        raise DimensionError(f"reference_range: unexpected reference {type(reference).__name__}")
    if int(samples) != samples or samples < 1001:
        raise DimensionError(f"samples must be an integer >= 1001, got {samples}")
    t = np.linspace(0.0, period, int(samples))
    h = float(t[1] - t[0])
    s = reference.sample(t)

    def widened(f: Array) -> tuple[float, float, Array]:
        d = np.gradient(f, h)
        pad = 0.5 * h * float(np.max(np.abs(d)))
        return float(np.min(f)) - pad, float(np.max(f)) + pad, d

    v_lo, v_hi, dv = widened(s.v)
    w_lo, w_hi, dw = widened(s.omega)
    ddv, ddw = np.gradient(dv, h), np.gradient(dw, h)
    dv_max = float(np.max(np.abs(dv))) + 0.5 * h * float(np.max(np.abs(ddv)))
    dw_max = float(np.max(np.abs(dw))) + 0.5 * h * float(np.max(np.abs(ddw)))
    return ReferenceRange(max(v_lo, 0.0), v_hi, w_lo, w_hi, dv_max, dw_max)


def _t_span(t_span: object) -> tuple[float, float] | None:
    """A checked ``t_span`` of :func:`reference_range`."""
    if t_span is None:
        return None
    a = as_float_array("reference_range", "t_span", t_span, "two finite times (t0, t1)")
    if a.shape != (2,) or not np.all(np.isfinite(a)) or not a[0] < a[1]:
        raise DimensionError(
            f"reference_range: t_span must be two finite times (t0, t1) with t0 < t1, "
            f"got {show(t_span)}"
        )
    return float(a[0]), float(a[1])


def _sampled_range(
    reference: Reference, samples: int, span: tuple[float, float] | None, safety: float
) -> ReferenceRange:
    """:func:`reference_range` of a reference of your own (dense sampling plus a pad)."""
    who = "reference_range"
    if not isinstance(reference, Reference):
        raise DimensionError(
            f"{who}: reference must be a Reference (StraightLine, Circle, ... or a subclass "
            f"of your own), got {type(reference).__name__}"
        )
    name = type(reference).__name__
    n = positive_int(who, "samples", samples)
    if n < 1001:
        raise DimensionError(f"{who}: samples must be an integer >= 1001, got {n}")
    kappa = real_float(who, "safety", safety)
    if not kappa >= 1.0:
        raise DimensionError(f"{who}: safety must be a factor >= 1, got {kappa}")
    if span is None:
        period = reference.cycle_time()
        if period is None:
            raise DimensionError(
                f"{who}: {name} declares no period (its cycle_time() is None): give the "
                "interval the design must cover, e.g. reference_range(ref, t_span=(0.0, 60.0))"
            )
        span = (0.0, positive_float(f"{who}: {name}.cycle_time()", "the period", period))
    t = np.linspace(span[0], span[1], n)
    h = float(np.max(np.diff(t)))
    s = reference.sample(t)  # checks finiteness and a nonzero speed
    with np.errstate(all="ignore"):
        d = [
            np.broadcast_to(np.asarray(a, dtype=float), t.shape) for a in reference._derivatives(t)
        ]
        dv = (d[2] * d[4] + d[3] * d[5]) / s.v
        dw = np.gradient(s.omega, h, edge_order=2)
        ddv = np.gradient(dv, h, edge_order=2)
        ddw = np.gradient(dw, h, edge_order=2)
    if not all(np.all(np.isfinite(a)) for a in (dv, dw, ddv, ddw)):
        raise DimensionError(
            f"{who}: the rates of {name}'s speed or turn rate are not finite on t in "
            f"[{span[0]:.4g}, {span[1]:.4g}]; check its _derivatives or use a shorter interval"
        )

    def bounded(f: Array, df: Array, ddf: Array) -> tuple[float, float, float]:
        rate = float(np.max(np.abs(df))) + kappa * 0.5 * h * float(np.max(np.abs(ddf)))
        pad = 0.5 * h * rate
        return float(np.min(f)) - pad, float(np.max(f)) + pad, rate

    v_lo, v_hi, dv_max = bounded(s.v, dv, ddv)
    w_lo, w_hi, dw_max = bounded(s.omega, dw, ddw)
    return ReferenceRange(max(v_lo, 0.0), v_hi, w_lo, w_hi, dv_max, dw_max)


def _sinc(x: ArrayLike) -> Array:
    """sin(x)/x (unnormalized), analytic at 0."""
    out: Array = np.sinc(np.asarray(x) / np.pi)
    return out


def _max_abs_trig(P: Array, Q: Array, E: float) -> Array:
    r""":math:`\max_{|e| \le E} |P\cos e + Q\sin e|` exactly (E < pi/2): the endpoints, and
    the amplitude :math:`\sqrt{P^2 + Q^2}` where the maximizing angle lies inside."""
    ends = np.maximum(np.abs(P * np.cos(E) + Q * np.sin(E)), np.abs(P * np.cos(E) - Q * np.sin(E)))
    psi = np.arctan2(Q, P)  # P cos e + Q sin e = rho cos(e - psi)
    psi2 = np.where(psi > 0, psi - np.pi, psi + np.pi)  # the other extremum, |.| the same
    inside = (np.abs(psi) <= E) | (np.abs(psi2) <= E)
    return np.where(inside, np.hypot(P, Q), ends)


@dataclass(frozen=True)
class TrackingModel:
    r"""The robot-frame tracking error with both inputs as a polytopic (LPV) model with an
    additive disturbance, sound for the exact unicycle step (the tracking IC).

    Error and exact dynamics (Kanayama et al., 1990), :math:`e = (e_1, e_2, e_3)` of
    :func:`robot_frame_error`:

    .. math::

        \dot e_1 = \omega e_2 - v + v_r\cos e_3, \quad
        \dot e_2 = -\omega e_1 + v_r\sin e_3, \quad \dot e_3 = \omega_r - \omega.

    Inputs by feed-forward transformation: :math:`u_1 = v_r\cos e_3 - v`,
    :math:`u_2 = \omega_r - \omega` (so :math:`v = v_r\cos e_3 - u_1`,
    :math:`\omega = \omega_r - u_2`, :meth:`plant_inputs`). Exact step over :math:`\Delta t`
    with (v, omega) held and a reference of constant :math:`(v_r, \omega_r)`,
    :math:`\varphi = \omega\Delta t`, :math:`\varphi_r = \omega_r\Delta t`,
    :math:`b = \varphi_r/2 - \varphi`, :math:`\mathrm{sinc}\,x = \sin x / x`:

    .. math::

        e_{12}^+ = R(-\varphi)\,e_{12} + \Delta t\, v_r\,\mathrm{sinc}(\varphi_r/2)
        \begin{bmatrix}\cos(e_3 + b)\\ \sin(e_3 + b)\end{bmatrix}
        - \Delta t\,(v_r\cos e_3 - u_1)
        \begin{bmatrix}\mathrm{sinc}\,\varphi \\ -(1-\cos\varphi)/\varphi\end{bmatrix},
        \qquad e_3^+ = e_3 + \Delta t\, u_2.

    LPV model, :math:`e^+ = A(\omega, \sigma) e + B(\omega) u + w`, with the scheduling
    parameters :math:`\omega \in [\omega_{min}, \omega_{max}]` (the robot's turn rate) and
    :math:`\sigma = v_r \sin(e_3)/e_3 \in [v_{r,min}\,\mathrm{sinc}(e_{3,max}), v_{r,max}]`:

    .. math::

        A = \begin{bmatrix} 1 & \omega\Delta t & \Delta t^2 (\omega - \bar\omega_r/2)\sigma \\
        -\omega\Delta t & 1 & \Delta t\,\sigma \\ 0 & 0 & 1 \end{bmatrix}, \qquad
        B = \begin{bmatrix} \Delta t & 0 \\ -\omega\Delta t^2/2 & 0 \\ 0 & \Delta t
        \end{bmatrix},

    (:math:`\bar\omega_r` the middle of the reference's turn-rate range). A and B are
    bilinear in :math:`(\omega, \sigma)`, so the four corner systems :math:`(A_i, B_i)` hold
    every parameter value exactly (bilinear interpolation weights are convex weights). The
    remainder :math:`w = e^+_{exact} - A e - B u` is bounded componentwise by
    :attr:`w_max`, computed (not sampled) in :func:`tracking_model`: a sum of terms in
    :math:`(\varphi, \varphi_r)` alone (the dependence on :math:`e_1, e_2, u_1, v_r` is
    linear, on :math:`e_3` a sinusoid maximized exactly), maximized over a grid and
    widened by a Lipschitz bound times the grid spacing; plus, for references whose
    :math:`(v_r, \omega_r)` change along a step, :math:`\Delta t^2 |\dot v_r|/2 +
    v_{r,max}\Delta t^3|\dot\omega_r|/6` in :math:`e_1, e_2` and
    :math:`\Delta t^2|\dot\omega_r|/2` in :math:`e_3`.

    Constraints: :math:`X = \{|e_i| \le e_{i,max}\}` (:math:`e_{3,max} < \pi/2`), and the
    box on (v, omega) becomes the box U on u, tightened over :math:`e_3` and the
    reference's ranges: :math:`u_1 \in [v_{r,max} - v_{max}, v_{r,min}\cos e_{3,max} -
    v_{min}]`, :math:`u_2 \in [\omega_{r,max} - \omega_{max}, \omega_{r,min} -
    \omega_{min}]`; any u in U gives (v, omega) inside their bounds.
    """

    dt: float
    e_max: Array
    v_bounds: tuple[float, float]
    omega_bounds: tuple[float, float]
    reference: ReferenceRange
    A: list[Array]
    B: list[Array]
    X: Polytope
    U: Polytope
    W: Polytope
    w_max: Array
    sigma_bounds: tuple[float, float]

    @property
    def D(self) -> Array:
        """The disturbance enters every state: D = I."""
        return np.eye(3)

    def transformed_inputs(
        self, e: ArrayLike, v_r: float, omega_r: float, v: float, omega: float
    ) -> Array:
        """u = (v_r cos e3 - v, omega_r - omega)."""
        e_ = np.asarray(e, dtype=float)
        return np.array([v_r * np.cos(e_[2]) - v, omega_r - omega])

    def plant_inputs(self, e: ArrayLike, v_r: float, omega_r: float, u: ArrayLike) -> Array:
        """(v, omega) = (v_r cos e3 - u1, omega_r - u2): the feed-forward added back."""
        e_ = np.asarray(e, dtype=float)
        u_ = np.asarray(u, dtype=float)
        return np.array([v_r * np.cos(e_[2]) - u_[0], omega_r - u_[1]])

    @property
    def centre(self) -> tuple[Array, Array]:
        """The centre system (the mean of the corners, the middle of the parameter box): the
        tracking IC's LQR gain and the MPC's terminal cost are computed on it."""
        A = functools.reduce(np.add, self.A) / len(self.A)  # summed in order, as before
        B = functools.reduce(np.add, self.B) / len(self.B)
        return np.asarray(A, dtype=float), np.asarray(B, dtype=float)

    def member(self, omega: ArrayLike, sigma: ArrayLike) -> tuple[Array, Array]:
        r"""The model's (A, B) at the parameters (omega, sigma) (1-D arrays of equal length,
        or scalars): stacks of shape (K, 3, 3) and (K, 3, 2). At
        :math:`\omega = \omega_r`, :math:`\sigma = v_r` it is the prediction model of
        :class:`~icmpc.control.TrackingMPC`: the linearization at e = 0, u = 0 when
        :math:`\omega_r = \bar\omega_r` (line, circle), otherwise off by
        :math:`\Delta t^2 (\omega_r - \bar\omega_r) v_r / 2` in the (1, 3) entry. Inside the
        parameter box it is a convex combination of the corner systems (:meth:`weights`)."""
        return _lpv_matrices(omega, sigma, self.reference.omega_mid, self.dt)

    def weights(self, omega: ArrayLike, sigma: ArrayLike) -> Array:
        """Convex weights of the four corner systems for parameters (omega, sigma) (rows):
        bilinear interpolation, order (omega_min, sigma_min), (omega_min, sigma_max),
        (omega_max, sigma_min), (omega_max, sigma_max)."""
        w0, w1 = self.omega_bounds
        s0, s1 = self.sigma_bounds
        a = (np.asarray(omega, dtype=float) - w0) / (w1 - w0)
        b = (np.asarray(sigma, dtype=float) - s0) / (s1 - s0) if s1 > s0 else 0.0 * a
        return np.stack([(1 - a) * (1 - b), (1 - a) * b, a * (1 - b), a * b], -1)


def _lpv_matrices(
    omega: ArrayLike, sigma: ArrayLike, wbar: float, dt: float
) -> tuple[Array, Array]:
    """A(omega, sigma), B(omega) of :class:`TrackingModel` (stacks over the parameters)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    sg = np.atleast_1d(np.asarray(sigma, dtype=float))
    w, sg = np.broadcast_arrays(w, sg)
    K = w.shape[0]
    A = np.zeros((K, 3, 3))
    A[:, 0, 0] = A[:, 1, 1] = A[:, 2, 2] = 1.0
    A[:, 0, 1] = w * dt
    A[:, 0, 2] = dt * dt * (w - wbar / 2) * sg
    A[:, 1, 0] = -w * dt
    A[:, 1, 2] = dt * sg
    B = np.zeros((K, 3, 2))
    B[:, 0, 0] = dt
    B[:, 1, 0] = -w * dt * dt / 2
    B[:, 2, 1] = dt
    return A, B


def tracking_model(
    reference: ReferenceRange,
    dt: float = DEFAULT_DT,
    e_max: ArrayLike = (1.0, 1.0, 1.0),
    v_bounds: tuple[float, float] = (0.0, 2.0),
    omega_bounds: tuple[float, float] = (-0.5, 0.5),
    grid: int = 2001,
) -> TrackingModel:
    """The sound LPV embedding of :class:`TrackingModel` for a reference's ranges.

    Raises
    ------
    DimensionError
        On a bad sampling time, error box or input bounds, or bounds that leave no room for
        feedback around the reference's feed-forward (the tightened U must contain 0 in its
        interior: e.g. v_max must exceed the reference's largest speed).
    """
    _check_dt(dt)
    em = np.asarray(e_max, dtype=float).reshape(-1)
    if em.shape != (3,) or not np.all(np.isfinite(em)) or np.any(em <= 0):
        raise DimensionError(f"e_max must be 3 positive numbers, got {e_max!r}")
    if em[2] >= np.pi / 2:
        raise DimensionError(f"e_max[2] (heading) must be below pi/2, got {em[2]}")
    v0, v1 = (float(b) for b in v_bounds)
    w0, w1 = (float(b) for b in omega_bounds)
    if not (np.isfinite([v0, v1, w0, w1]).all() and v0 < v1 and w0 < w1):
        raise DimensionError(f"bad input bounds v in {v_bounds}, omega in {omega_bounds}")
    r = reference
    E = float(em[2])
    u1 = (r.v_max - v1, r.v_min * np.cos(E) - v0)
    u2 = (r.omega_max - w1, r.omega_min - w0)
    for name, (lo, hi), fix in (
        (
            "u1 = v_r cos e3 - v",
            u1,
            "v_max above the reference's top speed and v_min below v_r,min cos(e3_max)",
        ),
        (
            "u2 = omega_r - omega",
            u2,
            "the omega bounds strictly around the reference's turn-rate range",
        ),
    ):
        if not lo < 0 < hi:
            raise DimensionError(
                f"no room for feedback: {name} must range over an interval around 0, got "
                f"[{lo:.4g}, {hi:.4g}] for this reference; choose {fix}"
            )
    s0, s1 = r.v_min * float(_sinc(E)), r.v_max
    wbar = r.omega_mid
    Ac, Bc = _lpv_matrices([w0, w0, w1, w1], [s0, s1, s0, s1], wbar, dt)
    As, Bs = list(Ac), list(Bc)
    # the remainder bound over (phi, phi_r); e1, e2, u1 enter linearly, v_r as a factor
    phi = np.linspace(w0 * dt, w1 * dt, int(grid))
    nr = 1 if r.omega_max == r.omega_min else max(2, int(grid) // 10)
    phr = np.linspace(r.omega_min * dt, r.omega_max * dt, nr)
    F, Fr = np.meshgrid(phi, phr, indexing="ij")
    b = Fr / 2 - F
    sr = _sinc(Fr / 2)
    u1m = max(abs(u1[0]), abs(u1[1]))
    one_m_cos_over = np.where(np.abs(F) > 1e-8, (1 - np.cos(F)) / np.where(F == 0, 1, F), F / 2)
    P1 = sr * np.cos(b) - _sinc(F)
    Q1 = -sr * np.sin(b) - (F - wbar * dt / 2)
    P2 = sr * np.sin(b) + one_m_cos_over
    Q2 = sr * np.cos(b) - 1
    g1 = (
        np.abs(np.cos(F) - 1) * em[0]
        + np.abs(np.sin(F) - F) * em[1]
        + dt * np.abs(_sinc(F) - 1) * u1m
        + dt * r.v_max * _max_abs_trig(P1, Q1, E)
    )
    g2 = (
        np.abs(np.sin(F) - F) * em[0]
        + np.abs(np.cos(F) - 1) * em[1]
        + dt * np.abs(F / 2 - one_m_cos_over) * u1m
        + dt * r.v_max * _max_abs_trig(P2, Q2, E)
    )
    # Lipschitz bound of g1, g2 in (phi, phi_r) for |phi|, |phi_r| <= 1: the e- and u-terms
    # change at most by (e1m + e2m + dt u1m) per unit of phi, the v_r-terms by 3 dt v_r,max
    # per unit of phi or phi_r (|dP/d.|, |dQ/d.| <= 1.5 each)
    if max(abs(w0), abs(w1), abs(r.omega_min), abs(r.omega_max)) * dt > 1:
        raise DimensionError("turn rates times dt must stay within 1 rad per step")
    L = em[0] + em[1] + dt * u1m + 3 * dt * r.v_max
    hstep = (phi[1] - phi[0]) + (phr[1] - phr[0] if nr > 1 else 0.0)
    pad = L * hstep / 2
    w_ref_p = dt * dt * r.dv_max / 2 + r.v_max * dt**3 * r.domega_max / 6
    # plus a floor for the plant's own rounding (the heading step is exact only in exact
    # arithmetic: about 1e-15 here), which also keeps W full-dimensional
    w_max = np.array(
        [
            float(g1.max()) + pad + w_ref_p,
            float(g2.max()) + pad + w_ref_p,
            dt * dt * r.domega_max / 2,
        ]
    ) + 1e-12 * float(np.max(em))
    W = Polytope(np.vstack([np.eye(3), -np.eye(3)]), np.concatenate([w_max, w_max]))
    return TrackingModel(
        dt=float(dt),
        e_max=em,
        v_bounds=(v0, v1),
        omega_bounds=(w0, w1),
        reference=r,
        A=As,
        B=Bs,
        X=Polytope.from_box(-em, em),
        U=Polytope.from_box([u1[0], u2[0]], [u1[1], u2[1]]),
        W=W,
        w_max=w_max,
        sigma_bounds=(s0, s1),
    )
