r"""Vertex control (Appendix B) and Minkowski-norm control (Appendix C)."""

from __future__ import annotations

import itertools
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import Delaunay

from ..errors import DimensionError, IcmpcError, InfeasibleError
from ..polytope import Polytope
from ..sets import MatrixOrVertices, _disturbance, _system, _tightened
from .base import (
    DEFAULT_LP_SOLVER,
    InPlaceViews,
    InputSet,
    MinkowskiResult,
    StepLP,
    StepQP,
    VertexResult,
    check_state,
    fast_result,
)

__all__ = ["MinkowskiControl", "VertexControl"]

Array = NDArray[np.float64]


def _outside(x: Array, gauge: float, what: str) -> InfeasibleError:
    return InfeasibleError(
        f"state x = {np.array2string(x, precision=4)} is outside {what}: its gauge is "
        f"{gauge:.4f} > 1. Start inside the set (gauge <= 1), or enlarge it (a longer N)."
    )


class VertexControl:
    r"""Vertex control on a polytope :math:`C_N = \{x : F_N x \le g_N\}` (Appendix B).

    Offline: a control value :math:`u_v \in U` at each vertex v of :math:`C_N`, chosen by the
    LP that contracts the successor most in the gauge of :math:`C_N` (the Minkowski-norm LP
    (C.1)/(C.2) of :class:`MinkowskiControl`, evaluated at the vertex),

    .. math::

        \min_{u \in U, \lambda} \lambda \quad \text{s.t.} \quad
        F_N (A_i v + B_i u) + \max_{w \in W} F_N D w \le \lambda g_N \quad \forall i,

    (for every vertex system: robust vertex control); and the simplicial partition of
    :math:`C_N` into the pyramids :math:`P^{(j)}` spanned by the origin and one facet
    (facets with more than n vertices are triangulated). Online, eqs. (B.6)–(B.7): the facet
    of maximal :math:`F_N x / g_N` selects the pyramid, and :math:`u = K^{(j)} x` with
    :math:`K^{(j)} = U^{(j)} (X^{(j)})^{-1}`.

    Raises
    ------
    IcmpcError
        If some vertex has no admissible input keeping it in :math:`C_N` (the set is not
        controlled invariant).
    """

    def __init__(
        self,
        A: MatrixOrVertices,
        B: MatrixOrVertices,
        C_N: Polytope,
        U: Polytope,
        W: Polytope | None = None,
        D: ArrayLike | None = None,
        tol: float = 1e-9,
    ) -> None:
        As, Bs = _system(A, B)
        assert Bs is not None
        n, m = Bs[0].shape
        if C_N.dim != n or U.dim != m:
            raise DimensionError(
                f"C_N must live in R^{n} and U in R^{m}, got R^{C_N.dim} and R^{U.dim}"
            )
        self.C_N = C_N.minimal()
        self.n, self.m, self.tol = n, m, tol
        F, g = self.C_N._normalized[0], self.C_N._normalized[1]
        if np.min(g) <= 0:
            raise IcmpcError("vertex control needs the origin in the interior of C_N")
        self._Fg = F / g[:, None]  # rows F_j / g_j of the gauge (B.6)
        V = self.C_N.vertices
        # the vertex values: the Minkowski-norm LP (C.1)/(C.2) at each vertex, solved by HiGHS
        mk = MinkowskiControl(As, Bs, self.C_N, U, W, D, tie_break="none", solver="highs", tol=1e-7)
        Uv = np.empty((V.shape[0], m))
        lam = np.empty(V.shape[0])
        self.U = U.minimal()
        self.inputs = InputSet(*self.U._normalized[:2])
        Ft, gt = _tightened(self.C_N, *_disturbance(W, D, n))
        for k, v in enumerate(V):
            # the LP's input made exactly admissible, and the successor's (worst-case) gauge
            # recomputed from it, not taken from the LP's lambda (HiGHS' 1e-7 tolerance)
            Uv[k] = self.inputs.admissible(mk.control(v).u)
            lam[k] = max(
                float(np.max((Ft @ (Ai @ v + Bi @ Uv[k]) + (g - gt)) / g))
                for Ai, Bi in zip(As, Bs, strict=True)
            )
        if np.max(lam) > 1 + 1e-9:  # a larger gauge could let c grow by as much
            k = int(np.argmax(lam))
            raise IcmpcError(
                f"C_N is not controlled invariant: vertex {V[k]} cannot be kept inside "
                f"(best successor gauge {lam[k]:.4f} > 1)"
            )
        self.vertex_values = Uv
        self.vertex_gauges = lam
        # simplicial partition: one pyramid per facet (triangulated when the facet has > n vertices)
        simplices: list[tuple[int, NDArray[np.int_]]] = []
        for j in range(F.shape[0]):
            on = np.flatnonzero(np.abs(V @ F[j] - g[j]) <= 1e-7 * max(1.0, g[j]))
            if on.size < n:
                raise IcmpcError(f"facet {j} of C_N has only {on.size} vertices (< n = {n})")
            if on.size == n:
                simplices.append((j, on))
                continue
            # triangulate the facet in its own (n-1)-dimensional coordinates
            P = V[on]
            c0 = P.mean(axis=0)
            _, _, Vt = np.linalg.svd(P - c0)
            Z = (P - c0) @ Vt[: n - 1].T
            if n - 1 == 1:
                order = np.argsort(Z[:, 0])
                for a, b2 in itertools.pairwise(order):
                    simplices.append((j, on[[a, b2]]))
            else:
                for tri in Delaunay(Z).simplices:
                    simplices.append((j, on[tri]))
        self.simplices = simplices
        S = len(simplices)
        self._Xinv = np.empty((S, n, n))
        self._K = np.empty((S, m, n))
        self._facet_of = np.array([j for j, _ in simplices])
        for s_idx, (_, idx) in enumerate(simplices):
            Xs = V[idx].T  # columns: the simplex's nonzero vertices
            Xinv = np.linalg.inv(Xs)
            self._Xinv[s_idx] = Xinv
            self._K[s_idx] = Uv[idx].T @ Xinv  # K^(j) = U^(j) (X^(j))^-1
        self._by_facet = [np.flatnonzero(self._facet_of == j) for j in range(F.shape[0])]

    @property
    def gains(self) -> Array:
        """The gains K^(j) of (B.7), one per simplex, shape (S, m, n)."""
        return self._K.copy()

    def gauge(self, x: Array) -> float:
        """Gauge of x in C_N, eq. (B.6)."""
        return max(0.0, float(np.max(self._Fg @ x)))

    def region(self, x: Array) -> int:
        """Index of the simplex that contains the ray through x (-1 at the origin)."""
        r = self._Fg @ x
        j = int(np.argmax(r))
        if r[j] <= 0:
            return -1
        cands = self._by_facet[j]
        if len(cands) == 1:
            return int(cands[0])
        beta = np.einsum("sij,j->si", self._Xinv[cands], x)
        return int(cands[int(np.argmax(np.min(beta, axis=1)))])

    def feedback(self, x: Array) -> Array:
        """The piecewise-linear law u = K^(j) x (B.7), without the membership check."""
        r = self._Fg @ x
        j = int(r.argmax())
        if r[j] <= 0:
            return np.zeros(self.m)
        cands = self._by_facet[j]
        if len(cands) == 1:
            return np.asarray(self._K[cands[0]] @ x)
        return np.asarray(self._K[self.region(x)] @ x)

    def control(self, x: ArrayLike) -> VertexResult:
        """Vertex control of state x ∈ C_N; raises InfeasibleError outside C_N."""
        t0 = time.perf_counter()
        x_ = check_state(x, self.n, "VertexControl")
        gam = self.gauge(x_)
        if gam > 1 + self.tol:
            raise _outside(x_, gam, "C_N")
        s = self.region(x_)
        u = np.zeros(self.m) if s < 0 else self.inputs.admissible(self._K[s] @ x_)
        return fast_result(
            VertexResult,
            u=u,
            status="optimal",
            solve_time=time.perf_counter() - t0,
            gauge=gam,
            region=s,
        )


