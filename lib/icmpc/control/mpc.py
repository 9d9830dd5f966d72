r"""Model predictive control of the tracking error, eqs. (2.5)–(2.11) (MPC1 and MPC2)."""

from __future__ import annotations

import contextlib
import copy
import ctypes
import functools
import hashlib
import math
import time
from collections.abc import MutableMapping
from dataclasses import dataclass
from typing import Any, Literal, Self

import daqp
import numpy as np
import qpsolvers
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .._check import (
    as_float_array,
    finite_matrix,
    finite_vector,
    one_of,
    positive_float,
    positive_int,
    show,
)
from .._lp import solve_lp
from ..errors import DimensionError, InfeasibleError, SolverError
from ..models import ReferenceRange, TrackingModel
from ..polytope import Polytope
from ..references import RefSamples
from ._condense import TrackingCondenser
from .base import (
    DEFAULT_QP_SOLVER,
    InPlaceViews,
    InputSet,
    MPCResult,
    check_state,
    fast_result,
)

__all__ = [
    "MPC",
    "LinearMPC",
    "TrackingMPC",
    "condense",
    "condense_loop",
    "robot_frame_model",
]

Array = NDArray[np.float64]


def _check_stack(who: str, A: Array, B: Array) -> tuple[Array, Array]:
    """Stacks A (N, n, n) and B (N, n, m), finite, with matching N and n."""
    if type(A) is np.ndarray and type(B) is np.ndarray and A.dtype == B.dtype == np.float64:
        A_, B_ = A, B  # the hot path (called per step): shapes and finiteness below
    else:
        A_ = as_float_array(who, "A", A, "a finite stack of matrices (N, n, n)")
        B_ = as_float_array(who, "B", B, "a finite stack of matrices (N, n, m)")
    if A_.ndim != 3 or A_.shape[1] != A_.shape[2] or A_.shape[0] == 0:
        raise DimensionError(f"{who}: A must have shape (N, n, n), got {A_.shape}")
    if B_.ndim != 3 or B_.shape[:2] != A_.shape[:2]:
        raise DimensionError(
            f"{who}: B must have shape ({A_.shape[0]}, {A_.shape[1]}, m) like A {A_.shape}, "
            f"got {B_.shape}"
        )
    if not (np.isfinite(A_).all() and np.isfinite(B_).all()):
        raise DimensionError(f"{who}: A and B must be finite (they hold NaN or inf)")
    return A_, B_


def condense_loop(A: Array, B: Array) -> tuple[Array, Array]:
    r"""Prediction matrices of :math:`e_{t+1} = A_t e_t + B_t \bar u_t`, t = 0..N-1 (2.7):
    :math:`[e_1; \dots; e_N] = \Phi e_0 + \Gamma \bar{\mathbf u}` with
    :math:`\Phi_t = A_{t-1} \cdots A_0` and :math:`\Gamma_{t,j} = A_{t-1} \cdots A_{j+1} B_j`
    (j < t). A plain recursion, valid for any (A_t, B_t); the reference for :func:`condense`."""
    A, B = _check_stack("condense_loop", A, B)
    N, n, _ = A.shape
    m = B.shape[2]
    Phi = np.zeros((N * n, n))
    Gam = np.zeros((N * n, N * m))
    P = np.eye(n)
    row = np.zeros((n, N * m))
    for t in range(N):
        row = A[t] @ row
        row[:, t * m : (t + 1) * m] = B[t]
        P = A[t] @ P
        Phi[t * n : (t + 1) * n] = P
        Gam[t * n : (t + 1) * n] = row
    return Phi, Gam


@functools.lru_cache(maxsize=32)
def _lower_block_mask(N: int, n: int, m: int) -> Array:
    mask: Array = np.kron(np.tril(np.ones((N, N))), np.ones((n, m))).astype(float)
    mask.setflags(write=False)
    return mask


def condense(A: Array, B: Array) -> tuple[Array, Array]:
    r"""Same as :func:`condense_loop`, vectorized for models whose :math:`M_t = A_t - I`
    multiply to zero (:math:`M_s M_t = 0`), as the unicycle error model (2.4) does: its
    :math:`M_t` only fill the heading column of the position rows. Then
    :math:`A_{t-1} \cdots A_j = I + \sum_{l=j}^{t-1} M_l`, computed with one cumulative sum:
    no loop over the horizon. Other models fall back to :func:`condense_loop`."""
    A, B = _check_stack("condense", A, B)
    N, n, _ = A.shape
    m = B.shape[2]
    M = A - np.eye(n)
    nz = np.abs(M).sum(axis=0) > 0  # n x n pattern of all the M_t
    if np.any(nz.any(axis=1) & nz.any(axis=0)):
        return condense_loop(A, B)
    S = np.cumsum(M, axis=0)  # S[t] = sum_{l<=t} M_l
    Phi = (np.eye(n) + S).reshape(N * n, n)
    # Gamma_{t,j} = (I + S[t] - S[j]) B_j for j <= t (row block t holds e_{t+1}): the terms
    # S[t] B_j of all blocks are one (N n x n)(n x N m) product, laid out as Gamma already
    Bcols = B.transpose(1, 0, 2).reshape(n, N * m)  # [B_0 B_1 ... B_{N-1}]
    own = (B - np.matmul(S, B)).transpose(1, 0, 2).reshape(n, N * m)  # B_j - S[j] B_j
    Gam = ((S.reshape(N * n, n) @ Bcols).reshape(N, n, N * m) + own).reshape(N * n, N * m)
    Gam *= _lower_block_mask(N, n, m)
    return Phi, Gam


def robot_frame_model(v_r: ArrayLike, omega_r: ArrayLike, dt: float) -> tuple[Array, Array]:
    r"""Euler-sampled linearization of the robot-frame tracking error (Kanayama et al., 1990),
    :math:`e = [R(\theta)^T (p - p_r);\ \theta - \theta_r]`:

    .. math::

        \dot e = \begin{bmatrix} 0 & \omega_r & 0 \\ -\omega_r & 0 & v_r \\ 0 & 0 & 0
        \end{bmatrix} e + \begin{bmatrix} 1 & 0 \\ 0 & 0 \\ 0 & 1 \end{bmatrix} \bar u,

    independent of the heading (time-invariant on a circle). Returns (K, 3, 3), (K, 3, 2)."""
    who = "robot_frame_model"
    dt = positive_float(who, "dt", dt)
    vr = np.atleast_1d(as_float_array(who, "v_r", v_r, "finite reference speeds"))
    wr0 = as_float_array(who, "omega_r", omega_r, "finite reference turn rates")
    if vr.ndim != 1 or not np.all(np.isfinite(vr)) or not np.all(np.isfinite(wr0)):
        raise DimensionError(f"{who}: v_r and omega_r must be finite 1-D arrays (or scalars)")
    try:
        wr = np.broadcast_to(wr0, vr.shape)
    except ValueError as e:
        raise DimensionError(
            f"{who}: omega_r (shape {wr0.shape}) must match v_r (shape {vr.shape})"
        ) from e
    K = vr.shape[0]
    A = np.zeros((K, 3, 3))
    A[:, 0, 0] = A[:, 1, 1] = A[:, 2, 2] = 1.0
    A[:, 0, 1] = dt * wr
    A[:, 1, 0] = -dt * wr
    A[:, 1, 2] = dt * vr
    B = np.zeros((K, 3, 2))
    B[:, 0, 0] = dt
    B[:, 2, 1] = dt
    return A, B


