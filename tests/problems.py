"""A zoo of named reference problems for the set core.

Each problem names its source. Published numbers are kept beside the problem with the
rounding of the publication, and the tests compare within that rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from icmpc import Polytope
from icmpc.models import polytopic_error_model, seed_constraints, straight_line_error_model

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Problem:
    name: str
    A: list[Array]
    B: list[Array] | None
    X: Polytope
    U: Polytope | None
    source: str
    W: Polytope | None = None
    D: Array | None = None
    published: dict[str, object] = field(default_factory=dict)


def seed_nominal(dt: float = 0.1) -> Problem:
    """Section 1.2.2 of the seed report: A = I + dt [[0, v], [0, 0]], B = dt [0, 1]^T, v = 1,
    |x_i| <= 5, |u| <= 1."""
    A, B = straight_line_error_model(1.0, dt)
    X, U = seed_constraints()
    return Problem(f"seed nominal (dt={dt})", [A], [B], X, U, "seed report, Section 1.2.2")


def seed_robust(dt: float = 0.1) -> Problem:
    """Section 1.3.2 of the seed report, v in [0.8, 1.0] (printed A_1, A_2 are errata)."""
    As, Bs = polytopic_error_model(0.8, 1.0, dt)
    X, U = seed_constraints()
    return Problem(f"seed robust (dt={dt})", As, Bs, X, U, "seed report, Section 1.3.2")


def bbm_autonomous() -> Problem:
    """Borrelli, Bemporad & Morari, *Predictive Control for Linear and Hybrid Systems*
    (Cambridge University Press, 2017), Chapter 10, the worked example of the maximal
    positive invariant set O_inf of x+ = [[0.5, 0], [1, -0.5]] x with -10 <= x <= 10.
    Published: O_inf = {x : |x1| <= 10, |x2| <= 10, |x1 - 0.5 x2| <= 10}, reached after two
    iterations of the recursion."""
    A = np.array([[0.5, 0.0], [1.0, -0.5]])
    X = Polytope.from_box([-10, -10], [10, 10])
    F = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [1, -0.5], [-1, 0.5]], dtype=float)
    published = {"O_inf": Polytope(F, np.full(6, 10.0)), "digits": 1e-9}
    return Problem("BBM autonomous", [A], None, X, None, "BBM 2017, Ch. 10", published=published)


def bbm_controlled() -> Problem:
    """Borrelli, Bemporad & Morari (2017), Chapter 10, the worked example of the maximal
    control invariant set C_inf of x+ = [[1.5, 0], [1, -1.5]] x + [1, 0]^T u with
    -10 <= x <= 10, -5 <= u <= 5. Published (two decimals):
    C_inf = {x : [[0, 1], [0, -1], [0.55, -0.83], [-0.55, 0.83]] x <= [4, 4, 2.22, 2.22]}."""
    A = np.array([[1.5, 0.0], [1.0, -1.5]])
    B = np.array([[1.0], [0.0]])
    X = Polytope.from_box([-10, -10], [10, 10])
    U = Polytope.from_box([-5], [5])
    F = np.array([[0, 1], [0, -1], [0.55, -0.83], [-0.55, 0.83]])
    published = {"C_inf": Polytope(F, np.array([4, 4, 2.22, 2.22])), "digits": 0.05}
    return Problem("BBM controlled", [A], [B], X, U, "BBM 2017, Ch. 10", published=published)


def scalar_integrator() -> Problem:
    """x+ = x + u, |x| <= 1, |u| <= 0.25: every C_N is X (analytic)."""
    return Problem(
        "scalar integrator",
        [np.array([[1.0]])],
        [np.array([[1.0]])],
        Polytope.from_box([-1], [1]),
        Polytope.from_box([-0.25], [0.25]),
        "analytic",
    )


def double_integrator_disturbed() -> Problem:
    """x+ = [[1, 1], [0, 1]] x + [0.5, 1]^T u + w, |x| <= [5, 2], |u| <= 1, |w|_inf <= 0.1."""
    A = np.array([[1.0, 1.0], [0.0, 1.0]])
    B = np.array([[0.5], [1.0]])
    return Problem(
        "double integrator, additive w",
        [A],
        [B],
        Polytope.from_box([-5, -2], [5, 2]),
        Polytope.from_box([-1], [1]),
        "textbook double integrator",
        W=Polytope.from_box([-0.1, -0.1], [0.1, 0.1]),
        D=np.eye(2),
    )


def unicycle_tracking_stress(
    dt: float = 0.1,
    e3_max: float = 1.0,
    q3: float = 0.5,
    u1_range: tuple[float, float] = (-1.0, 0.54),
) -> Problem:
    r"""Robot-frame tracking error of a unicycle along a straight line at v_r = 1 (issue 7's
    stress case of the set core): e = (e1 along-track, e2 lateral, e3 heading), two inputs.

    Vertex systems :math:`A_i = I + dt [[0, w, 0], [-w, 0, s], [0, 0, 0]]` for the turn rate
    w in {-0.5, 0.5} and s = v_r sin(e3)/e3 in {sin(e3_max)/e3_max, 1}, B = dt [[1, 0], [0, 0],
    [0, 1]] (one B for all), X = {|e1|, |e2| <= 1, |e3| <= e3_max},
    U = {u1 in u1_range, u2 in [-0.5, 0.5]}. ``published`` holds the LQR weights of the terminal
    set (Q = diag(1, 1, q3), R = 0.1 I, designed on the w = 0, s = 1 system) and, for the
    defaults, the facet counts of the robust C_1 .. C_5 measured on the set core before it was
    made robust (issue 7: 112 / 214 / 370 / 630 / 1060; qhull failed at k = 6)."""
    As = []
    for w in (-0.5, 0.5):
        for s in (math.sin(e3_max) / e3_max, 1.0):
            As.append(np.eye(3) + dt * np.array([[0, w, 0], [-w, 0, s], [0, 0, 0]], dtype=float))
    B = dt * np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    X = Polytope.from_box(-np.array([1.0, 1.0, e3_max]), np.array([1.0, 1.0, e3_max]))
    U = Polytope.from_box([u1_range[0], -0.5], [u1_range[1], 0.5])
    A0 = np.eye(3) + dt * np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 0]])
    published = {
        "A_design": A0,
        "Q": np.diag([1.0, 1.0, q3]),
        "R": 0.1 * np.eye(2),
        "facets_main": [112, 214, 370, 630, 1060],
    }
    return Problem(
        f"unicycle tracking stress (robot frame, dt={dt}, |e3| <= {e3_max})",
        As,
        [B] * 4,
        X,
        U,
        "issue 7 (the set core must carry it)",
        published=published,
    )


def unicycle_tracking_qh6271() -> Problem:
    """A variant of :func:`unicycle_tracking_stress` (dt = 0.15, |e3| <= 1.3, v in [0, 2] so
    u1 in [cos(1.3) - 2, cos(1.3)], Q = diag(1, 1, 2)) on which the set core before it was made
    robust stopped at C_4: qhull's 5-D halfspace intersection of the lifted set (1038
    halfspaces) failed with QH6271 "wide merge". ``published["failed_at"]`` is that k."""
    c = math.cos(1.3)
    p = unicycle_tracking_stress(dt=0.15, e3_max=1.3, q3=2.0, u1_range=(c - 2.0, c))
    return Problem(
        "unicycle tracking, QH6271 on the old core",
        p.A,
        p.B,
        p.X,
        p.U,
        "a variant of issue 7's case, found by a parameter scan",
        published={**p.published, "failed_at": 4, "facets_main": [48, 125, 257]},
    )