class MinkowskiControl(InPlaceViews):
    r"""Minkowski-norm minimization control (Appendix C), nominal (C.1) and robust (C.2):

    .. math::

        \min_{u, \lambda} \lambda \quad \text{s.t.} \quad
        F_c (A_i x + B_i u) + \max_{w \in W} F_c D w \le \lambda g_c\ \ \forall i, \quad
        F_u u \le g_u.

    The minimizer is often not unique (a whole interval of inputs gives the same
    :math:`\lambda^*` when the successor's gauge is set by a facet the input cannot move in
    one step). Tie-breaks, among the inputs with :math:`\lambda \le \lambda^* + 10^{-9}`:

    - ``"max_norm"``: the report's remedy for idle control, the input of largest
      :math:`\|u\|_\infty`, by 2m more LPs that maximize :math:`\pm u_k`. It can chatter
      between :math:`\pm u_{max}` on such plateaus (seen on the seed's system).
    - ``"lqr"`` (default when ``K`` is given): the input closest to the LQR input K x,
      :math:`\min \|u - Kx\|_2^2` with :math:`\lambda = \lambda^* + 10^{-10}`, a strictly
      convex QP: its minimizer is unique, so the same state gives the same input whatever was
      solved before. It removes the chattering and becomes u = K x near the origin.
    - ``"none"``: the first LP's input.
    """

    def __init__(
        self,
        A: MatrixOrVertices,
        B: MatrixOrVertices,
        C: Polytope,
        U: Polytope,
        W: Polytope | None = None,
        D: ArrayLike | None = None,
        K: ArrayLike | None = None,
        tie_break: str | None = None,
        solver: str = DEFAULT_LP_SOLVER,
        tol: float = 1e-9,
    ) -> None:
        As, Bs = _system(A, B)
        assert Bs is not None
        n, m = Bs[0].shape
        if C.dim != n or U.dim != m:
            raise DimensionError(
                f"C must live in R^{n} and U in R^{m}, got R^{C.dim} and R^{U.dim}"
            )
        if tie_break is None:
            tie_break = "lqr" if K is not None else "max_norm"
        if tie_break not in ("max_norm", "lqr", "none"):
            raise DimensionError(
                f"tie_break must be 'max_norm', 'lqr' or 'none', got {tie_break!r}"
            )
        if tie_break == "lqr" and K is None:
            raise DimensionError("tie_break='lqr' needs the gain K")
        self.K = None if K is None else np.asarray(K, dtype=float).reshape(m, n)
        Wp, Dp = _disturbance(W, D, n)
        self.C = C.minimal()
        F, g = self.C._normalized[0], self.C._normalized[1]
        if np.min(g) <= 0:
            raise IcmpcError("Minkowski control needs the origin in the interior of the set C")
        Ft, gt = _tightened(self.C, Wp, Dp)
        self._margin = np.concatenate([g - gt for _ in As])  # disturbance margins per row
        self._FA = np.vstack([Ft @ Ai for Ai in As])
        self._Fg = F / g[:, None]
        Fu, gu, _ = U.minimal()._normalized
        self._gu = gu
        self._h = np.concatenate([np.zeros(self._FA.shape[0]), gu])
        self._h_var = self._h[: self._FA.shape[0]]
        self._views = {"_h_var": ("_h", slice(0, self._FA.shape[0]))}
        G = np.vstack(
            [np.hstack([Ft @ Bi, -g[:, None]]) for Bi in Bs]
            + [np.hstack([Fu, np.zeros((Fu.shape[0], 1))])]
        )
        lb = np.full(m + 1, -np.inf)
        lb[-1] = 0.0
        ub = np.full(m + 1, np.inf)
        c = np.zeros(m + 1)
        c[-1] = 1.0
        self.n, self.m, self.tol, self.tie_break = n, m, tol, tie_break
        # h(x) = [-margins; g_u] + [-F A; 0] x: a parametric LP (StepLP's polish is affine)
        self._lp = StepLP(
            c,
            G,
            lb,
            ub,
            solver,
            h0=np.concatenate([-self._margin, gu]),
            Hx=np.vstack([-self._FA, np.zeros((gu.shape[0], n))]),
        )
        # tie-break LPs, over the same rows and lambda <= lambda* + 1e-9
        Gt = np.vstack([G, np.eye(m + 1)[-1:]])
        if tie_break == "max_norm":  # maximize +-u_k
            self._tie = [
                StepLP(-s * np.eye(m + 1)[k], Gt, lb, ub, solver)
                for k in range(m)
                for s in (1.0, -1.0)
            ]
        elif tie_break == "lqr":  # min |u - K x|_2^2 with lambda fixed: a unique u
            self._tie_qp = StepQP(np.eye(m), G[:, :m])
            self._G_lam = G[:, m]
        self.inputs = InputSet(Fu, gu)

    def control(self, x: ArrayLike) -> MinkowskiResult:
        """Minkowski control of x ∈ C; raises InfeasibleError outside C."""
        t0 = time.perf_counter()
        x_ = check_state(x, self.n, "MinkowskiControl")
        gam = max(0.0, float(np.max(self._Fg @ x_)))
        if gam > 1 + self.tol:
            raise _outside(x_, gam, "the set C")
        h = self._h  # [-(F A x) - margins; g_u], filled in place (read only until next step)
        hv = self._h_var
        np.matmul(self._FA, x_, out=hv)
        np.negative(hv, out=hv)
        np.subtract(hv, self._margin, out=hv)
        z, _, flag = self._lp.solve(h, x_)
        if flag != 1:  # the message is only formatted on failure (it costs more than the LP)
            self._lp.require(flag, f"Minkowski control LP (C.1/C.2) at x = {x_}")
        u, lam = z[: self.m], float(z[self.m])
        if self.tie_break == "lqr" and self.K is not None:
            ut, ft = self._tie_qp.solve(-(self.K @ x_), h - self._G_lam * (lam + 1e-10))
            if ft == 1:
                u = ut
        elif self.tie_break == "max_norm":
            ht = np.concatenate([h, [lam + 1e-9]])
            for lp in self._tie:
                zt, _, ft = lp.solve(ht)
                if ft == 1 and np.max(np.abs(zt[: self.m])) > np.max(np.abs(u)) + 1e-12:
                    u = zt[: self.m]
        u = self.inputs.admissible(np.array(u, dtype=float))
        return fast_result(
            MinkowskiResult, u=u, status="optimal", solve_time=time.perf_counter() - t0, gauge=lam
        )