class MPC:
    r"""Condensed MPC of the linearized tracking error (2.4), eqs. (2.5)–(2.11).

    At step k, with the error :math:`e_0 = \xi - \xi_r(k)` (world frame, heading wrapped) and
    the input error :math:`\bar u = u - u_r`,

    .. math::

        \min_{\bar{\mathbf u}} \sum_{t=1}^{N-1} e_t^T Q e_t + e_N^T P e_N
        + \sum_{t=0}^{N-1} \bar u_t^T R \bar u_t
        \quad \text{s.t.} \quad e_{t+1} = A_t e_t + B_t \bar u_t,\quad
        u_{min} \le u_{r,t} + \bar u_t \le u_{max},\quad |e_t| \le e_{max},

    condensed to the QP (2.11) :math:`\min \tfrac12 \bar{\mathbf u}^T H \bar{\mathbf u} +
    f^T \bar{\mathbf u}` with :math:`H = 2(\Gamma^T \bar Q \Gamma + \bar R)`,
    :math:`f = 2\Gamma^T \bar Q \Phi e_0`, solved by qpsolvers (``solver=``).

    ``frame="robot"`` uses the robot-frame error of the literature instead of the seed's
    world-frame one (:func:`robot_frame_model`; generic condensing: about twice the time).

    ``prediction="frozen"`` is MPC1: :math:`A_t, B_t, u_{r,t}` frozen at the reference point
    k. ``prediction="time-varying"`` is MPC2: :math:`A_t, B_t, u_{r,t}` at the reference points
    k + t, so that :math:`\Phi, \Gamma` are the products of the :math:`A_{k+i}` along the
    reference (the intended form of Section 2.3's garbled matrices).

    Input bounds are on the applied input :math:`u = (v, \omega)` (not on :math:`\bar u`);
    state bounds (optional) on the error. ``solver_options`` go to the QP solver (e.g.
    ``{"eps_abs": 1e-8}`` for OSQP). ``soft_state=True`` adds one slack
    :math:`s \ge 0` to every state bound with cost :math:`\rho s^2 + \rho s` (``slack_weight``
    :math:`\rho`), so the QP is always feasible. The input applied is
    :math:`u_{r,0} + \bar u_0^*`; the reported cost includes the constant
    :math:`e_0^T \Phi^T \bar Q \Phi e_0` (the seed's :math:`x^T Y x`).
    """

    def __init__(
        self,
        dt: float,
        Q: ArrayLike,
        R: ArrayLike,
        N: int = 20,
        prediction: Literal["frozen", "time-varying"] = "frozen",
        P: ArrayLike | None = None,
        u_min: ArrayLike = (0.0, -1.5),
        u_max: ArrayLike = (2.0, 1.5),
        e_max: ArrayLike | None = None,
        soft_state: bool = False,
        slack_weight: float = 1e4,
        solver: str = DEFAULT_QP_SOLVER,
        solver_options: dict[str, Any] | None = None,
        frame: Literal["world", "robot"] = "world",
    ) -> None:
        who = "MPC"
        self.frame = one_of(who, "frame", frame, ("world", "robot"))
        N = positive_int(who, "the horizon N", N)
        prediction = one_of(  # type: ignore[assignment]
            who, "prediction", prediction, ("frozen", "time-varying")
        )
        dt = positive_float(who, "dt", dt)
        if not isinstance(solver, str) or solver not in qpsolvers.available_solvers:
            raise SolverError(
                f"QP solver {show(solver)} is not installed; installed: "
                f"{sorted(qpsolvers.available_solvers)}"
            )
        if solver_options is not None and not isinstance(solver_options, dict):
            raise DimensionError(
                f"MPC: solver_options must be a dict of solver settings, got {show(solver_options)}"
            )
        n, m = 3, 2
        Q_ = finite_matrix(who, "Q", Q, n, n)
        R_ = finite_matrix(who, "R", R, m, m)
        P_ = Q_ if P is None else finite_matrix(who, "P", P, n, n)
        for name, M in (("Q", Q_), ("R", R_), ("P", P_)):
            if not np.allclose(M, M.T):
                raise DimensionError(f"MPC: {name} must be symmetric, got {show(M)}")
        if np.min(np.linalg.eigvalsh(Q_)) < -1e-12 or np.min(np.linalg.eigvalsh(P_)) < -1e-12:
            raise DimensionError("MPC: Q and P must be positive semidefinite")
        if np.min(np.linalg.eigvalsh(R_)) <= 0:
            raise DimensionError(
                f"MPC: R must be positive definite; its smallest eigenvalue is {np.min(np.linalg.eigvalsh(R_)):.3g}"
            )
        self.dt, self.N, self.prediction, self.solver = float(dt), int(N), prediction, solver
        self.solver_options = dict(solver_options or {})
        self.n, self.m = n, m
        self.u_min = finite_vector(who, "u_min", u_min, m)
        self.u_max = finite_vector(who, "u_max", u_max, m)
        if np.any(self.u_min > self.u_max):
            raise DimensionError(
                f"MPC: need u_min <= u_max, got u_min = {show(self.u_min.tolist())} and "
                f"u_max = {show(self.u_max.tolist())}"
            )
        self.e_max = None if e_max is None else finite_vector(who, "e_max", e_max, n)
        if self.e_max is not None and np.any(self.e_max <= 0):
            raise DimensionError(
                f"MPC: e_max must be positive (one bound per error coordinate), got "
                f"{show(self.e_max.tolist())}"
            )
        if not isinstance(soft_state, (bool, np.bool_)):
            raise DimensionError(f"MPC: soft_state must be True or False, got {show(soft_state)}")
        slack_weight = positive_float(who, "slack_weight", slack_weight)
        self.soft_state, self.rho = bool(soft_state), float(slack_weight)
        Nn, Nm = self.N * n, self.N * m
        Qbar = np.zeros((self.N, n, n))
        Qbar[:] = Q_
        Qbar[-1] = P_
        self._Qdiag = Qbar  # block diagonal of Q-bar
        self._Rbar = np.kron(np.eye(self.N), R_)
        self._Qdiag2, self._Rbar2 = 2.0 * Qbar, 2.0 * self._Rbar  # exact: see control
        self._Nn, self._Nm = Nn, Nm
        # the hot path: the world-frame prediction in one gather-scatter, and DAQP called
        # directly (with the same data qpsolvers would give it) for an input-box QP
        self._condenser = TrackingCondenser(self.N, self.dt)
        self._daqp_direct = solver == "daqp"
        self._A0 = np.zeros((0, Nm))
        self._sense = np.zeros(Nm, dtype=ctypes.c_int)

    def window(self, ref: RefSamples) -> tuple[Array, Array, Array]:
        """(theta_r, v_r, u_r) over the horizon from ``ref`` (samples k, k+1, ...)."""
        if ref.t.shape[0] < 1:
            raise DimensionError("MPC.control needs at least one reference sample")
        N = self.N
        ur = np.empty((N, 2))
        if self.prediction == "frozen":
            th, vr = np.full(N, ref.theta[0]), np.full(N, ref.v[0])
            ur[:, 1] = ref.omega[0]
        else:
            if ref.t.shape[0] < N:
                raise DimensionError(
                    f"MPC2 needs {N} reference samples (the horizon), got {ref.t.shape[0]}"
                )
            th, vr = ref.theta[:N].copy(), ref.v[:N].copy()
            ur[:, 1] = ref.omega[:N]
        ur[:, 0] = vr
        return th, vr, ur

    def control(self, pose: ArrayLike, ref: RefSamples, step: int | None = None) -> MPCResult:
        """Input (v, omega) for the robot pose (x, y, theta), given the reference samples
        from the current step on (at least N of them for MPC2)."""
        t0 = time.perf_counter()
        if (
            type(pose) is np.ndarray
            and pose.dtype == np.float64
            and pose.shape == (3,)
            and math.isfinite(float(np.add.reduce(pose)))
        ):
            xi = pose  # the hot path: read only
        else:
            xi = finite_vector("MPC.control", "pose (x, y, theta)", pose, 3)
        if not isinstance(ref, RefSamples):
            raise DimensionError(
                f"MPC.control: ref must be RefSamples (from Reference.sample), got "
                f"{type(ref).__name__}"
            )
        if step is not None and (isinstance(step, bool) or not isinstance(step, (int, np.integer))):
            raise DimensionError(f"MPC.control: step must be an integer or None, got {show(step)}")
        dth = (float(xi[2] - ref.theta[0]) + math.pi) % (2 * math.pi) - math.pi  # wrapped
        dx, dy = xi[0] - ref.x[0], xi[1] - ref.y[0]
        th, vr, ur = self.window(ref)
        if self.frame == "world":
            e0 = np.array([dx, dy, dth])
            # = tracking_error_prediction(th, vr, self.dt), bit for bit
            S, Gam = self._condenser(th, vr)
            Phi = self._condenser.phi(S)
        else:
            c, s = math.cos(xi[2]), math.sin(xi[2])
            e0 = np.array([c * dx + s * dy, -s * dx + c * dy, dth])
            Phi, Gam = condense_loop(*robot_frame_model(vr, ur[:, 1], self.dt))
        n, N, m = self.n, self.N, self.m
        # 2 (Gamma^T Q Gamma + R) and 2 Gamma^T Q Phi e0 with the 2 folded into Q and R:
        # scaling by 2 is exact in floating point, so these are the same numbers
        QG2 = np.matmul(self._Qdiag2, Gam.reshape(N, n, -1)).reshape(self._Nn, -1)
        H = Gam.T @ QG2
        H += self._Rbar2
        pe = Phi @ e0
        f = QG2.T @ pe
        lb = (self.u_min - ur).reshape(-1)
        ub = (self.u_max - ur).reshape(-1)
        G = h = None
        if self.e_max is not None:
            emax = np.tile(self.e_max, N)
            G = np.vstack([Gam, -Gam])
            h = np.concatenate([emax - pe, emax + pe])
            if self.soft_state:
                G = np.hstack([G, -np.ones((2 * self._Nn, 1))])
                H = np.block(
                    [
                        [H, np.zeros((self._Nm, 1))],
                        [np.zeros((1, self._Nm)), np.array([[2 * self.rho]])],
                    ]
                )
                f = np.concatenate([f, [self.rho]])
                lb = np.concatenate([lb, [0.0]])
                ub = np.concatenate([ub, [np.inf]])
        try:
            if self._daqp_direct and G is None:
                # what qpsolvers' DAQP interface passes for a box-only QP (the bounds as
                # DAQP's simple bounds), without its per-call checks and copies
                x_, _, flag, _ = daqp.solve(
                    H, f, self._A0, ub, lb, self._sense, primal_start=None, **self.solver_options
                )
                z = x_ if flag > 0 else None
            else:
                z = qpsolvers.solve_qp(
                    H, f, G, h, lb=lb, ub=ub, solver=self.solver, **self.solver_options
                )
        except Exception as e:  # backend errors, re-raised with the step
            where = "" if step is None else f" at step {step}"
            raise SolverError(f"MPC{where}: QP solver {self.solver!r} failed: {e}") from e
        if z is None:
            where = "" if step is None else f" at step {step}"
            raise InfeasibleError(
                f"MPC{where}: the QP is infeasible: the state-error bounds |e| <= {self.e_max} "
                f"cannot be met over the horizon from e0 = {np.array2string(e0, precision=4)} "
                "with the input bounds (use soft_state=True, or freeze the reference)"
            )
        if not np.isfinite(z).all():
            where = "" if step is None else f" at step {step}"
            raise SolverError(
                f"MPC{where}: QP solver {self.solver!r} returned a non-finite solution; check "
                "the scaling of Q, R, P and slack_weight"
            )
        du = z[: self._Nm]
        Qpe = np.matmul(self._Qdiag, pe.reshape(N, n, 1)).reshape(-1)
        cost = float(du @ (0.5 * (H[: self._Nm, : self._Nm] @ du) + f[: self._Nm]) + pe @ Qpe)
        u = ur[0] + du[:m]
        return fast_result(
            MPCResult,
            u=u,
            status="optimal",
            solve_time=time.perf_counter() - t0,
            cost=cost,
            u_plan=du.reshape(N, m),
        )


