"""Bad inputs to the public API (issue 10, section 2): one table, one row per input.

Each row names a call, the icmpc exception it must raise and a fragment of the message. For
every row: the exception is the expected icmpc type (never a raw numpy / scipy / qhull / solver
exception, never a silent result). A second table holds strange but valid inputs: they must
return finite results (no NaN). CLI and params.yaml bad inputs are covered separately.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from icmpc import (
    ConvergenceError,
    DimensionError,
    EmptySetError,
    IcmpcError,
    Polytope,
    SolverError,
    UnboundedSetError,
)
from icmpc.control import LQR, MPC, condense, condense_loop, dlqr
from icmpc.control.mpc import robot_frame_model
from icmpc.models import seed_constraints, straight_line_error_model
from icmpc.references import Circle, FigureEight, Sinusoid, StraightLine, make_reference
from icmpc.sets import (
    certify_invariance,
    controllable_set,
    controllable_sets,
    lifted_controllable_set,
    lqr_invariant_set,
    max_controlled_invariant_set,
    max_invariant_set,
    pre_set,
)
from icmpc.simulate import simulate_linear, simulate_tracking

nan, inf = math.nan, math.inf
B2 = Polytope.from_box([-1, -1], [1, 1])
B3 = Polytope.from_box(-np.ones(3), np.ones(3))
FAR = Polytope.from_box([0.5, 0.5], [1, 1])  # origin outside
EMPTY = Polytope(np.array([[1.0], [-1.0]]), np.array([0.0, -1.0]))
HALF = Polytope(np.array([[1.0, 0.0]]), np.array([1.0]))  # unbounded
A, B = straight_line_error_model(1.0, 0.1)
X, U = seed_constraints()
K = dlqr(A, B, np.eye(2), np.eye(1))
Q3, R2 = np.eye(3), 0.1 * np.eye(2)
REF = StraightLine()
SAMPLES = REF.sample(0.1 * np.arange(30))


def mpc(**kw: Any) -> MPC:
    return MPC(0.1, kw.pop("Q", Q3), kw.pop("R", R2), **kw)


CASES: list[tuple[str, Callable[[], object], type[Exception], str]] = [
    # ------------------------------------------------------------ Polytope construction
    ("Polytope str F", lambda: Polytope("ab", [1.0]), DimensionError, "F must be"),
    ("Polytope str g", lambda: Polytope([[1.0, 0.0]], "g"), DimensionError, "g must be"),
    ("Polytope None F", lambda: Polytope(None, [1.0]), DimensionError, "F must be"),
    ("Polytope obj F", lambda: Polytope([[object(), 1]], [1.0]), DimensionError, "F must be"),
    ("Polytope bool F", lambda: Polytope([[True, False]], [1.0]), DimensionError, "boolean"),
    ("Polytope ragged F", lambda: Polytope([[1, 2], [3]], [1, 2]), DimensionError, "F must be"),
    ("Polytope nan F", lambda: Polytope([[nan, 1.0]], [1.0]), DimensionError, "NaN or inf"),
    ("Polytope inf F", lambda: Polytope([[inf, 1.0]], [1.0]), DimensionError, "NaN or inf"),
    ("Polytope nan g", lambda: Polytope([[1.0, 0.0]], [nan]), DimensionError, "NaN or inf"),
    ("Polytope inf g", lambda: Polytope([[1.0, 0.0]], [inf]), DimensionError, "NaN or inf"),
    (
        "Polytope empty F",
        lambda: Polytope(np.zeros((0, 2)), np.zeros(0)),
        DimensionError,
        "nonempty",
    ),
    ("Polytope 3-D F", lambda: Polytope(np.ones((2, 2, 2)), [1, 1]), DimensionError, "2-D"),
    ("Polytope rows", lambda: Polytope(np.eye(2), [1.0]), DimensionError, "rows"),
    ("Polytope str entries", lambda: Polytope([["1", "x"]], [1]), DimensionError, "F must be"),
    ("from_box str lo", lambda: Polytope.from_box("a", [1]), DimensionError, "lo must be"),
    ("from_box nan hi", lambda: Polytope.from_box([0], [nan]), DimensionError, "NaN or inf"),
    ("from_box lo > hi", lambda: Polytope.from_box([1, 0], [0, 1]), DimensionError, "lo <= hi"),
    ("from_box shapes", lambda: Polytope.from_box([0, 0], [1]), DimensionError, "shape"),
    ("from_box inf lo", lambda: Polytope.from_box([-inf], [1]), DimensionError, "NaN or inf"),
    (
        "from_vertices nan",
        lambda: Polytope.from_vertices([[nan, 0], [1, 1]]),
        DimensionError,
        "NaN",
    ),
    ("from_vertices str", lambda: Polytope.from_vertices("abc"), DimensionError, "V must be"),
    (
        "from_vertices empty",
        lambda: Polytope.from_vertices(np.zeros((0, 2))),
        DimensionError,
        "nonempty",
    ),
    # ------------------------------------------------------------ Polytope functionals
    (
        "gauge nan",
        lambda: B2.gauge([nan, 0]),
        DimensionError,
        "gauge: x must be a finite vector of length 2",
    ),
    ("gauge inf", lambda: B2.gauge([inf, 0]), DimensionError, "gauge: x must be a finite vector"),
    ("gauge -inf rows", lambda: B2.gauge([[0, 0], [-inf, 1]]), DimensionError, "finite"),
    ("gauge str", lambda: B2.gauge("ab"), DimensionError, "gauge: x"),
    ("gauge shape", lambda: B2.gauge([1, 2, 3]), DimensionError, "length 2"),
    ("gauge None", lambda: B2.gauge(None), DimensionError, "gauge: x"),
    ("gauge bool", lambda: B2.gauge([True, False]), DimensionError, "boolean"),
    ("gauge origin outside", lambda: FAR.gauge([1, 1]), IcmpcError, "origin"),
    ("gauge empty", lambda: EMPTY.gauge([0]), EmptySetError, "empty"),
    (
        "gauge huge",
        lambda: (
            B2.gauge([1e308, 1e308])
            + Polytope.from_box([-1e-300, -1e-300], [1e-300, 1e-300]).gauge([1e308, 0])
        ),
        DimensionError,
        "too large",
    ),
    (
        "support nan",
        lambda: B2.support([nan, 1]),
        DimensionError,
        "support: d must be a finite vector of length 2",
    ),
    ("support inf", lambda: B2.support([inf, 1]), DimensionError, "support: d"),
    ("support str", lambda: B2.support("x"), DimensionError, "support: d"),
    ("support shape", lambda: B2.support(np.ones((2, 3))), DimensionError, "(k, 2)"),
    ("support empty set", lambda: EMPTY.support([1.0]), EmptySetError, "empty"),
    ("contains nan", lambda: B2.contains([nan, 0]), DimensionError, "contains: x"),
    ("contains str", lambda: B2.contains("ab"), DimensionError, "contains: x"),
    ("contains shape", lambda: B2.contains([1, 2, 3]), DimensionError, "length 2"),
    ("contains tol nan", lambda: B2.contains([0, 0], tol=nan), DimensionError, "tol"),
    ("contains tol str", lambda: B2.contains([0, 0], tol="1"), DimensionError, "tol"),
    ("contains empty rows", lambda: B2.contains(np.zeros((0, 2))), DimensionError, "shape"),
    ("vertices unbounded", lambda: HALF.vertices, UnboundedSetError, "bounded"),
    ("vertices empty", lambda: EMPTY.vertices, EmptySetError, "empty"),
    ("volume unbounded", lambda: HALF.volume, UnboundedSetError, "bounded"),
    ("chebyshev empty", lambda: EMPTY.chebyshev_center(), EmptySetError, "empty"),
    # ------------------------------------------------------------ Polytope operations
    ("intersect str", lambda: B2.intersect("B3"), DimensionError, "expects a Polytope"),
    ("intersect dims", lambda: B2.intersect(B3), DimensionError, "dimensions differ"),
    ("contains_set dims", lambda: B2.contains_set(B3), DimensionError, "dimensions differ"),
    ("contains_set str", lambda: B2.contains_set(1.0), DimensionError, "Polytope"),
    ("equals dims", lambda: B2.equals(B3), DimensionError, "dimensions differ"),
    ("equals tol nan", lambda: B2.equals(B2, tol=nan), DimensionError, "tol"),
    ("preimage nan", lambda: B2.preimage([[nan, 0], [0, 1]]), DimensionError, "NaN or inf"),
    ("preimage rows", lambda: B2.preimage(np.eye(3)), DimensionError, "2 rows"),
    ("preimage str", lambda: B2.preimage("A"), DimensionError, "A must be"),
    ("preimage b nan", lambda: B2.preimage(np.eye(2), [nan, 0]), DimensionError, "NaN or inf"),
    ("preimage b shape", lambda: B2.preimage(np.eye(2), [1, 2, 3]), DimensionError, "length 2"),
    (
        "preimage overflow",
        lambda: Polytope([[1.0, 1.0]], [1.0]).preimage(np.full((2, 2), 1.5e308)),
        DimensionError,
        "overflows",
    ),
    ("affine_map singular", lambda: B2.affine_map([[1, 1], [1, 1]]), IcmpcError, "invertible"),
    ("affine_map shape", lambda: B2.affine_map(np.eye(3)), DimensionError, "square"),
    ("affine_map nan", lambda: B2.affine_map([[nan, 0], [0, 1]]), DimensionError, "NaN or inf"),
    ("affine_map t nan", lambda: B2.affine_map(np.eye(2), [0, nan]), DimensionError, "NaN or inf"),
    ("affine_map t str", lambda: B2.affine_map(np.eye(2), "t"), DimensionError, "t must be"),
    ("scale nan", lambda: B2.scale(nan), DimensionError, "scale: lam"),
    ("scale zero", lambda: B2.scale(0.0), DimensionError, "scale: lam"),
    ("scale negative", lambda: B2.scale(-1.0), DimensionError, "positive"),
    ("scale str", lambda: B2.scale("2"), DimensionError, "scale: lam"),
    ("scale bool", lambda: B2.scale(True), DimensionError, "scale: lam"),
    (
        "scale overflow",
        lambda: Polytope.from_box([-1e300], [1e300]).scale(1e300),
        DimensionError,
        "overflow",
    ),
    (
        "pontryagin str",
        lambda: B2.pontryagin_difference("W"),
        DimensionError,
        "W must be a Polytope",
    ),
    (
        "pontryagin D shape",
        lambda: B2.pontryagin_difference(B2, np.eye(3)),
        DimensionError,
        "D must have shape",
    ),
    (
        "pontryagin unbounded W",
        lambda: B2.pontryagin_difference(HALF),
        UnboundedSetError,
        "bounded",
    ),
    ("project dims str", lambda: B3.project("01"), DimensionError, "dims"),
    ("project dims bool", lambda: B3.project([True, False]), DimensionError, "integers"),
    ("project dims float", lambda: B3.project([0.5, 1]), DimensionError, "integers"),
    ("project dims range", lambda: B3.project([0, 5]), DimensionError, "0..2"),
    ("project dims repeat", lambda: B3.project([1, 1]), DimensionError, "distinct"),
    ("project dims empty", lambda: B3.project([]), DimensionError, "distinct"),
    ("project method", lambda: B3.project([0], method="qhull"), DimensionError, "method"),
    (
        "project empty",
        lambda: Polytope(np.vstack([np.eye(2), -np.eye(2)]), [0, 0, -1, -1]).project([0]),
        EmptySetError,
        "empty",
    ),
    (
        "project whole space",
        lambda: Polytope([[1.0, -1.0]], [1.0]).project([0]),
        UnboundedSetError,
        "whole space",
    ),
    # ------------------------------------------------------------ sets
    (
        "max_invariant_set 2I",
        lambda: max_invariant_set(2 * np.eye(2), B2),
        EmptySetError,
        "only the",
    ),
    ("max_invariant_set str A", lambda: max_invariant_set("A", B2), DimensionError, "A must be"),
    (
        "max_invariant_set nan A",
        lambda: max_invariant_set([[nan, 0], [0, 0.5]], B2),
        DimensionError,
        "NaN or inf",
    ),
    (
        "max_invariant_set nonsquare",
        lambda: max_invariant_set(np.ones((2, 3)), B2),
        DimensionError,
        "square",
    ),
    (
        "max_invariant_set X str",
        lambda: max_invariant_set(0.5 * np.eye(2), "X"),
        DimensionError,
        "X must be a Polytope",
    ),
    (
        "max_invariant_set X dim",
        lambda: max_invariant_set(0.5 * np.eye(2), B3),
        DimensionError,
        "R^3",
    ),
    (
        "max_invariant_set tol",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, tol=-1),
        DimensionError,
        "tol",
    ),
    (
        "max_invariant_set tol nan",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, tol=nan),
        DimensionError,
        "tol",
    ),
    (
        "max_invariant_set max_iter",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, max_iter=0),
        DimensionError,
        "max_iter",
    ),
    (
        "max_invariant_set max_iter bool",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, max_iter=True),
        DimensionError,
        "max_iter",
    ),
    (
        "max_invariant_set max_iter float",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, max_iter=2.5),
        DimensionError,
        "max_iter",
    ),
    (
        "max_invariant_set unbounded X",
        lambda: max_invariant_set(0.5 * np.eye(2), HALF),
        UnboundedSetError,
        "bounded",
    ),
    (
        "max_invariant_set W str",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, W="W"),
        DimensionError,
        "W must be",
    ),
    (
        "max_invariant_set D nan",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, W=B2.scale(0.1), D=[[nan, 0], [0, 1]]),
        DimensionError,
        "NaN or inf",
    ),
    (
        "max_invariant_set D shape",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, W=B2.scale(0.1), D=np.eye(3)),
        DimensionError,
        "D must have shape",
    ),
    (
        "max_invariant_set D no W",
        lambda: max_invariant_set(0.5 * np.eye(2), B2, D=np.eye(2)),
        DimensionError,
        "without a disturbance",
    ),
    (
        "max_invariant_set slow",
        lambda: max_invariant_set(
            0.999 * np.array([[math.cos(1), -math.sin(1)], [math.sin(1), math.cos(1)]]),
            B2,
            max_iter=2,
        ),
        ConvergenceError,
        "max_iter=2",
    ),
    (
        "controllable_set N=True",
        lambda: controllable_set(A, B, X, U, X, N=True),
        DimensionError,
        "N must be a nonnegative integer",
    ),
    (
        "controllable_set N=-1",
        lambda: controllable_set(A, B, X, U, X, N=-1),
        DimensionError,
        "N must be",
    ),
    (
        "controllable_set N=1.5",
        lambda: controllable_set(A, B, X, U, X, N=1.5),
        DimensionError,
        "N must be",
    ),
    (
        "controllable_set N str",
        lambda: controllable_set(A, B, X, U, X, N="3"),
        DimensionError,
        "N must be",
    ),
    (
        "controllable_set N nan",
        lambda: controllable_set(A, B, X, U, X, N=nan),
        DimensionError,
        "N must be",
    ),
    (
        "controllable_set B str",
        lambda: controllable_set(A, "B", X, U, X, N=1),
        DimensionError,
        "B must be",
    ),
    (
        "controllable_set B nan",
        lambda: controllable_set(A, [[nan], [1]], X, U, X, N=1),
        DimensionError,
        "NaN or inf",
    ),
    (
        "controllable_set B rows",
        lambda: controllable_set(A, np.ones((3, 1)), X, U, X, N=1),
        DimensionError,
        "rows",
    ),
    (
        "controllable_set U dim",
        lambda: controllable_set(A, B, X, X, X, N=1),
        DimensionError,
        "U lives in",
    ),
    (
        "controllable_set U str",
        lambda: controllable_set(A, B, X, "U", X, N=1),
        DimensionError,
        "U must be a Polytope",
    ),
    (
        "controllable_set target dim",
        lambda: controllable_set(A, B, X, U, B3, N=1),
        DimensionError,
        "target",
    ),
    (
        "controllable_set empty target",
        lambda: controllable_set(A, B, X, U, Polytope.from_box([10, 10], [11, 11]), N=1),
        EmptySetError,
        "empty",
    ),
    (
        "controllable_sets tol",
        lambda: controllable_sets(A, B, X, U, X, N=1, tol=0),
        DimensionError,
        "tol",
    ),
    (
        "controllable_sets vertices",
        lambda: controllable_sets([A, A], [B, B, B], X, U, X, N=1),
        DimensionError,
        "vertex matrices",
    ),
    (
        "controllable_sets shapes",
        lambda: controllable_sets([A, np.eye(3)], B, X, U, X, N=1),
        DimensionError,
        "differ in shape",
    ),
    (
        "lqr_invariant_set K nan",
        lambda: lqr_invariant_set(A, B, [[nan, 0]], X, U),
        DimensionError,
        "K must be finite",
    ),
    (
        "lqr_invariant_set K shape",
        lambda: lqr_invariant_set(A, B, [[1, 2, 3]], X, U),
        DimensionError,
        "K must be finite with shape (1, 2)",
    ),
    (
        "lqr_invariant_set K str",
        lambda: lqr_invariant_set(A, B, "K", X, U),
        DimensionError,
        "K must be",
    ),
    (
        "lqr_invariant_set unstable",
        lambda: lqr_invariant_set(A, B, [[1.0, 1.0]], X, U),
        EmptySetError,
        "lower-dimensional",
    ),
    (
        "max_controlled_invariant_set U",
        lambda: max_controlled_invariant_set(A, B, X, "U"),
        DimensionError,
        "U must be a Polytope",
    ),
    (
        "max_controlled_invariant_set max_iter",
        lambda: max_controlled_invariant_set(A, B, X, U, max_iter=-2),
        DimensionError,
        "max_iter",
    ),
    ("pre_set no U", lambda: pre_set(X, A, B), DimensionError, "needs the input set U"),
    ("pre_set target str", lambda: pre_set("X", A), DimensionError, "target must be a Polytope"),
    (
        "lifted N=0",
        lambda: lifted_controllable_set(A, B, X, U, X, N=0),
        DimensionError,
        "N must be a positive integer",
    ),
    (
        "lifted N bool",
        lambda: lifted_controllable_set(A, B, X, U, X, N=True),
        DimensionError,
        "N must be a positive integer",
    ),
    (
        "lifted robust",
        lambda: lifted_controllable_set([A, A], B, X, U, X, N=2),
        DimensionError,
        "nominal",
    ),
    (
        "lifted contains nan",
        lambda: lifted_controllable_set(A, B, X, U, X, N=2).contains([nan, 0]),
        DimensionError,
        "finite vector of length 2",
    ),
    (
        "lifted contains str",
        lambda: lifted_controllable_set(A, B, X, U, X, N=2).contains("x"),
        DimensionError,
        "LiftedSet.contains: x",
    ),
    ("certify no U", lambda: certify_invariance(X, A, B), DimensionError, "needs the input set U"),
    ("certify S str", lambda: certify_invariance("S", A), DimensionError, "S must be a Polytope"),
    # ------------------------------------------------------------ dlqr / LQR
    (
        "dlqr B nan",
        lambda: dlqr(A, [[nan], [1.0]], np.eye(2), np.eye(1)),
        DimensionError,
        "dlqr: B holds NaN",
    ),
    (
        "dlqr B inf",
        lambda: dlqr(A, [[inf], [1.0]], np.eye(2), np.eye(1)),
        DimensionError,
        "dlqr: B",
    ),
    (
        "dlqr B rows",
        lambda: dlqr(A, np.ones((3, 1)), np.eye(2), np.eye(1)),
        DimensionError,
        "A must have shape (3, 3)",
    ),
    ("dlqr B str", lambda: dlqr(A, "B", np.eye(2), np.eye(1)), DimensionError, "dlqr: B must be"),
    (
        "dlqr B empty",
        lambda: dlqr(A, np.zeros((2, 0)), np.eye(2), np.eye(1)),
        DimensionError,
        "dlqr: B",
    ),
    (
        "dlqr A nan",
        lambda: dlqr([[nan, 0], [0, 1]], B, np.eye(2), np.eye(1)),
        DimensionError,
        "dlqr: A holds NaN",
    ),
    ("dlqr A str", lambda: dlqr("A", B, np.eye(2), np.eye(1)), DimensionError, "dlqr: A must be"),
    (
        "dlqr Q shape",
        lambda: dlqr(A, B, np.eye(3), np.eye(1)),
        DimensionError,
        "Q must have shape (2, 2)",
    ),
    (
        "dlqr Q nan",
        lambda: dlqr(A, B, [[nan, 0], [0, 1]], np.eye(1)),
        DimensionError,
        "Q holds NaN",
    ),
    (
        "dlqr Q indefinite",
        lambda: dlqr(A, B, -np.eye(2), np.eye(1)),
        DimensionError,
        "positive semidefinite",
    ),
    (
        "dlqr Q asymmetric",
        lambda: dlqr(A, B, [[1, 1], [0, 1]], np.eye(1)),
        DimensionError,
        "symmetric",
    ),
    ("dlqr R zero", lambda: dlqr(A, B, np.eye(2), [[0.0]]), DimensionError, "positive definite"),
    ("dlqr R nan", lambda: dlqr(A, B, np.eye(2), [[nan]]), DimensionError, "R holds NaN"),
    ("dlqr R str", lambda: dlqr(A, B, np.eye(2), "R"), DimensionError, "dlqr: R must be"),
    (
        "dlqr not stabilizable",
        lambda: dlqr(2 * np.eye(2), np.array([[1.0], [0.0]]), np.eye(2), np.eye(1)),
        SolverError,
        "Riccati",
    ),
    ("LQR K nan", lambda: LQR([[nan, 1]]), DimensionError, "LQR: K holds NaN"),
    ("LQR K inf", lambda: LQR([[inf, 1]]), DimensionError, "LQR: K"),
    ("LQR K str", lambda: LQR("K"), DimensionError, "LQR: K must be"),
    ("LQR K empty", lambda: LQR(np.zeros((0, 2))), DimensionError, "LQR: K"),
    ("LQR U str", lambda: LQR(K, "U"), DimensionError, "U must be a Polytope"),
    ("LQR U dim", lambda: LQR(K, X), DimensionError, "U lives in R^2"),
    ("LQR control str", lambda: LQR(K).control("ab"), DimensionError, "LQR.control: x"),
    ("LQR control nan", lambda: LQR(K).control([nan, 0]), DimensionError, "NaN"),
    ("LQR control shape", lambda: LQR(K).control([1, 2, 3]), DimensionError, "shape (2,)"),
    ("LQR control None", lambda: LQR(K).control(None), DimensionError, "LQR.control: x"),
    # ------------------------------------------------------------ MPC
    (
        "MPC u_min nan",
        lambda: mpc(u_min=[nan, -1.5]),
        DimensionError,
        "MPC: u_min must be a finite vector of length 2",
    ),
    ("MPC u_max inf", lambda: mpc(u_max=[inf, 1.5]), DimensionError, "u_max"),
    ("MPC u_min str", lambda: mpc(u_min="low"), DimensionError, "u_min"),
    ("MPC u_min shape", lambda: mpc(u_min=[0.0]), DimensionError, "u_min"),
    (
        "MPC u_min > u_max",
        lambda: mpc(u_min=[3.0, -1.0], u_max=[2.0, 1.0]),
        DimensionError,
        "u_min <= u_max",
    ),
    (
        "MPC e_max nan",
        lambda: mpc(e_max=[nan, 1, 1]),
        DimensionError,
        "e_max must be a finite vector of length 3",
    ),
    ("MPC e_max zero", lambda: mpc(e_max=[0, 1, 1]), DimensionError, "e_max must be positive"),
    ("MPC e_max shape", lambda: mpc(e_max=[1, 1]), DimensionError, "e_max"),
    ("MPC e_max str", lambda: mpc(e_max="1"), DimensionError, "e_max"),
    (
        "MPC slack nan",
        lambda: mpc(e_max=[1, 1, 1], soft_state=True, slack_weight=nan),
        DimensionError,
        "slack_weight",
    ),
    (
        "MPC slack -1",
        lambda: mpc(e_max=[1, 1, 1], soft_state=True, slack_weight=-1),
        DimensionError,
        "slack_weight must be a finite positive number",
    ),
    (
        "MPC slack inf",
        lambda: mpc(soft_state=True, slack_weight=inf),
        DimensionError,
        "slack_weight",
    ),
    ("MPC slack str", lambda: mpc(slack_weight="1e4"), DimensionError, "slack_weight"),
    ("MPC soft_state str", lambda: mpc(soft_state="yes"), DimensionError, "soft_state"),
    ("MPC N bool", lambda: mpc(N=True), DimensionError, "horizon N"),
    ("MPC N zero", lambda: mpc(N=0), DimensionError, "horizon N"),
    ("MPC N float", lambda: mpc(N=2.5), DimensionError, "horizon N"),
    ("MPC N str", lambda: mpc(N="20"), DimensionError, "horizon N"),
    ("MPC dt nan", lambda: MPC(nan, Q3, R2), DimensionError, "dt"),
    ("MPC dt str", lambda: MPC("0.1", Q3, R2), DimensionError, "dt"),
    ("MPC dt negative", lambda: MPC(-0.1, Q3, R2), DimensionError, "dt must be a finite positive"),
    ("MPC Q nan", lambda: mpc(Q=np.diag([nan, 1, 1])), DimensionError, "MPC: Q"),
    (
        "MPC Q shape",
        lambda: mpc(Q=np.eye(2)),
        DimensionError,
        "Q must be a finite nonempty matrix of shape (3, 3)",
    ),
    ("MPC Q str", lambda: mpc(Q="eye"), DimensionError, "MPC: Q"),
    ("MPC R singular", lambda: mpc(R=np.zeros((2, 2))), DimensionError, "positive definite"),
    ("MPC R asymmetric", lambda: mpc(R=[[1, 1], [0, 1]]), DimensionError, "symmetric"),
    ("MPC P nan", lambda: mpc(P=np.diag([1, nan, 1])), DimensionError, "MPC: P"),
    ("MPC P indefinite", lambda: mpc(P=-np.eye(3)), DimensionError, "semidefinite"),
    ("MPC prediction", lambda: mpc(prediction="sometimes"), DimensionError, "prediction"),
    ("MPC frame", lambda: mpc(frame="body"), DimensionError, "frame"),
    ("MPC solver", lambda: mpc(solver="gurobi"), SolverError, "not installed"),
    ("MPC solver int", lambda: mpc(solver=3), SolverError, "not installed"),
    ("MPC solver_options", lambda: mpc(solver_options="fast"), DimensionError, "solver_options"),
    (
        "MPC control str",
        lambda: mpc().control("pose", SAMPLES),
        DimensionError,
        "MPC.control: pose",
    ),
    (
        "MPC control nan",
        lambda: mpc().control([nan, 0, 0], SAMPLES),
        DimensionError,
        "MPC.control: pose",
    ),
    ("MPC control shape", lambda: mpc().control([0, 0], SAMPLES), DimensionError, "length 3"),
    ("MPC control ref", lambda: mpc().control([0, 0, 0], "line"), DimensionError, "RefSamples"),
    (
        "MPC control step",
        lambda: mpc().control([0, 0, 0], SAMPLES, step="1"),
        DimensionError,
        "step",
    ),
    (
        "MPC2 short window",
        lambda: mpc(prediction="time-varying", N=50).control([0, 0, 0], SAMPLES),
        DimensionError,
        "reference samples",
    ),
    (
        "MPC hard infeasible",
        lambda: mpc(e_max=[0.01, 0.01, 0.01]).control([0.0, 3.0, 0.0], SAMPLES),
        IcmpcError,
        "infeasible",
    ),
    (
        "condense nan",
        lambda: condense(np.full((2, 3, 3), nan), np.zeros((2, 3, 2))),
        DimensionError,
        "condense: A and B must be finite",
    ),
    (
        "condense shapes",
        lambda: condense_loop(np.zeros((2, 3, 3)), np.zeros((3, 3, 2))),
        DimensionError,
        "B must have shape (2, 3, m)",
    ),
    ("condense str", lambda: condense("A", "B"), DimensionError, "condense: A"),
    ("robot_frame_model dt", lambda: robot_frame_model([1.0], [0.0], "0.1"), DimensionError, "dt"),
    (
        "robot_frame_model nan",
        lambda: robot_frame_model([nan], [0.0], 0.1),
        DimensionError,
        "finite",
    ),
    (
        "robot_frame_model shapes",
        lambda: robot_frame_model([1.0, 1.0], [0.0, 0.0, 0.0], 0.1),
        DimensionError,
        "must match",
    ),
    # ------------------------------------------------------------ references
    (
        "Circle radius str",
        lambda: Circle(radius="2"),
        DimensionError,
        "Circle: radius must be a finite positive number",
    ),
    ("Circle radius nan", lambda: Circle(radius=nan), DimensionError, "radius"),
    ("Circle radius 0", lambda: Circle(radius=0.0), DimensionError, "radius"),
    ("Circle speed -1", lambda: Circle(speed=-1.0), DimensionError, "speed"),
    ("Circle center nan", lambda: Circle(center=(nan, 0.0)), DimensionError, "center"),
    ("Circle center short", lambda: Circle(center=(0.0,)), DimensionError, "center"),
    ("Circle phase inf", lambda: Circle(phase=inf), DimensionError, "phase"),
    ("Circle radius bool", lambda: Circle(radius=True), DimensionError, "radius"),
    ("StraightLine speed str", lambda: StraightLine(speed="1"), DimensionError, "speed"),
    ("StraightLine heading nan", lambda: StraightLine(heading=nan), DimensionError, "heading"),
    ("StraightLine heading str", lambda: StraightLine(heading="north"), DimensionError, "heading"),
    ("StraightLine start str", lambda: StraightLine(start="origin"), DimensionError, "start"),
    ("FigureEight size 0", lambda: FigureEight(size=0.0), DimensionError, "size"),
    ("FigureEight period nan", lambda: FigureEight(period=nan), DimensionError, "period"),
    ("Sinusoid amplitude nan", lambda: Sinusoid(amplitude=nan), DimensionError, "amplitude"),
    ("Sinusoid wavelength -1", lambda: Sinusoid(wavelength=-1.0), DimensionError, "wavelength"),
    ("make_reference kind", lambda: make_reference("spiral"), DimensionError, "unknown reference"),
    ("make_reference kind int", lambda: make_reference(3), DimensionError, "unknown reference"),
    (
        "make_reference param",
        lambda: make_reference("circle", radius=-1.0),
        DimensionError,
        "radius",
    ),
    (
        "make_reference unknown param",
        lambda: make_reference("circle", radiu=2.0),
        DimensionError,
        "bad parameters",
    ),
    ("sample nan", lambda: REF.sample([0.0, nan]), DimensionError, "finite"),
    ("sample str", lambda: REF.sample("now"), DimensionError, "sample: t"),
    ("sample 2-D", lambda: REF.sample(np.zeros((2, 2))), DimensionError, "1-D"),
    (
        "sample overflow",
        lambda: StraightLine(speed=1e300).sample([1e300]),
        DimensionError,
        "overflows",
    ),
    # ------------------------------------------------------------ simulate
    (
        "simulate_tracking pose0 short",
        lambda: simulate_tracking(mpc(), REF, [0, 0], 5, 0.1),
        DimensionError,
        "pose0 (x, y, theta) must be a finite vector of length 3",
    ),
    (
        "simulate_tracking pose0 nan",
        lambda: simulate_tracking(mpc(), REF, [0, nan, 0], 5, 0.1),
        DimensionError,
        "pose0",
    ),
    (
        "simulate_tracking pose0 str",
        lambda: simulate_tracking(mpc(), REF, "home", 5, 0.1),
        DimensionError,
        "pose0",
    ),
    (
        "simulate_tracking steps 0",
        lambda: simulate_tracking(mpc(), REF, [0, 0, 0], 0, 0.1),
        DimensionError,
        "steps",
    ),
    (
        "simulate_tracking steps bool",
        lambda: simulate_tracking(mpc(), REF, [0, 0, 0], True, 0.1),
        DimensionError,
        "steps",
    ),
    (
        "simulate_tracking steps float",
        lambda: simulate_tracking(mpc(), REF, [0, 0, 0], 2.5, 0.1),
        DimensionError,
        "steps",
    ),
    (
        "simulate_tracking dt 0",
        lambda: simulate_tracking(mpc(), REF, [0, 0, 0], 5, 0.0),
        DimensionError,
        "dt",
    ),
    (
        "simulate_tracking dt nan",
        lambda: simulate_tracking(mpc(), REF, [0, 0, 0], 5, nan),
        DimensionError,
        "dt",
    ),
    (
        "simulate_tracking speed",
        lambda: simulate_tracking(LQR(K), REF, [0, 0, 0], 5, 0.1, speed=-1.0),
        DimensionError,
        "speed",
    ),
    (
        "simulate_tracking on_infeasible",
        lambda: simulate_tracking(mpc(), REF, [0, 0, 0], 5, 0.1, on_infeasible="ignore"),
        DimensionError,
        "on_infeasible",
    ),
    (
        "simulate_tracking reference",
        lambda: simulate_tracking(mpc(), "line", [0, 0, 0], 5, 0.1),
        DimensionError,
        "reference must be a Reference",
    ),
    (
        "simulate_tracking ctrl",
        lambda: simulate_tracking(object(), REF, [0, 0, 0], 5, 0.1),
        DimensionError,
        "control",
    ),
    (
        "simulate_tracking IC circle",
        lambda: simulate_tracking(LQR(K), Circle(), [0, 0, 0], 5, 0.1),
        DimensionError,
        "straight line",
    ),
    (
        "simulate_linear x0 nan",
        lambda: simulate_linear(LQR(K), A, B, [nan, 0], 5),
        DimensionError,
        "x0",
    ),
    (
        "simulate_linear x0 shape",
        lambda: simulate_linear(LQR(K), A, B, [0, 0, 0], 5),
        DimensionError,
        "x0 must be a finite vector of length 2",
    ),
    ("simulate_linear x0 str", lambda: simulate_linear(LQR(K), A, B, "x", 5), DimensionError, "x0"),
    (
        "simulate_linear steps",
        lambda: simulate_linear(LQR(K), A, B, [0, 0], -1),
        DimensionError,
        "steps",
    ),
    (
        "simulate_linear dt",
        lambda: simulate_linear(LQR(K), A, B, [0, 0], 5, dt=-1.0),
        DimensionError,
        "dt",
    ),
    (
        "simulate_linear seed",
        lambda: simulate_linear(LQR(K), A, B, [0, 0], 5, seed=-3),
        DimensionError,
        "seed",
    ),
    (
        "simulate_linear alpha str",
        lambda: simulate_linear(LQR(K), A, B, [0, 0], 5, alpha="uniform"),
        DimensionError,
        "alpha",
    ),
    (
        "simulate_linear alpha nan",
        lambda: simulate_linear(LQR(K), [A, A], [B, B], [0, 0], 2, alpha=[[nan, 1], [0, 1]]),
        DimensionError,
        "alpha",
    ),
    (
        "simulate_linear alpha shape",
        lambda: simulate_linear(LQR(K), [A, A], [B, B], [0, 0], 2, alpha=np.ones((2, 3)) / 3),
        DimensionError,
        "alpha",
    ),
    (
        "simulate_linear ctrl",
        lambda: simulate_linear("lqr", A, B, [0, 0], 5),
        DimensionError,
        "control",
    ),
]


def _has_nan(out: object) -> bool:
    if isinstance(out, Polytope):
        return not (np.all(np.isfinite(out.F)) and np.all(np.isfinite(out.g)))
    try:
        arr = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        return False
    return bool(np.any(np.isnan(arr)))


def test_the_table_is_large_and_unique():
    assert len(CASES) >= 120
    names = [c[0] for c in CASES]
    assert len(set(names)) == len(names)


@pytest.mark.parametrize(("name", "call", "exc", "fragment"), CASES, ids=[c[0] for c in CASES])
def test_bad_input(name: str, call: Callable[[], object], exc: type[Exception], fragment: str):
    try:
        out = call()
    except IcmpcError as e:
        assert isinstance(e, exc), f"{name}: {type(e).__name__} instead of {exc.__name__}: {e}"
        msg = str(e)
        assert fragment in msg, f"{name}: {fragment!r} not in {msg!r}"
        assert "\n" not in msg.strip(), f"{name}: the message is not one line: {msg!r}"
        assert "Traceback" not in msg
        return
    except Exception as e:  # a raw numpy / scipy / qhull / solver exception escaped
        pytest.fail(f"{name}: raw {type(e).__module__}.{type(e).__name__} escaped: {e}")
    pytest.fail(
        f"{name}: returned {out!r} (NaN: {_has_nan(out)}) instead of raising {exc.__name__}"
    )


# ---------------------------------------------------------------- strange but valid inputs
VALID: list[tuple[str, Callable[[], object]]] = [
    (
        "box at 1e12 vertices",
        lambda: Polytope.from_box([1e12, 1e12], [1e12 + 1, 1e12 + 1]).vertices,
    ),
    ("box at 1e12 volume", lambda: Polytope.from_box([1e12] * 3, [1e12 + 2] * 3).volume),
    ("box at 1e10 minimal", lambda: Polytope.from_box([1e10] * 2, [1e10 + 1] * 2).minimal().g),
    ("tiny box volume", lambda: Polytope.from_box([-1e-10] * 3, [1e-10] * 3).volume),
    ("tiny box gauge", lambda: Polytope.from_box([-1e-10] * 2, [1e-10] * 2).gauge([1e-10, 0])),
    ("rows 1e-15", lambda: Polytope(B3.F * 1e-15, B3.g * 1e-15).vertices),
    ("rows 1e200", lambda: Polytope(B3.F * 1e200, B3.g * 1e200).volume),
    ("rows 1e-300", lambda: Polytope(B3.F * 1e-300, B3.g * 1e-300).volume),
    ("gauge big point", lambda: B2.gauge([1e300, -1e300])),
    ("support big direction", lambda: B2.support([1e300, 1e300])),
    ("unbounded support", lambda: HALF.support([1.0, 0.0])),
    ("flat segment far away", lambda: Polytope.from_vertices([[1e9, 0], [1e9 + 1, 1]]).vertices),
    (
        "project 1e6 box",
        lambda: Polytope.from_box([1e6] * 4, [1e6 + 1] * 4).project([0, 2]).vertices,
    ),
    (
        "project fm far",
        lambda: Polytope.from_box([1e6] * 3, [1e6 + 1] * 3).project([0, 1], method="fm").vertices,
    ),
    (
        "project lp far",
        lambda: Polytope.from_box([1e6] * 3, [1e6 + 1] * 3).project([0, 1], method="lp").vertices,
    ),
    ("dlqr big weights", lambda: dlqr(A, B, 1e8 * np.eye(2), np.eye(1))),
    (
        "MPC soft huge slack",
        lambda: (
            mpc(e_max=[0.01, 0.01, 0.01], soft_state=True, slack_weight=1e8)
            .control([0.0, 0.5, 0.0], SAMPLES)
            .u
        ),
    ),
]


@pytest.mark.parametrize(("name", "call"), VALID, ids=[v[0] for v in VALID])
def test_strange_but_valid_input_gives_finite_result(name: str, call: Callable[[], object]):
    out = call()
    arr = np.asarray(out, dtype=float)
    assert arr.size and np.all(np.isfinite(arr)), f"{name}: {out!r}"
