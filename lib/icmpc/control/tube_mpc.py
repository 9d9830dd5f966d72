r"""Tube MPC on the tracking error model with the tracking IC's guarantee (issue 16).

Two tube constructions, both on the robot-frame error model of
:class:`~icmpc.models.TrackingModel` and both predicting with its centre system
:math:`(A_0, B_0)` (the mean of the four corner systems):

- **The rigid tube** (Mayne, Seron and Rakovic, "Robust model predictive control of
  constrained linear systems with bounded disturbances", Automatica 41 (2005) 219-224): the
  nominal model sees the disturbance :math:`\bar w = w + (A_i - A_0) e + (B_i - B_0) u`, bounded
  over :math:`X \times U` (:func:`mismatch_bound`, interval arithmetic, exact for the boxes);
  the tube cross-section is a robust positively invariant set Z of
  :math:`A_K = A_0 + B_0 K` under that box. :func:`rigid_tube_extent` gives the exact support
  of the minimal RPI set along each axis, :math:`h_{Z_\infty}(\pm e_k) = \sum_{t \ge 0}
  |e_k^T A_K^t|\,\bar w` (a box disturbance); where it exceeds X's half-width, X - Z is
  empty for every RPI set Z and the rigid tube has no feasible state.
- **The homothetic tube** with a state-dependent disturbance (:class:`TubeMPC`; Rakovic,
  Kouvaritakis, Cannon, Panos and Findeisen, "Parameterized tube model predictive control",
  IEEE TAC 57 (2012) 2746-2761, and Fleming, Kouvaritakis and Cannon, "Robust tube MPC for
  linear systems with multiplicative uncertainty", IEEE TAC 60 (2015) 1087-1092): the
  cross-sections are :math:`z_k \oplus \alpha_k S`, the scaling :math:`\alpha_k \ge 0` a
  decision variable, and the mismatch is bounded over the tube itself, not over X x U.
  This is what keeps the tube non-empty here: the mismatch is 0.05 per unit of error
  per step, far above W (about 0.004), but it vanishes with the error.

The homothetic tube's conditions (:math:`S = \{s : F_S s \le g_S\}`, rows j, corner systems
i, :math:`h_P(d) = \max_{x \in P} d^T x`). With :math:`e = z + s`, :math:`u = v + K s` and
the exact error step inside the embedding :math:`e^+ = \sum_i \lambda_i (A_i e + B_i u) + w`,

.. math::

    s^+ = e^+ - (A_0 z + B_0 v) = \sum_i \lambda_i \big[(A_i - A_0) z + (B_i - B_0) v
    + (A_i + B_i K) s\big] + w,

so :math:`s_k \in \alpha_k S` implies :math:`s_{k+1} \in \alpha_{k+1} S` whenever, for every
i and j,

.. math::

    F_{S,j} (A_i - A_0) z_k + F_{S,j} (B_i - B_0) v_k + c_{ij}\,\alpha_k + h_W(F_{S,j}^T)
    \le g_{S,j}\,\alpha_{k+1}, \qquad c_{ij} = h_S\big((A_i + B_i K)^T F_{S,j}^T\big),

linear in :math:`(z_k, v_k, \alpha_k, \alpha_{k+1})` (the maximum over the convex weights
is attained at a corner). The constraints :math:`z_k \oplus \alpha_k S \subseteq X` and
:math:`v_k \oplus \alpha_k K S \subseteq U` keep the error and the input where the
embedding is sound. Terminal set: :math:`z_N \in \beta S`, :math:`\alpha_N \le \bar\alpha`
with :math:`(\beta, \bar\alpha)` from a 2-variable LP such that the appended step
(:math:`v_N = K z_N`, :math:`z_{N+1} = A_K z_N`, :math:`\alpha_{N+1} = \bar\alpha`) meets
every condition (S is positively invariant for :math:`A_K`); the shape S is the maximal
robust invariant set of :math:`u = K e` for the corner systems under an enlarged box
:math:`W_S = W + m\,[-1, 1]^3` (m > 0), so that it is strictly contractive in every
direction (with S = Omega
itself the contraction is exactly 1 on Omega's tight facets and the terminal set collapses
to :math:`z_N = 0`). The first centre :math:`z_0` is a decision variable with
:math:`e - z_0 \in \alpha_0 S` (as in Mayne et al.), the cost the nominal
:math:`\sum_k z_k^T Q z_k + v_k^T R v_k + z_N^T P z_N` (P of the DARE of the centre system)
plus :math:`\epsilon \sum_k \alpha_k^2`, and the applied input is
:math:`u = v_0^* + K (e - z_0^*)`.

Guarantee (for the exact unicycle, through the sound embedding): from every feasible state
the constraints hold at every step and the problem stays feasible (recursive feasibility by
the shifted tube and the terminal step). With ``dual_mode`` (default) the ancillary law
:math:`u = K e` is used inside the IC's :math:`\Omega`, which is robustly invariant under it,
so a state that reaches :math:`\Omega` stays there. That the state reaches :math:`\Omega` is
observed in the closed loops, not proven: the nominal cost decreases, which drives the
centre :math:`z` to 0, not the tube's scaling.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import daqp
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .._check import positive_float, positive_int
from .._lp import solve_lp
from ..errors import DimensionError, EmptySetError, InfeasibleError, SolverError
from ..models import TrackingModel
from ..polytope import Polytope, ProjectionBounds
from ..sets import lqr_invariant_set
from .base import InPlaceViews, InputSet, MPCResult, check_state, fast_result
from .interpolation import ICDesign

__all__ = ["TubeMPC", "TubeResult", "mismatch_bound", "rigid_tube_extent"]

Array = NDArray[np.float64]


def mismatch_bound(model: TrackingModel) -> Array:
    r"""The largest :math:`|(A_i - A_0) e + (B_i - B_0) u|` per axis over the boxes X and U and
    the corner systems i: what the centre system's prediction misses beyond W, bounded
    exactly (a linear function's maximum over a box is :math:`|r^T c| + |r|^T h`, c the box's
    centre, h its half-widths; the convex weights' maximum is at a corner)."""
    A0, B0 = model.centre
    lo_u, hi_u = _box(model.U)
    cu, hu = (lo_u + hi_u) / 2, (hi_u - lo_u) / 2
    out = np.zeros(3)
    for Ai, Bi in zip(model.A, model.B, strict=True):
        dA, dB = Ai - A0, Bi - B0
        out = np.maximum(out, np.abs(dA) @ model.e_max + np.abs(dB @ cu) + np.abs(dB) @ hu)
    return out


def rigid_tube_extent(
    A_K: ArrayLike, w: ArrayLike, tol: float = 1e-12, max_terms: int = 100_000
) -> Array:
    r"""The support of the minimal robust positively invariant set of
    :math:`s^+ = A_K s + \bar w`, :math:`|\bar w_i| \le w_i`, along each axis:
    :math:`h(\pm e_k) = \sum_{t \ge 0} |e_k^T A_K^t|\, w` (the mRPI set is the limit of
    :math:`\bigoplus_t A_K^t W`, and a box's support in direction d is :math:`|d|^T w`).
    The partial sum, stopped when a term falls below ``tol`` times the sum, is a lower bound
    (every term is nonnegative); the neglected tail is about ``tol / (1 - rho)`` of it for a
    spectral radius rho (for the study's closed loops, below 1e-9). Every RPI set of this
    system contains the mRPI set, so where the extent reaches X's half-width the tightened
    set X - Z is empty for every choice of Z: no rigid tube exists.

    Raises
    ------
    DimensionError
        If A_K is not strictly stable (spectral radius above 1 - 1e-9: a rotation, say, whose
        mRPI set is unbounded).
    SolverError
        If the sum has not settled after ``max_terms`` terms (a radius very close to 1)."""
    A = np.asarray(A_K, dtype=float)
    w_ = np.asarray(w, dtype=float)
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    if rho >= 1 - 1e-9:
        raise DimensionError(
            f"rigid_tube_extent: A_K must be strictly stable, spectral radius {rho:.12g}: the "
            "minimal RPI set is unbounded or its sum does not settle"
        )
    total = np.zeros(A.shape[0])
    P = np.eye(A.shape[0])
    for _ in range(int(max_terms)):
        term = np.abs(P) @ w_
        total += term
        P = P @ A
        if np.max(term) <= tol * max(float(np.max(total)), 1e-300):
            return total
    raise SolverError(
        f"rigid_tube_extent: the sum did not settle in {max_terms} terms (spectral radius "
        f"{rho:.12g}); raise max_terms or tol"
    )


def _box(P: Polytope) -> tuple[Array, Array]:
    V = P.vertices
    return V.min(axis=0), V.max(axis=0)


@dataclass(frozen=True)
class TubeResult(MPCResult):
    """A tube MPC step: the tube's first centre z0, its scaling alpha0 and whether the
    ancillary law alone acted (inside Omega, ``dual_mode``)."""

    z0: Array = field(default_factory=lambda: np.zeros(0))
    alpha0: float = 0.0
    #: the scalings alpha_0..alpha_N of the planned tube (empty in the ancillary mode)
    alpha_plan: Array = field(default_factory=lambda: np.zeros(0))
    ancillary: bool = False


class TubeMPC(InPlaceViews):
    r"""Homothetic tube MPC on a tracking IC's model and design (see the module docstring
    for the conditions and the guarantee).

    Parameters
    ----------
    model
        The :class:`~icmpc.models.TrackingModel` the design was built on.
    design
        The tracking IC's design (:func:`~icmpc.control.design_tracking_ic`): its LQR gain
        K (the ancillary law) and its Omega (the dual mode).
    Q, R
        Weights of the nominal cost (diagonals or matrices), as the other MPCs of the study.
    N
        Horizon.
    shape_margin
        The tube's shape S is the robust invariant set of u = K e under the box
        :math:`W_S = w_{max} + m` per axis, m = ``shape_margin`` (default: half of
        :math:`\max w_{max}`, divided by 4 up to five times while the set is empty); larger W_S
        makes S smaller and more contractive.
    alpha_weight
        :math:`\epsilon`, the cost on the scalings (keeps the QP strictly convex).
    dual_mode
        Use u = K e inside the design's Omega (no QP).
    outer_directions
        If positive, an outer polytope of the feasible set from its support in this many
        directions (one LP each over the lifted set, at construction; a margin of 1e-6
        relative above each LP's value): a state outside it is refused without the QP and
        the phase-1 LP (a proof of infeasibility: the feasible set lies inside it). For
        sweeps where most starts are infeasible.
    """

    _unpicklable = ("_ws",)

    def __init__(
        self,
        model: TrackingModel,
        design: ICDesign,
        Q: ArrayLike,
        R: ArrayLike,
        N: int,
        shape_margin: float | None = None,
        alpha_weight: float = 1e-4,
        dual_mode: bool = True,
        outer_directions: int = 0,
    ) -> None:
        who = "TubeMPC"
        self._views = {}
        if not isinstance(model, TrackingModel):
            raise DimensionError(
                f"{who}: model must be a TrackingModel, got {type(model).__name__}"
            )
        if not isinstance(design, ICDesign) or design.K.shape != (2, 3):
            raise DimensionError(
                f"{who}: design must be the tracking IC's ICDesign (design_tracking_ic), got "
                f"{type(design).__name__}"
            )
        self.N = N = positive_int(who, "the horizon N", N)
        self.alpha_weight = positive_float(who, "alpha_weight", alpha_weight)
        Q_ = np.asarray(Q, dtype=float)
        R_ = np.asarray(R, dtype=float)
        self.Q = np.diag(Q_) if Q_.ndim == 1 else Q_
        self.R = np.diag(R_) if R_.ndim == 1 else R_
        if self.Q.shape != (3, 3) or self.R.shape != (2, 2):
            raise DimensionError(f"{who}: Q must be 3 x 3 and R 2 x 2 (or their diagonals)")
        self.model, self.design, self.dual_mode = model, design, bool(dual_mode)
        K = np.asarray(design.K, dtype=float)
        self.K = K
        A0, B0 = model.centre
        self.A0, self.B0 = A0, B0
        self.A_K = A0 + B0 @ K
        try:
            self.P = np.asarray(scipy.linalg.solve_discrete_are(A0, B0, self.Q, self.R))
        except (np.linalg.LinAlgError, ValueError) as e:
            raise SolverError(f"{who}: the DARE for the terminal cost failed: {e}") from e
        # the sizes that decide the tubes (kept for the study's report)
        self.w_max = np.asarray(model.w_max, dtype=float)
        self.mismatch = mismatch_bound(model)
        self.rigid_extent = rigid_tube_extent(self.A_K, self.w_max + self.mismatch)
        self.rigid_empty = bool(np.any(self.rigid_extent >= model.e_max))
        # the shape S: robust invariant under an enlarged disturbance box; by default the
        # margin half of max w_max, divided by 4 (up to five times) until the set is not empty
        if shape_margin is None:
            margins = [0.5 * float(np.max(self.w_max)) * 0.25**t for t in range(6)]
        else:
            margins = [positive_float(who, "shape_margin", shape_margin)]
        S: Polytope | None = None
        for m_ in margins:
            ws = self.w_max + m_
            WS = Polytope(np.vstack([np.eye(3), -np.eye(3)]), np.concatenate([ws, ws]))
            try:
                S = lqr_invariant_set(model.A, model.B, K, model.X, model.U, WS, model.D)
                break
            except (EmptySetError, InfeasibleError) as e:
                err = e
        if S is None:
            raise EmptySetError(
                f"{who}: the tube shape (the robust invariant set of u = K e under the box "
                f"w_max + m per axis) is empty for m in {[round(x, 6) for x in margins]}: "
                f"give a smaller shape_margin: {err}"
            ) from err
        self.shape_margin = float(m_)
        self.S = S
        Fs, gs, _ = S._normalized
        VS = S.vertices
        self._Fs, self._gs = Fs, gs

        def hS(D: Array) -> Array:
            return np.asarray((VS @ D.T).max(axis=0))

        nS = Fs.shape[0]
        hw = np.abs(Fs) @ self.w_max
        c = np.array([hS(Fs @ (Ai + Bi @ K)) for Ai, Bi in zip(model.A, model.B, strict=True)])
        dl = np.array(
            [hS(Fs @ (Ai - A0 + (Bi - B0) @ K)) for Ai, Bi in zip(model.A, model.B, strict=True)]
        )
        Fx, gx, _ = model.X._normalized
        Fu, gu, _ = model.U._normalized
        hSx, hSu = hS(Fx), hS(Fu @ K)
        self.contraction = float(np.max(c / gs[None, :]))
        # terminal (beta, abar): the appended step v = K z, z+ = A_K z, alpha+ = abar meets the
        # tube rows (for z in beta S, alpha <= abar), X and U; maximize beta + abar, then beta
        G_t = np.vstack(
            [
                np.column_stack([dl.ravel(), (c - gs[None, :]).ravel()]),
                np.column_stack([hSx, hSx]),
                np.column_stack([hSu, hSu]),
            ]
        )
        h_t = np.concatenate([-np.tile(hw, len(model.A)), gx, gu])
        # the LPs see the rows tightened far above HiGHS' feasibility tolerance (1e-7), so
        # that their solution meets the exact rows; checked below
        h_in = h_t - 1e-6 * (1.0 + np.abs(h_t))
        res = solve_lp(np.array([-1.0, -1.0]), G_t, h_in, lb=np.zeros(2))
        if res.status != "optimal" or res.x is None:
            raise EmptySetError(f"{who}: no terminal set for the tube ({res.status})")
        best = -res.fun
        res2 = solve_lp(
            np.array([-1.0, 0.0]),
            np.vstack([G_t, [[-1.0, -1.0]]]),
            np.concatenate([h_in, [-(best * (1 - 1e-6))]]),
            lb=np.zeros(2),
        )
        x_t = res2.x if res2.status == "optimal" and res2.x is not None else res.x
        self.beta, self.alpha_bar = float(max(x_t[0], 0.0)), float(max(x_t[1], 0.0))
        slack = h_t - G_t @ np.array([self.beta, self.alpha_bar])
        if np.min(slack) < 0:
            raise SolverError(
                f"{who}: the terminal set (beta {self.beta:.3g}, alpha_bar {self.alpha_bar:.3g}) "
                f"misses its conditions by {-np.min(slack):.3g}"
            )
        # the QP in y = [z0 (3), v_0..v_{N-1} (2N), alpha_0..alpha_N (N + 1)]
        n, m = 3, 2
        dim = n + N * m + N + 1
        ia = n + N * m
        self._dim, self._ia = dim, ia
        Zs = []
        Ap = [np.linalg.matrix_power(A0, k) for k in range(N + 1)]
        for k in range(N + 1):
            M = np.zeros((n, dim))
            M[:, :n] = Ap[k]
            for t in range(k):
                M[:, n + t * m : n + (t + 1) * m] = Ap[k - 1 - t] @ B0
            Zs.append(M)
        rows: list[Array] = []
        rhs: list[Array] = []

        def V(k: int) -> Array:
            M = np.zeros((m, dim))
            M[:, n + k * m : n + (k + 1) * m] = np.eye(m)
            return M

        def Al(k: int) -> Array:
            M = np.zeros(dim)
            M[ia + k] = 1.0
            return M

        # the initial rows first: F_S (e - z0) <= g_S alpha0, i.e. -F_S z0 - g_S alpha0 <= -F_S e
        G0 = np.zeros((nS, dim))
        G0[:, :n] = -Fs
        G0[:, ia] = -gs
        rows.append(G0)
        rhs.append(np.zeros(nS))
        for k in range(N):
            for i, (Ai, Bi) in enumerate(zip(model.A, model.B, strict=True)):
                rows.append(
                    Fs @ (Ai - A0) @ Zs[k]
                    + Fs @ (Bi - B0) @ V(k)
                    + np.outer(c[i], Al(k))
                    - np.outer(gs, Al(k + 1))
                )
                rhs.append(-hw)
        for k in range(N + 1):
            rows.append(Fx @ Zs[k] + np.outer(hSx, Al(k)))
            rhs.append(gx)
        for k in range(N):
            rows.append(Fu @ V(k) + np.outer(hSu, Al(k)))
            rhs.append(gu)
        rows.append(Fs @ Zs[N])
        rhs.append(self.beta * gs)
        rows.append(Al(N)[None, :])
        rhs.append(np.array([self.alpha_bar]))
        Aa = np.zeros((N + 1, dim))
        Aa[:, ia:] = -np.eye(N + 1)
        rows.append(Aa)
        rhs.append(np.zeros(N + 1))
        G = np.vstack(rows)
        h = np.concatenate(rhs)
        nr = np.linalg.norm(G, axis=1)
        nr[nr == 0] = 1.0
        self._G, self._h, self._nr, self._n0 = G / nr[:, None], h / nr, nr, nS
        self._Fs0 = -Fs / nr[:nS, None]  # the initial rows' right-hand side: this times e
        # the cost
        H = np.zeros((dim, dim))
        for k in range(N):
            H += Zs[k].T @ self.Q @ Zs[k]
            Vk = V(k)
            H += Vk.T @ self.R @ Vk
        H += Zs[N].T @ self.P @ Zs[N]
        H[ia:, ia:] += self.alpha_weight * np.eye(N + 1)
        self._H = 2.0 * 0.5 * (H + H.T)
        Fo, go, _ = design.Omega._normalized
        # Omega's robust invariance is certified to 1e-9 (design_tracking_ic): a successor
        # may leave it by that much, and Omega's own vertices lie on it to rounding
        self._Fo, self._go_tol = Fo, go + 1e-9 * float(np.max(go))
        self.inputs = InputSet(Fu, gu)
        self._Fx, self._gx = Fx, gx
        self._ws: Any = None
        self._outer: tuple[Array, Array] | None = None
        if outer_directions:
            self._outer = self._outer_bound(positive_int(who, "outer_directions", outer_directions))

    def _outer_bound(self, k: int) -> tuple[Array, Array]:
        """Rows D e <= h of an outer polytope of the feasible set: h_i the support of the
        lifted set {(e, y): e in X, the tube's rows} in direction d_i, plus a margin."""
        from ..sets import sphere_directions

        D = sphere_directions(3, max(k, 6))
        A, b = self._lifted()
        hd = np.empty(D.shape[0])
        for i, d in enumerate(D):
            res = solve_lp(-np.concatenate([d, np.zeros(self._dim)]), A, b)
            if res.status != "optimal" or res.x is None:
                raise SolverError(f"TubeMPC: the support LP of the feasible set is {res.status}")
            hd[i] = -res.fun
        return D, hd + 1e-6 * (1.0 + np.abs(hd))

    def _lifted(self) -> tuple[Array, Array]:
        """Rows A (e, y) <= b of the lifted set {(e, y): e in X, y a tube from e}: its
        projection onto e is the feasible set."""
        n0, G, h = self._n0, self._G, self._h
        A = np.zeros((G.shape[0] + self._Fx.shape[0], 3 + self._dim))
        A[:n0, :3] = -self._Fs0
        A[: G.shape[0], 3:] = G
        A[G.shape[0] :, :3] = self._Fx
        return A, np.concatenate([h, self._gx])

    def feasible_set_bounds(self, max_lps: int = 300) -> ProjectionBounds:
        r"""Polytopes inside and around the tube MPC's feasible set in e (the states from
        which a tube exists), from at most ``max_lps`` support LPs over the lifted set
        (:meth:`~icmpc.polytope.Polytope.project_bounds`). The feasible set is a polytope,
        the projection of the lifted set from :math:`3 + 3 + 3N + 1` dimensions onto e; its
        exact form has more vertices than LPs one can afford (about 0.03 s each, warm, at
        N = 20), so its volume is given as the interval ``bounds.volume``.

        Raises
        ------
        EmptySetError
            If no tube exists from any state (the lifted set is empty)."""
        A, b = self._lifted()
        P = Polytope(A, b)
        if P.is_empty:
            raise EmptySetError("TubeMPC: no tube exists from any state: the feasible set is empty")
        return P.project_bounds([0, 1, 2], max_lps=positive_int("TubeMPC", "max_lps", max_lps))

    def _outside_outer(self, x: Array) -> bool:
        return self._outer is not None and bool(np.any(self._outer[0] @ x > self._outer[1]))

    @property
    def n_rows(self) -> int:
        """The QP's constraint rows."""
        return int(self._G.shape[0])

    def _rhs(self, e: Array) -> Array:
        b: Array = self._h.copy()
        b[: self._n0] += self._Fs0 @ e
        return b

    def _phase1(self, b: Array) -> float:
        """min t s.t. G y <= b + t (normalized rows), by HiGHS cold: t <= tol iff feasible."""
        return self._phase1_point(b)[0]

    def _phase1_point(self, b: Array) -> tuple[float, Array]:
        """The phase-1 LP's value t and its point y (zeros where it has none)."""
        d = self._dim
        cst = np.zeros(d + 1)
        cst[-1] = 1.0
        G = self._G
        res = solve_lp(
            cst, np.hstack([G, -np.ones((G.shape[0], 1))]), b, lb=np.r_[np.full(d, -np.inf), -1.0]
        )
        if res.status != "optimal" or res.x is None:
            return float("inf"), np.zeros(d)
        return float(res.x[-1]), np.asarray(res.x[:d], dtype=float)

    def is_feasible(self, e: ArrayLike, tol: float = 1e-9) -> bool:
        """Whether a tube from e exists (e in X and the phase-1 LP, rows normalized)."""
        x = check_state(e, 3, "TubeMPC")
        if np.any(self._Fx @ x > self._gx * (1 + tol)) or self._outside_outer(x):
            return False
        return self._phase1(self._rhs(x)) <= tol

    def control(self, e: ArrayLike) -> TubeResult:
        """The input u = v0* + K (e - z0*) (inside U) for the robot-frame error e; inside
        the design's Omega (``dual_mode``) u = K e. Raises InfeasibleError when no tube
        exists (confirmed by a cold phase-1 LP)."""
        t0 = time.perf_counter()
        x = check_state(e, 3, "TubeMPC")
        if np.any(self._Fx @ x > self._gx * (1 + 1e-9) + 1e-12):
            raise InfeasibleError(f"TubeMPC: e = {np.array2string(x, precision=4)} is outside X")
        if self.dual_mode and bool(np.all(self._Fo @ x <= self._go_tol)):
            u = self.inputs.admissible(self.K @ x)
            return fast_result(
                TubeResult,
                u=u,
                status="optimal",
                solve_time=time.perf_counter() - t0,
                cost=0.0,
                u_plan=np.zeros(0),
                z0=x.copy(),
                alpha0=0.0,
                alpha_plan=np.zeros(0),
                ancillary=True,
            )
        if self._outside_outer(x):
            raise InfeasibleError(
                f"TubeMPC: no tube from e = {np.array2string(x, precision=4)}: e is outside "
                "an outer polytope of the tube MPC's feasible set"
            )
        b = self._rhs(x)
        # cold every step (a new DAQP workspace): the same state gives the same input
        # whatever was solved before
        y, _, flag, _ = daqp.solve(
            self._H, np.zeros(self._dim), self._G, b, np.full(b.shape, -1e30), primal_tol=1e-10
        )
        status = "optimal"
        if int(flag) not in (1, 2):
            t, y_feas = self._phase1_point(b)
            if t > 1e-9:
                raise InfeasibleError(
                    f"TubeMPC: no tube from e = {np.array2string(x, precision=4)} (phase-1 "
                    f"infeasibility {t:.3g}): e is outside the tube MPC's feasible set"
                )
            y, _, flag, _ = daqp.solve(
                self._H,
                np.zeros(self._dim),
                self._G,
                b + max(t, 0.0) + 1e-12,
                np.full(b.shape, -1e30),
                primal_tol=1e-10,
            )
            if int(flag) not in (1, 2):
                # DAQP cycles (flag -2) on some states at the feasible set's boundary (two of
                # 10^4 uniform starts of the study's line): the phase-1 point is a tube, within
                # t <= 1e-9 of every row, as LinearMPC and TrackingMPC do
                y = y_feas
            status = "feasible"
        y = np.asarray(y, dtype=float)
        z0 = y[:3]
        v0 = y[3:5]
        u = self.inputs.admissible(v0 + self.K @ (x - z0))
        return fast_result(
            TubeResult,
            u=u,
            status=status,
            solve_time=time.perf_counter() - t0,
            cost=float(0.5 * y @ self._H @ y),
            u_plan=y[3 : self._ia],
            z0=z0,
            alpha0=float(y[self._ia]),
            alpha_plan=y[self._ia :].copy(),
            ancillary=False,
        )

    def sizes(self) -> dict[str, Any]:
        """What decides the tubes, as plain numbers: W, the mismatch, the rigid tube's mRPI
        extent (and whether X - Z is empty), the shape's facets and contraction, the terminal
        (beta, alpha_bar) and the QP's size."""
        return {
            "w_max": self.w_max.tolist(),
            "mismatch": self.mismatch.tolist(),
            "rigid_extent": self.rigid_extent.tolist(),
            "rigid_empty": self.rigid_empty,
            "shape_margin": self.shape_margin,
            "shape_facets": int(self._Fs.shape[0]),
            "shape_volume": float(self.S.volume),
            "contraction": self.contraction,
            "beta": self.beta,
            "alpha_bar": self.alpha_bar,
            "qp_rows": self.n_rows,
            "qp_vars": self._dim,
        }