@dataclass(frozen=True)
class _CondensedQP:
    r"""The condensed QP of a constrained linear MPC over one prediction model:
    :math:`\min_u \tfrac12 u^T H u + (F x_0)^T u` s.t. :math:`G u \le h_0 + E x_0`, the
    cost's constant :math:`x_0^T J_0 x_0`, and the same QP in the form DAQP solves per step.

    That form shifts the variable by the unconstrained minimizer,
    :math:`u = w - K x_0` with :math:`K = H^{-1} F`:

    .. math::

        \min_w \tfrac12 w^T H w \quad \text{s.t.} \quad
        l_b + K x_0 \le w_{simple} \le u_b + K x_0,\quad
        A w \le h_{0,A} + (E_A + A K) x_0,

    the same minimizer (shifted) and the cost
    :math:`\tfrac12 u^T H u + x_0^T F^T u = \tfrac12 w^T H w - \tfrac12 x_0^T F^T K x_0`.
    With no linear term, DAQP's update of the bounds is a copy (it skips the product
    :math:`d = b + M R^{-T} f` over every row, the bulk of a step). When U is a box, its
    :math:`N m` rows of G are DAQP's simple bounds on w (the first :math:`N m` constraints)
    and ``A`` holds the state and terminal rows only (for :class:`LinearMPC`, only those that
    can be active: :func:`_irredundant_rows`). Everything that changes with
    :math:`x_0` is one product ``Mx @ x0 + c``: the upper bounds (``n_con`` of them), the
    lower bounds, :math:`K x_0` and :math:`J_0' x_0`, :math:`J_0' = J_0 - \tfrac12 F^T K`
    (the cost is :math:`\tfrac12 w^T H w + x_0^T J_0' x_0`)."""

    H: Array
    F: Array
    G: Array
    h0: Array
    E: Array
    J0: Array
    A: Array  # DAQP's general rows (G without the input rows when they are simple bounds)
    Mx: Array  # [upper; lower; K; J0'] as linear maps of x0
    c: Array  # and their constants
    n_con: int  # DAQP's constraints: simple bounds then the rows of A


def _row_norms(G: Array) -> Array:
    """The Euclidean norms of G's rows, 1 for a zero row (to normalize the rows)."""
    nr: Array = np.linalg.norm(G, axis=1)
    nr[nr == 0] = 1.0
    return nr


_IRREDUNDANT: dict[str, NDArray[np.intp]] = {}  # _irredundant_rows' answers, by digest


def _irredundant_rows(
    Gn: Array,
    hn: Array,
    En: Array,
    k: int,
    ubox: tuple[Array, Array] | None,
    Fx: Array,
    gx: Array,
) -> NDArray[np.intp]:
    r"""The state and terminal rows (``Gn[k:]``, as indices from k) that the QP needs.

    The constraints :math:`G_j u \le h_j + E_j x_0` (rows normalized) are taken jointly in
    :math:`(u, x_0)`, with :math:`x_0` in ``Fx x0 <= gx`` (X with the controller's own
    tolerance: every state it accepts) and the first k rows (the inputs; with ``ubox``
    the bounds :math:`l_b \le u \le u_b` instead). A row i of the rest is dropped when the
    LP (HiGHS)

    .. math::

        \max_{u, x_0}\ G_i u - E_i x_0 \quad \text{s.t. the rows kept so far but } i

    is at most :math:`h_i - 10^{-6}` (a margin far above HiGHS' tolerances): then the row
    holds strictly wherever the others do, the feasible set of every :math:`x_0` is
    unchanged and so is the QP's unique minimizer. Dropping row by row keeps this for the
    final set (each dropped row holds on the set that was left, which has the same points).
    Answers are kept by the digest of the data (a controller built again, as in the study's
    runs, does not redo its LPs)."""
    key = hashlib.sha256(
        b"".join(
            a.tobytes() for a in (Gn, hn, En, Fx, gx, np.array([k], dtype=float), *(ubox or ()))
        )
    ).hexdigest()
    hit = _IRREDUNDANT.get(key)
    if hit is not None:
        return hit.copy()
    nu, n = Gn.shape[1], En.shape[1]
    # rows over (u, x0): G u - E x0 <= h, and Fx x0 <= gx
    rows = np.hstack([Gn, -En])
    X_rows = np.hstack([np.zeros((Fx.shape[0], nu)), Fx])
    lb = np.r_[np.full(nu, -np.inf) if ubox is None else ubox[0], np.full(n, -np.inf)]
    ub = np.r_[np.full(nu, np.inf) if ubox is None else ubox[1], np.full(n, np.inf)]
    keep = np.ones(Gn.shape[0], dtype=bool)
    if ubox is not None:
        keep[:k] = False  # the bounds stand for them
    for i in range(k, Gn.shape[0]):
        keep[i] = False
        res = solve_lp(-rows[i], np.vstack([rows[keep], X_rows]), np.r_[hn[keep], gx], lb=lb, ub=ub)
        keep[i] = not (res.status == "optimal" and -res.fun <= hn[i] - 1e-6)
    out = np.flatnonzero(keep[k:])
    if len(_IRREDUNDANT) >= 64:
        _IRREDUNDANT.clear()
    _IRREDUNDANT[key] = out
    return out.copy()


class _ConstrainedMPC(InPlaceViews):
    """What :class:`LinearMPC` and :class:`TrackingMPC` share: validation of the weights and
    sets, the condensing of a model stack (A_t, B_t) with its constraints, and the solve with
    its phase-1 confirmation. One DAQP workspace (a C object: set up again in a copy) is
    kept across steps: per step only the bounds change (the QP in the shifted form of
    :class:`_CondensedQP`), or, when the prediction model changes (MPC2 on the figure eight),
    H and A too, warm-started from the last active set."""

    _unpicklable = ("_ws",)

    def fresh(self) -> Self:
        """A new controller equal to this one as built: it shares what a step only reads
        (the matrices, the sets, the condensed QPs and a shared QP cache) and none of what
        a step leaves behind (the DAQP workspace and its warm start, the window map, a
        cache of its own), so its inputs are, bit for bit, those of a controller built anew
        from the same arguments, whatever this one solved before (tested). The study's
        closed loops take one per start instead of building it (1-5 ms each: the DARE, the
        set-up)."""
        new = copy.copy(self)
        new._ws = None
        new._forget()
        return new

    def _forget(self) -> None:
        """Drop the state a step leaves behind besides the workspace (in a fresh copy)."""

    def _setup(
        self,
        who: str,
        n: int,
        m: int,
        N: int,
        Q: ArrayLike,
        R: ArrayLike,
        X: Polytope,
        U: Polytope,
        terminal: Polytope | None,
    ) -> tuple[Array, Array]:
        N = positive_int(who, "the horizon N", N)
        Q_ = finite_matrix(who, "Q", Q, n, n)
        R_ = finite_matrix(who, "R", R, m, m)
        if not np.allclose(Q_, Q_.T) or np.min(np.linalg.eigvalsh((Q_ + Q_.T) / 2)) < -1e-12:
            raise DimensionError(
                f"{who}: Q must be symmetric positive semidefinite, got {show(Q_)}"
            )
        if not np.allclose(R_, R_.T) or np.min(np.linalg.eigvalsh((R_ + R_.T) / 2)) <= 0:
            raise DimensionError(f"{who}: R must be symmetric positive definite, got {show(R_)}")
        for name, S, d in (("X", X, n), ("U", U, m)) + (
            (("terminal", terminal, n),) if terminal is not None else ()
        ):
            if not isinstance(S, Polytope) or S.dim != d:
                raise DimensionError(f"{who}: {name} must be a Polytope in R^{d}")
        self._who = who
        self._views = {}
        self._ws: list[Any] | None = None  # [DAQP model, the QP it holds]
        self.n, self.m, self.N = n, m, int(N)
        self.Q, self.R = Q_, R_
        self.X, self.U, self.terminal = X.minimal(), U.minimal(), terminal
        Fx, gx, _ = self.X._normalized
        Fu, gu, _ = self.U._normalized
        self.inputs = InputSet(Fu, gu)
        self._Fx, self._gx, self._Fu, self._gu = Fx, gx, Fu, gu
        self._gx_tol = gx * (1 + 1e-9) + 1e-12  # x outside X beyond this: refused
        self._terminal = None if terminal is None else terminal.minimal()._normalized[:2]
        # the parts of the QP that do not depend on the prediction model
        self._Qdiag = np.broadcast_to(Q_, (self.N, n, n)).copy()  # the blocks of Q-bar
        self._Rbar = np.kron(np.eye(self.N), R_)
        self._Gu = np.kron(np.eye(self.N), Fu)
        self._hu = np.tile(gu, self.N)
        self._hx = np.tile(gx, self.N)
        self._Eu = np.zeros((self.N * Fu.shape[0], n))
        # U a box: its rows become DAQP's simple bounds on each input (the same constraints:
        # the rows are unit vectors after normalization, so the bounds are g_u itself)
        box = self.inputs._box
        self._ubox: tuple[Array, Array] | None = None
        if box is not None and np.isfinite(box[0]).all() and np.isfinite(box[1]).all():
            self._ubox = (np.tile(box[0], self.N), np.tile(box[1], self.N))
        # X a box: its test in plain floats (a row +-e_k of F_x gives +-x_k exactly, as the
        # product F_x x does), else the product
        self._xrows: list[tuple[int, float, float]] | None = None
        if np.all((np.abs(Fx) > 0).sum(axis=1) == 1) and np.all(np.abs(Fx).max(axis=1) == 1):
            self._xrows = [
                (int(np.flatnonzero(row)[0]), float(row[np.flatnonzero(row)[0]]), float(t))
                for row, t in zip(Fx, self._gx_tol, strict=True)
            ]
        return Q_, R_

    def _condensed(self, As: Array, Bs: Array, P: Array, reduce: bool = False) -> _CondensedQP:
        r"""The QP of the prediction x_{t+1} = A_t x_t + B_t u_t, t = 0..N-1 (A_t = As[t]).

        With :math:`Y = [\Gamma\ \Phi]` (:func:`condense_loop`'s matrices side by side, one
        product per step) and :math:`\bar Q` block diagonal (Q, ..., Q, P), every quadratic
        term is a block of :math:`Y^T \bar Q Y`: :math:`H = 2(\Gamma^T \bar Q \Gamma +
        \bar R)`, :math:`F = 2 \Gamma^T \bar Q \Phi`, :math:`J_0 = \Phi^T \bar Q \Phi + Q`;
        and the state and terminal rows of :math:`G u \le h_0 + E x_0` are :math:`F_x Y`
        blockwise (G the first Nm columns, -E the last n). ``reduce``: DAQP's form without the
        state and terminal rows that can never be active (:func:`_irredundant_rows`: one LP
        per row, for a model condensed once)."""
        n, N, m = self.n, self.N, self.m
        Nm = N * m
        A_, B_ = _check_stack(self._who, As, Bs)
        Y3 = np.empty((N, n, Nm + n))  # block t: [Gamma_t Phi_t], the rows of x_{t+1}
        prev = np.zeros((n, Nm + n))
        prev[:, Nm:] = np.eye(n)
        for t in range(N):
            np.matmul(A_[t], prev, out=Y3[t])
            Y3[t, :, t * m : (t + 1) * m] = B_[t]
            prev = Y3[t]
        Qd = self._Qdiag.copy()
        Qd[-1] = P
        W = Y3.reshape(N * n, Nm + n).T @ np.matmul(Qd, Y3).reshape(N * n, Nm + n)
        H = 2.0 * (W[:Nm, :Nm] + self._Rbar)
        H = 0.5 * (H + H.T)
        F = 2.0 * W[:Nm, Nm:]
        J0 = W[Nm:, Nm:] + self.Q
        # constraints G u <= h0 + E x0: inputs, states t = 1..N (block t: Fx times the rows
        # of x_t), terminal
        k = self._Gu.shape[0]  # the input rows come first
        nx = self._Fx.shape[0]
        nt = 0 if self._terminal is None else self._terminal[0].shape[0]
        GE = np.empty((k + N * nx + nt, Nm + n))  # [G -E]
        GE[:k, :Nm] = self._Gu
        GE[:k, Nm:] = 0.0
        GE[k : k + N * nx] = np.matmul(self._Fx, Y3).reshape(N * nx, Nm + n)
        h0 = np.empty(GE.shape[0])
        h0[:k] = self._hu
        h0[k : k + N * nx] = self._hx
        if self._terminal is not None:
            Ft, gt = self._terminal
            GE[k + N * nx :] = Ft @ Y3[-1]
            h0[k + N * nx :] = gt
        G = GE[:, :Nm].copy()
        E = -GE[:, Nm:]
        # DAQP's form (see _CondensedQP): u = w - K x0, K = H^{-1} F (Cholesky)
        c_, info = scipy.linalg.lapack.dpotrf(H)
        K = scipy.linalg.lapack.dpotrs(c_, F)[0] if info == 0 else np.linalg.solve(H, F)
        rest = np.arange(k, G.shape[0])
        if reduce:
            nr = _row_norms(G)
            rest = k + _irredundant_rows(
                G / nr[:, None], h0 / nr, E / nr[:, None], k, self._ubox, self._Fx, self._gx_tol
            )
        sel = rest if self._ubox is not None else np.r_[np.arange(k), rest]
        A = G[sel]
        ns = Nm if self._ubox is not None else 0  # simple bounds
        nc = ns + A.shape[0]
        Mx = np.zeros((2 * nc + Nm + n, n))  # [upper; lower; K; J0'] (see _CondensedQP)
        c = np.zeros(2 * nc + Nm + n)
        np.matmul(A, K, out=Mx[ns:nc])
        Mx[ns:nc] += E[sel]
        c[ns:nc] = h0[sel]
        c[nc + ns : 2 * nc] = -1e30
        if self._ubox is not None:
            Mx[:ns] = K
            Mx[nc : nc + ns] = K
            c[:ns] = self._ubox[1]
            c[nc : nc + ns] = self._ubox[0]
        Mx[2 * nc : 2 * nc + Nm] = K
        J0s = J0 - 0.5 * (F.T @ K)
        Mx[2 * nc + Nm :] = 0.5 * (J0s + J0s.T)
        return _CondensedQP(
            H=H,
            F=F,
            G=G,
            h0=h0,
            E=E,
            J0=J0,
            A=A,
            Mx=Mx,
            c=c,
            n_con=nc,
        )

    def _phase1(self, qp: _CondensedQP, x: Array) -> tuple[float, Array]:
        """min t s.t. G u <= h + t (rows normalized): t <= 0 iff feasible."""
        nr = _row_norms(qp.G)
        hn = (qp.h0 + qp.E @ x) / nr
        Nm = self.N * self.m
        cst = np.zeros(Nm + 1)
        cst[-1] = 1.0
        res = solve_lp(
            cst,
            np.hstack([qp.G / nr[:, None], -np.ones((qp.G.shape[0], 1))]),
            hn,
            lb=np.r_[np.full(Nm, -np.inf), -1.0],
        )
        if res.status != "optimal" or res.x is None:
            return float("inf"), np.zeros(Nm)
        return float(res.x[-1]), res.x[:Nm]

    def _feasible(self, qp: _CondensedQP, x: Array, tol: float) -> bool:
        if np.any(self._Fx @ x > self._gx + tol):
            return False
        return self._phase1(qp, x)[0] <= tol

    def _qp_solve(self, qp: _CondensedQP, up: Array, lo: Array) -> tuple[Array, int]:
        """DAQP on the kept workspace, the QP in its shifted form (no linear term: the bounds
        ``up``, ``lo`` of :class:`_CondensedQP`), warm-started from the last active set (the
        minimizer of this strictly convex QP is unique, so the start changes the path, not
        the point, up to the solver's tolerance); a failure is retried cold once. Returns
        the shifted minimizer w and DAQP's flag."""
        ws = self._ws
        if ws is not None:
            model = ws[0]
            if ws[1] is qp:  # the same QP: only the bounds
                ok = model.update(bupper=up, blower=lo)
            elif ws[1].A.shape == qp.A.shape:  # another prediction model, the same shapes
                ok = model.update(H=qp.H, A=qp.A, bupper=up, blower=lo)
                ws[1] = qp
            else:
                ok = -1
            if ok >= 0:
                w, _, flag, _ = model.solve()
                if flag == 1 or flag == 2:
                    return w, int(flag)
        model = daqp.Model()  # cold: a new workspace
        model.settings = {"primal_tol": 1e-10}
        ok, _ = model.setup(qp.H, None, qp.A, up, lo)
        if ok < 0:  # e.g. infeasible already at the set-up: the phase-1 LP decides
            self._ws = None
            return np.zeros(qp.H.shape[0]), int(ok)
        self._ws = [model, qp]
        w, _, flag, _ = model.solve()
        return w, int(flag)

    def _outside_X(self, x: Array, xs: list[float]) -> bool:
        """Whether x (``xs``: the same as floats) violates a row of X beyond ``_gx_tol``."""
        rows = self._xrows
        if rows is None:
            return bool((self._Fx @ x > self._gx_tol).any())
        return any(s * xs[k] > t for k, s, t in rows)

    def _solve(self, qp: _CondensedQP, x: Array, t0: float) -> MPCResult:
        """The MPC's input at the checked state x (read only): the QP in DAQP's form of
        :class:`_CondensedQP` (its data from one product with x), and on a failure of DAQP
        the phase-1 LP's verdict on the original form."""
        who = self._who
        xs = x.tolist()
        if self._outside_X(x, xs):
            raise InfeasibleError(f"{who}: x = {np.array2string(x, precision=4)} is outside X")
        v = qp.Mx.dot(x)  # ndarray.dot: the same product as @, with less call overhead
        v += qp.c
        nc, Nm = qp.n_con, qp.H.shape[0]
        w, flag = self._qp_solve(qp, v[:nc], v[nc : 2 * nc])
        status = "optimal"
        if flag in (1, 2):
            z = w - v[2 * nc : 2 * nc + Nm]
            jx = v[2 * nc + Nm :].tolist()  # J0' x: x' J0' x in plain floats
            cost = 0.5 * float(qp.H.dot(w).dot(w)) + sum(a * b for a, b in zip(xs, jx, strict=True))
        else:  # the slow path, on the QP's original form
            f = qp.F @ x
            h = qp.h0 + qp.E @ x
            t_feas, z_feas = self._phase1(qp, x)
            if t_feas > 1e-9:
                raise InfeasibleError(
                    f"{who}: no admissible input sequence from x = "
                    f"{np.array2string(x, precision=4)} (phase-1 infeasibility {t_feas:.3g}): x "
                    f"is outside the feasible set C_{self.N}"
                )
            # feasible: retry cold with the bounds relaxed by the phase-1 value, else use it
            z, _, flag, _ = daqp.solve(
                qp.H, f, qp.G, h + max(t_feas, 0.0) + 1e-12, primal_tol=1e-10
            )
            if int(flag) not in (1, 2):
                z, status = z_feas, "feasible"
            z = np.asarray(z, dtype=float)
            cost = float(z @ (0.5 * (qp.H @ z) + f)) + float(x @ (qp.J0 @ x))
        u = self.inputs.admissible(z[: self.m].copy())
        return fast_result(
            MPCResult,
            u=u,
            status=status,
            solve_time=time.perf_counter() - t0,
            cost=cost,
            u_plan=z,
        )


class LinearMPC(_ConstrainedMPC):
    r"""MPC of a linear model with state, input and terminal constraints (issue 8): the MPC
    of the fair IC-versus-MPC study, on the same model, sets and weights as IC.

    .. math::

        \min_{u_0..u_{N-1}} \sum_{t=0}^{N-1} (x_t^T Q x_t + u_t^T R u_t) + x_N^T P x_N
        \quad \text{s.t.}\quad x_{t+1} = A x_t + B u_t,\ u_t \in U,\ x_t \in X\ (t \ge 1),
        \ x_N \in T,

    with P the solution of the DARE of (A, B, Q, R) by default and T the terminal set (e.g.
    :math:`\Omega_{max}` of the same LQR gain). With x_0 in X, the feasible set is exactly the
    N-step controllable set of T within X, i.e. :math:`C_N(T)` of Algorithm 4 (tested on a
    grid). Condensed once to a QP in the input sequence (as (2.11)); per step only the linear
    term and the constraint bounds change. Solved by DAQP; a failure of the QP solver is no
    verdict: the state is declared infeasible only when a phase-1 LP (HiGHS) finds no
    feasible input sequence, and if the QP still fails on a feasible state, the phase-1 point
    is returned (status ``"feasible"``). Inputs are returned inside U. ``control(x)`` takes
    the state (for the tracking model, the robot-frame error)."""

    def __init__(
        self,
        A: ArrayLike,
        B: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        N: int,
        X: Polytope,
        U: Polytope,
        terminal: Polytope | None = None,
        P: ArrayLike | None = None,
    ) -> None:
        who = "LinearMPC"
        A_ = as_float_array(who, "A", A, "a finite square matrix")
        if A_.ndim != 2 or A_.shape[0] != A_.shape[1]:
            raise DimensionError(f"{who}: A must be a square matrix, got shape {A_.shape}")
        n = A_.shape[0]
        B_ = as_float_array(who, "B", B, "a finite matrix").reshape(n, -1)
        m = B_.shape[1]
        Q_, R_ = self._setup(who, n, m, N, Q, R, X, U, terminal)
        self.A, self.B = A_, B_
        self.P = _terminal_cost(who, A_, B_, Q_, R_, P)
        N = self.N
        self._qp = self._condensed(
            np.broadcast_to(A_, (N, n, n)).copy(),
            np.broadcast_to(B_, (N, n, m)).copy(),
            self.P,
            reduce=True,
        )

    def is_feasible(self, x: ArrayLike, tol: float = 1e-9) -> bool:
        """Whether some admissible input sequence meets every constraint from x (x in X and a
        phase-1 LP by HiGHS, feasibility measured in the rows' own units, to ``tol``)."""
        return self._feasible(self._qp, check_state(x, self.n, "LinearMPC"), tol)

    def control(self, x: ArrayLike) -> MPCResult:
        """The first input of the optimal sequence at state x; raises InfeasibleError when no
        admissible sequence exists (confirmed by the phase-1 LP)."""
        t0 = time.perf_counter()
        return self._solve(self._qp, check_state(x, self.n, "LinearMPC"), t0)


def _terminal_cost(who: str, A: Array, B: Array, Q: Array, R: Array, P: ArrayLike | None) -> Array:
    if P is not None:
        return finite_matrix(who, "P", P, A.shape[0], A.shape[0])
    try:
        return np.asarray(scipy.linalg.solve_discrete_are(A, B, Q, R), dtype=float)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise SolverError(f"{who}: the DARE for the terminal cost failed: {e}") from e


def _snap(a: Array) -> Array:
    """Reference speeds and turn rates rounded to 1e-12: a constant reference's samples differ
    by rounding (~1e-16), and should give one prediction model, condensed once."""
    return np.round(a, 12) + 0.0  # + 0.0: no negative zero in the cache key


#: the entries a shared cache of condensed QPs keeps (:class:`TrackingMPC`'s ``qp_cache``):
#: more than a reference period of the study's tasks (e.g. 400 steps of the figure eight)
QP_CACHE_SHARED = 1024


class TrackingMPC(_ConstrainedMPC):
    r"""MPC1 and MPC2 of the fair study (issue 8) on the tracking IC's own model: the
    robot-frame error :math:`e` with the transformed inputs :math:`u` of
    :class:`~icmpc.models.TrackingModel`, its state box X, its input box U (so that v and
    omega stay inside their bounds for every e in X), the IC's terminal set (the robust
    :math:`\Omega` of the same LQR gain) and the DARE of the same centre system as terminal
    cost, over the same N as the IC's :math:`C_N`.

    The prediction model is the member of the model's family at the reference's own
    parameters, :math:`\omega = \omega_r`, :math:`\sigma = v_r`
    (:meth:`~icmpc.models.TrackingModel.member`; the linearization at e = 0 where
    :math:`\omega_r` is the middle of the reference's turn-rate range, as on the line and the
    circle; elsewhere one entry differs from it by :math:`\Delta t^2 (\omega_r -
    \bar\omega_r) v_r / 2`, about 5e-4 on the figure eight). (v_r, omega_r) are rounded to
    1e-12, so that a constant reference gives one model:

    - ``prediction="frozen"`` (MPC1): :math:`(v_r, \omega_r)` of the current reference point
      over the whole horizon;
    - ``prediction="time-varying"`` (MPC2): :math:`(v_r, \omega_r)` of the reference points
      k + t along the horizon.

    On the line and the circle both are the same time-invariant MPC, condensed once. The
    controller is called with the error and the reference window
    (``control(e, window)``, ``window`` from :meth:`~icmpc.references.Reference.sample` at
    the times k, k + 1, ..., k + N); :func:`~icmpc.simulate.simulate_tracking` does this for
    it (``uses_reference``). Every state of the IC's robust :math:`C_N` is feasible (the
    robust set is controllable for every member sequence; tested).

    The condensed QP of each prediction model is computed once and kept (64 models). A
    reference that varies along the horizon (MPC2, or MPC1 off the line and the circle)
    needs one per time index; ``qp_cache``, a dict shared by many controllers (e.g. all the
    closed loops of a sweep on one reference), keeps up to :data:`QP_CACHE_SHARED` of them
    for all, so each is condensed once per process rather than once per start. Its entries
    are keyed by the model (its corners, X, U and dt), the weights, the horizon, the terminal
    set and cost, and the window, so controllers of other designs may share it; they are
    read only (the same state gives the same input with or without it).

    The design's domain (issue 19): each new window's speeds and turn rates are checked
    against the model's reference range (:class:`~icmpc.models.ReferenceRange`, relative
    1e-9) before its QP is built; outside it, a DimensionError says which quantity and how
    to fix it, unless ``check_domain=False`` (the design's guarantee does not hold then).
    The held reference of ``simulate_tracking(..., on_infeasible="freeze")`` is accepted:
    that run marks its held steps."""

    uses_reference = True

    def __init__(
        self,
        model: TrackingModel,
        Q: ArrayLike,
        R: ArrayLike,
        N: int,
        terminal: Polytope | None,
        prediction: Literal["frozen", "time-varying"] = "frozen",
        P: ArrayLike | None = None,
        qp_cache: MutableMapping[bytes, Any] | None = None,
        check_domain: bool = True,
    ) -> None:
        who = "TrackingMPC"
        if not isinstance(check_domain, bool):
            raise DimensionError(f"{who}: check_domain must be True or False, got {check_domain!r}")
        self.check_domain = check_domain
        if not isinstance(model, TrackingModel):
            raise DimensionError(
                f"{who}: model must be a TrackingModel, got {type(model).__name__}"
            )
        self.prediction = one_of(who, "prediction", prediction, ("frozen", "time-varying"))
        Q_ = np.asarray(Q, dtype=float)
        R_ = np.asarray(R, dtype=float)
        Q_ = np.diag(Q_) if Q_.ndim == 1 else Q_
        R_ = np.diag(R_) if R_.ndim == 1 else R_
        Q_, R_ = self._setup(who, 3, 2, N, Q_, R_, model.X, model.U, terminal)
        self.model = model
        self.P = _terminal_cost(who, *model.centre, Q_, R_, P)  # the IC's K: the same system
        if qp_cache is not None and not isinstance(qp_cache, MutableMapping):
            raise DimensionError(
                f"{who}: qp_cache must be a mutable mapping (e.g. a dict) or None, got "
                f"{type(qp_cache).__name__}"
            )
        self._shared = qp_cache is not None
        # the cache's keys carry what the condensed QP is built from besides the window (the
        # model's corners, its X and U, the weights, the terminal set and cost, N, dt), so
        # TrackingMPCs of other designs can share one
        h = hashlib.sha256()
        parts = (*model.A, *model.B, self._Fx, self._gx, self._Fu, self._gu, Q_, R_, self.P)
        for a in (*parts, *self._terminal_rows(), np.array([model.dt])):
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        h.update(str(self.N).encode())
        self._tag = h.digest()
        self._cache: MutableMapping[bytes, Any] = {} if qp_cache is None else qp_cache
        self._keys: dict[bytes, bytes] = {}  # a window's raw samples -> its cache key

    def _forget(self) -> None:
        self._keys = {}
        if not self._shared:  # a cache of its own: the copy starts with its own
            self._cache = {}

    def _terminal_rows(self) -> tuple[Array, ...]:
        return () if self._terminal is None else tuple(self._terminal)

    def _qp_for(self, v_r: Array, omega_r: Array) -> _CondensedQP:
        key = self._tag + np.concatenate([v_r, omega_r]).tobytes()
        qp = self._cache.get(key)
        if qp is None:
            if self.check_domain:  # once per window: a cached one was checked
                self._check_window(v_r, omega_r)
            As, Bs = self.model.member(omega_r, v_r)
            qp = self._condensed(As, Bs, self.P)
            # a time-varying reference: keep the newest only (a shared cache holds one
            # reference period: its condensed QPs are computed once for every start)
            if len(self._cache) >= (QP_CACHE_SHARED if self._shared else 64):
                # (a cache shared by threads may change under the iteration)
                with contextlib.suppress(RuntimeError, StopIteration):
                    self._cache.pop(next(iter(self._cache)), None)
            self._cache[key] = qp
        return qp

    def _check_window(self, v_r: Array, omega_r: Array) -> None:
        """A DimensionError when the window's speeds or turn rates leave the design's
        reference range (relative 1e-9), except the held reference of
        ``simulate_tracking(..., on_infeasible="freeze")`` (zero turn rate, speed at most
        1e-9), which that run marks as given up (``Trajectory.frozen``)."""
        if float(np.max(v_r)) <= 1e-9 and not np.any(omega_r):
            return
        actual = ReferenceRange(
            float(np.min(v_r)), float(np.max(v_r)), float(np.min(omega_r)), float(np.max(omega_r))
        )
        problems = self.model.reference.outside(actual)
        if problems:
            raise DimensionError(
                "TrackingMPC: the reference window is outside the design's domain: "
                + "; ".join(problems)
                + "; build the model for this reference with tracking_model(reference_range("
                "reference), ...), or pass check_domain=False to run without the design's "
                "guarantee"
            )

    def _window(self, window: RefSamples) -> tuple[Array, Array]:
        if not isinstance(window, RefSamples):
            raise DimensionError(
                f"TrackingMPC: window must be RefSamples (Reference.sample at k, ..., k + N), "
                f"got {type(window).__name__}"
            )
        if self.prediction == "frozen":
            v0, w0 = _snap(np.array(window.v[:1], dtype=float)), _snap(np.array(window.omega[:1]))
            return np.full(self.N, v0[0]), np.full(self.N, w0[0])
        if window.t.shape[0] < self.N:
            raise DimensionError(
                f"TrackingMPC (time-varying) needs {self.N} reference samples (the horizon), "
                f"got {window.t.shape[0]}"
            )
        return _snap(np.array(window.v[: self.N], dtype=float)), _snap(
            np.array(window.omega[: self.N], dtype=float)
        )

    def _qp_of(self, window: RefSamples) -> _CondensedQP:
        """The condensed QP of a window. The window's raw samples (the N speeds and turn
        rates it predicts with, as bytes) are remembered with the cache key of their rounded
        values (:func:`_snap`), so a window seen before costs two dictionary look-ups
        instead of the rounding (about 30 us of the step); the QP is the same either way."""
        if not isinstance(window, RefSamples):
            raise DimensionError(
                f"TrackingMPC: window must be RefSamples (Reference.sample at k, ..., k + N), "
                f"got {type(window).__name__}"
            )
        n = 1 if self.prediction == "frozen" else self.N
        if window.t.shape[0] < n:
            what = f"{n} reference samples (the horizon)" if n > 1 else "a reference sample"
            raise DimensionError(
                f"TrackingMPC ({self.prediction}) needs {what}, got {window.t.shape[0]}"
            )
        raw = window.v[:n].tobytes() + window.omega[:n].tobytes()
        key = self._keys.get(raw)
        if key is not None:
            hit: _CondensedQP | None = self._cache.get(key)
            if hit is not None:
                return hit
        v_r, omega_r = self._window(window)
        qp = self._qp_for(v_r, omega_r)
        if len(self._keys) >= 4096:
            self._keys.pop(next(iter(self._keys)))
        self._keys[raw] = self._tag + np.concatenate([v_r, omega_r]).tobytes()
        return qp

    def is_feasible(self, e: ArrayLike, window: RefSamples, tol: float = 1e-9) -> bool:
        """Whether some admissible input sequence meets every constraint from e."""
        qp = self._qp_of(window)
        return self._feasible(qp, check_state(e, 3, "TrackingMPC"), tol)

    def control(self, e: ArrayLike, window: RefSamples) -> MPCResult:
        """The transformed input u (in U) for the robot-frame error e; the feed-forward is
        added back by :meth:`~icmpc.models.TrackingModel.plant_inputs`."""
        t0 = time.perf_counter()
        x = check_state(e, 3, "TrackingMPC")
        return self._solve(self._qp_of(window), x, t0)
