r"""Explicit interpolation control: Algorithm 1's own output, "the state space partition of
:math:`C_N`" and "the feedback control laws over the partitions", evaluated online without
any optimization.

Offline. The optimal interpolation coefficient is the lower boundary of a convex hull,

.. math::

    c^*(x) = \min \{c : (x, c) \in H\}, \qquad
    H = \mathrm{conv}\big((C_N \times \{1\}) \cup (\Omega \times \{0\})\big) \subset
    \mathbb{R}^{n+1},

(:math:`x = c\,x_v + (1-c)\,x_o` with :math:`x_v \in C_N`, :math:`x_o \in \Omega` is exactly
:math:`(x, c) \in H`). H is the hull of the lifted vertices :math:`(v_i, 1)` of
:math:`C_N` and :math:`(o_k, 0)` of :math:`\Omega`; its *lower* facets (outward normal with
a negative c-component, other than the bottom :math:`\Omega \times \{0\}`) are the graph of
:math:`c^*` over :math:`C_N \setminus \Omega`, so :math:`c^*(x) = \max_j (a_j^T x + b_j)`
there. qhull returns these facets triangulated into n-simplices :math:`S_s` of lifted
vertices; over the projected simplex, the barycentric coordinates
:math:`\lambda(x) = T_s [x; 1]` are affine and give the split

.. math::

    c = \sum_{i \in V_s} \lambda_i, \qquad r_v = \sum_{i \in V_s} \lambda_i v_i, \qquad
    r_o = \sum_{k \in O_s} \lambda_k o_k,

(:math:`V_s`, :math:`O_s`: the simplex's vertices from :math:`C_N` and from
:math:`\Omega`), and the interpolated input of Algorithm 1, line 7,

.. math::

    u = \sum_{i \in V_s} \lambda_i\, u_v(v_i) + K \sum_{k \in O_s} \lambda_k o_k
      = L_s x + l_s,

with the vertex values :math:`u_v(v_i)` of vertex control (App. B). This is a valid IC
input everywhere (a vertex control on a triangulation of :math:`C_N` with the same vertex
values, interpolated with u = K x on :math:`\Omega`), so the successor's c does not exceed
c. In 2-D, where the split is unique (the facets of H that are not simplices are exactly
where it is not), it is the LP's input: vertex control's cones are then the facets' own
edges. In 3-D and up, qhull's triangulation of a facet of :math:`C_N` with more than n
vertices may differ from vertex control's (Delaunay), and u is then another valid IC input,
not the LP's (c is the same).

Online. One matrix-vector product gives the gauge of x in :math:`C_N` and the plane
:math:`a_s^T x + b_s` of every simplex; :math:`c^* = 0` (inside :math:`\Omega`) gives
u = K x; else the simplex of the largest plane, confirmed by its barycentric coordinates (the
nearly coplanar facets that qhull merges are searched when it is not), and one affine
evaluation.
"""

from __future__ import annotations

import itertools
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from .._io import atomic_write_text
from ..errors import IcmpcError
from ..polytope import Polytope
from .base import ICResult, check_state, ic_result
from .interpolation import ICDesign
from .vertex import VertexControl, _outside

__all__ = ["ExplicitInterpolationControl"]

Array = NDArray[np.float64]

#: c* at most this is c* = 0 (x in Omega, u = K x)
OMEGA_TOL = 1e-12
#: a barycentric coordinate above -BARY_TOL counts as inside the simplex
BARY_TOL = 1e-9
#: cells per axis of the point-location grid of the fast path (2-D and 3-D)
GRID_CELLS = {2: 64, 3: 20}
_F64 = np.dtype(np.float64)


@dataclass(frozen=True)
class _Partition:
    simplices: NDArray[np.int_]  # (S, n+1) indices into the lifted points
    facet_of: NDArray[np.int_]  # (S,) facet index of each simplex
    E: Array  # (F, n) facet functions c = E x + e
    e: Array  # (F,)
    T: Array  # (S, n+1, n+1) barycentric maps lambda = T [x; 1]
    L: Array  # (S, m + n, n) input laws u = L x + l (first m rows), then r_v = L x + l
    l: Array  # (S, m + n)
    a: Array  # (S, n) c = a x + b per simplex
    b: Array  # (S,)
    simplicial: NDArray[np.bool_]  # (F,) the facet is one simplex (a unique split)


@dataclass(frozen=True)
class _Grid:
    """Plain-Python data of the fast path (floats and tuples: no numpy call per step)."""

    lo: list[float]  # lower corner of the grid
    inv_h: list[float]  # 1 / cell size per axis
    k: int  # cells per axis
    cells: list[tuple[Any, ...]]  # (gauge rows, omega flag, omega rows, candidates)
    laws: list[tuple[Any, ...]]  # per simplex: (a..., b, ((L_u row..., l_u), ...), r_v rows...)
    box: list[tuple[float, float]] | None  # U as a box (else None: InputSet.admissible)
    box1: tuple[float, float] | None  # the bounds of a single input (m = 1, a box)
    gmax: float


class ExplicitInterpolationControl:
    r"""Explicit IC (module docstring): the partition of :math:`C_N \setminus \Omega` into
    simplices with one affine law each, and u = K x on :math:`\Omega`. Build it with
    :meth:`from_design` (nominal or robust design, any dimension that qhull handles in
    :math:`\mathbb{R}^{n+1}`), call :meth:`control` per step, :meth:`to_json` /
    :meth:`to_c_header` to export.

    Raises
    ------
    IcmpcError
        If qhull cannot build the hull, or a lower facet is degenerate.
    """

    def __init__(
        self,
        K: ArrayLike,
        Omega: Polytope,
        vertex_control: VertexControl,
        tol: float = 1e-9,
    ) -> None:
        self.Omega, self.C_N = Omega.minimal(), vertex_control.C_N
        n = self.C_N.dim
        self.n, self.tol = n, tol
        self.K = np.asarray(K, dtype=float).reshape(-1, n)
        self.m = self.K.shape[0]
        V = self.C_N.vertices
        Uv = vertex_control.vertex_values  # one per vertex of vertex_control.C_N, in order
        O = self.Omega.vertices
        self.inputs = vertex_control.inputs
        Fo, go, _ = self.Omega._normalized
        self._Fo, self._go_tol = Fo, go * (1 + tol)
        FN, gN, _ = self.C_N._normalized
        self._FgN = FN / gN[:, None]
        self._part = self._build(V, Uv, O)
        p = self._part
        # one product gives the gauge rows and every simplex's own plane c = a_s x + b_s:
        # [F_N/g_N; a] x + [0; b] (the simplices' planes, not qhull's facet equations: qhull
        # merges nearly coplanar facets, whose planes then differ by up to ~1e-6)
        self._M = np.vstack([self._FgN, p.a])
        self._off = np.concatenate([np.zeros(self._FgN.shape[0]), p.b])
        self._nF = self._FgN.shape[0]
        self._gmax = 1.0 + tol
        self._shape = (n,)
        self._Tx = np.ascontiguousarray(p.T[:, :, :n])
        self._Tc = np.ascontiguousarray(p.T[:, :, n])
        self._grid = self._build_grid() if n in GRID_CELLS else None
        self._fast = {2: self._fast2, 3: self._fast3}.get(n) if self._grid is not None else None

    @classmethod
    def from_design(cls, d: ICDesign) -> ExplicitInterpolationControl:
        """The explicit law of Algorithm 1 for a design of :func:`design_ic` (or
        :func:`design_tracking_ic`), with the (robust) vertex values of vertex control."""
        return cls(d.K, d.Omega, VertexControl(d.A, d.B, d.C_N, d.U, d.W, d.D))

    def _build(self, V: Array, Uv: Array, O: Array) -> _Partition:
        n = self.n
        nv = len(V)
        P = np.vstack([np.hstack([V, np.ones((nv, 1))]), np.hstack([O, np.zeros((len(O), 1))])])
        try:
            hull = ConvexHull(P, qhull_options="Qt")
        except QhullError as e:
            raise IcmpcError(f"qhull could not build the hull of the IC graph: {e}") from e
        eq = hull.equations  # rows [nx, nc, off]: nx x + nc c + off <= 0 inside
        scale = max(1.0, float(np.max(np.abs(P))))
        lower = (eq[:, n] < -1e-9) & (np.linalg.norm(eq[:, :n], axis=1) > 1e-9)
        idx = np.flatnonzero(lower)
        if idx.size == 0:
            raise IcmpcError("the IC graph has no interpolation facets (is C_N = Omega?)")
        # c = -(nx x + off) / nc on the facet; group coplanar simplices into facets
        E = -eq[idx, :n] / eq[idx, n][:, None]
        e0 = -eq[idx, n + 1] / eq[idx, n]
        key = np.round(np.hstack([E, e0[:, None]]) / (1e-9 * scale)).astype(np.int64)
        _, facet_of = np.unique(key, axis=0, return_inverse=True)
        facet_of = facet_of.reshape(-1)
        nF = int(facet_of.max()) + 1
        Ef = np.zeros((nF, n))
        ef = np.zeros(nF)
        Ef[facet_of] = E
        ef[facet_of] = e0
        simp = hull.simplices[idx]
        S = len(simp)
        T = np.empty((S, n + 1, n + 1))
        L = np.empty((S, self.m + n, n))  # rows: the input u, then the split r_v
        lc = np.empty((S, self.m + n))
        Yv = np.vstack([np.hstack([Uv, V]), np.hstack([O @ self.K.T, np.zeros((len(O), n))])])
        a = np.empty((S, n))
        b = np.empty(S)
        keep = np.ones(S, dtype=bool)
        for s, verts in enumerate(simp):
            Xs = np.vstack([P[verts, :n].T, np.ones((1, n + 1))])  # [x_i; 1] columns
            if abs(np.linalg.det(Xs)) < 1e-12 * scale**n:
                # a sliver: its projection has no volume (a nearly vertical facet of H);
                # the neighbouring regions cover its points
                keep[s] = False
                continue
            Ts = np.linalg.inv(Xs)  # lambda = Ts [x; 1]
            T[s] = Ts
            G = Yv[verts].T @ Ts  # u = sum lambda_i y_i, r_v = sum_{C_N vertices} lambda_i v_i
            L[s], lc[s] = G[:, :n], G[:, n]
            cv = P[verts, n] @ Ts  # c = sum lambda_i c_i
            a[s], b[s] = cv[:n], cv[n]
        simp, facet_of, T, L, lc, a, b = (
            simp[keep],
            facet_of[keep],
            T[keep],
            L[keep],
            lc[keep],
            a[keep],
            b[keep],
        )
        used = np.unique(facet_of)  # facets left with a region, renumbered
        renum = np.full(nF, -1)
        renum[used] = np.arange(used.size)
        facet_of = renum[facet_of]
        Ef, ef = Ef[used], ef[used]
        counts = np.bincount(facet_of, minlength=used.size)
        return _Partition(simp, facet_of, Ef, ef, T, L, lc, a, b, counts == 1)

    def _build_grid(self) -> _Grid:
        r"""The point-location grid of the fast path (:meth:`_fast2`, :meth:`_fast3`): a
        uniform grid over the bounding box of :math:`C_N`; each cell keeps the rows of the
        gauge of :math:`C_N` that can exceed 1 + tol in it, whether it lies in
        :math:`\Omega` (or meets it, with the rows of :math:`\Omega` that cross it), and
        the simplices that may meet it (each of its barycentric coordinates is >= 0
        somewhere in the cell, and their bounding boxes overlap), those holding the cell's
        centre first. Conservative: a candidate may miss the cell, never the reverse (the
        cells are widened by 1e-9 of their size)."""
        n, p = self.n, self._part
        k = GRID_CELLS[n]
        V = self.C_N.vertices
        span = V.max(axis=0) - V.min(axis=0)
        lo = V.min(axis=0) - 1e-6 * span
        hi = V.max(axis=0) + 1e-6 * span
        h = (hi - lo) / k
        idx = np.indices((k,) * n).reshape(n, -1).T  # C order: flat = ((i k) + j) k + l
        centers = lo + (idx + 0.5) * h
        half = 0.5 * h * (1.0 + 1e-6)

        def box_max(F: Array, off: Array) -> Array:  # max over each cell of F x + off
            out: Array = centers @ F.T + (np.abs(F) @ half + off)
            return out

        gmax = box_max(self._FgN, np.zeros(self._FgN.shape[0]))
        rows_in = gmax > self._gmax - 1e-9  # rows that may exceed 1 + tol in the cell
        Fo, go = self._Fo, self._go_tol / (1 + self.tol)
        omax = box_max(Fo, -go)
        omin = -box_max(-Fo, go)
        in_omega = np.all(omax <= -1e-9 * go, axis=1)
        meets_omega = np.all(omin <= 1e-9 * go, axis=1)
        o_rows = omax > -1e-9 * go
        P = np.vstack([self.C_N.vertices, self.Omega.vertices])
        S = p.T.shape[0]
        cands: list[list[int]] = [[] for _ in range(centers.shape[0])]
        order: list[list[float]] = [[] for _ in range(centers.shape[0])]
        for s0 in range(0, S, 64):
            sl = slice(s0, min(S, s0 + 64))
            Tx, Tc = self._Tx[sl], self._Tc[sl]  # (s, n+1, n), (s, n+1)
            # per cell and simplex: the largest of each barycentric coordinate over the cell
            lam_c = np.einsum("cj,sij->csi", centers, Tx) + Tc[None]
            lam_max = lam_c + np.einsum("j,sij->si", half, np.abs(Tx))[None]
            Ps = P[p.simplices[sl]]  # (s, n+1, n)
            bb_lo, bb_hi = Ps.min(axis=1), Ps.max(axis=1)
            overlap = np.all(
                (bb_lo[None] <= (centers + half)[:, None])
                & (bb_hi[None] >= (centers - half)[:, None]),
                axis=2,
            )
            hit = overlap & np.all(lam_max >= -1e-9, axis=2)
            score = lam_c.min(axis=2)
            for c_, s_ in zip(*np.nonzero(hit), strict=True):
                cands[c_].append(s0 + int(s_))
                order[c_].append(-float(score[c_, s_]))
        simp: list[tuple[float | int, ...]] = [(*p.T[s].reshape(-1).tolist(), s) for s in range(S)]
        cells: list[tuple[Any, ...]] = []
        for c_ in range(centers.shape[0]):
            rows = tuple(tuple(r) for r in self._FgN[rows_in[c_]].tolist())
            om = 1 if in_omega[c_] else (2 if meets_omega[c_] else 0)
            orows = (
                tuple(
                    (*f, gj)
                    for f, gj in zip(Fo[o_rows[c_]].tolist(), go[o_rows[c_]].tolist(), strict=True)
                )
                if om == 2
                else ()
            )
            cs = [cands[c_][i] for i in np.argsort(order[c_], kind="stable")]
            cells.append((rows, om, orows, tuple(simp[s] for s in cs)))
        m = self.m
        laws: list[tuple[Any, ...]] = []
        for s in range(S):
            rows_ = [(*L_, l_) for L_, l_ in zip(p.L[s].tolist(), p.l[s].tolist(), strict=True)]
            # (a, b, the input rows, then the rows of r_v flattened)
            laws.append(
                (*p.a[s].tolist(), float(p.b[s]), tuple(rows_[:m]), *itertools.chain(*rows_[m:]))
            )
        box = self.inputs._bounds if self.inputs._box is not None else None
        box1 = box[0] if box is not None and m == 1 else None
        return _Grid(lo.tolist(), (1.0 / h).tolist(), k, cells, laws, box, box1, self._gmax)

    # ------------------------------------------------------------------ online
    def regions(self) -> list[Array]:
        """The vertices (x-space) of each simplicial region of C_N \\ Omega."""
        P = np.vstack([self.C_N.vertices, self.Omega.vertices])
        return [P[s] for s in self._part.simplices]

    @property
    def n_regions(self) -> int:
        """Number of simplicial regions of :math:`C_N \\setminus \\Omega` (plus Omega)."""
        return int(self._part.simplices.shape[0])

    def region(self, x: Array) -> int:
        """The simplex that holds x (-1 inside Omega)."""
        s = self._M @ x + self._off
        f = s[self._nF :]
        if float(f.max()) <= OMEGA_TOL:
            return -1
        return self._locate(x, f)

    def _locate(self, x: Array, f: Array) -> int:
        """The simplex of x: the plane of largest value, checked by its barycentric
        coordinates; if x is not in it (nearly coplanar planes), the best of the planes
        within 1e-7 of the largest, then of all simplices (largest smallest coordinate)."""
        k = int(f.argmax())
        lam = self._Tx[k] @ x + self._Tc[k]
        if float(lam.min()) >= -BARY_TOL:
            return k
        near = np.flatnonzero(f >= f[k] - 1e-7)
        for cands in (near, np.arange(f.shape[0])):
            lam_c = np.einsum("sij,j->si", self._Tx[cands], x) + self._Tc[cands]
            best = int(np.argmax(lam_c.min(axis=1)))
            if float(lam_c[best].min()) >= -BARY_TOL or cands.shape[0] == f.shape[0]:
                return int(cands[best])
        return k  # pragma: no cover - the loop always returns

    def _inputs(self, u: list[float]) -> Array:
        """u made admissible (a box clipped in floats, else :meth:`InputSet.admissible`)."""
        g = self._grid
        assert g is not None
        if g.box is None:
            return self.inputs.admissible(np.array(u))
        out = []
        for v, (lo, hi) in zip(u, g.box, strict=True):
            out.append(lo if v < lo else (hi if v > hi else v))
        return np.array(out)

    def _in_omega(self, x: Array, t0: float) -> ICResult:
        """u = K x (made admissible), c = 0, the split (0, x): x in Omega."""
        return ic_result(
            self.inputs.admissible(self.K @ x), time.perf_counter() - t0, 0.0, 0.0 * x, x.copy()
        )

    def _fast2(self, x: Array, t0: float) -> ICResult | None:
        """The 2-D fast path in plain floats: the grid cell of x, its gauge rows, Omega, and
        the first candidate simplex with all barycentric coordinates >= 0 (exactly: then
        its plane is c*(x), as c* is convex and piecewise affine). None when nothing is
        certified (x outside the grid, on a region's edge to rounding, outside C_N, NaN):
        the reference path (:meth:`_locate`) decides then, with its tolerances."""
        g = self._grid
        assert g is not None
        x0, x1 = x.tolist()
        lo, ih, k = g.lo, g.inv_h, g.k
        i = (x0 - lo[0]) * ih[0]
        j = (x1 - lo[1]) * ih[1]
        if not (0.0 <= i < k and 0.0 <= j < k):
            return None
        rows, om, orows, cands = g.cells[int(i) * k + int(j)]
        gmax = g.gmax
        for a, b in rows:
            if a * x0 + b * x1 > gmax:
                return None
        if om == 1:
            return self._in_omega(x, t0)
        if om == 2:
            for a, b, r in orows:
                if a * x0 + b * x1 > r:
                    break
            else:
                return self._in_omega(x, t0)
        for t00, t01, t02, t10, t11, t12, t20, t21, t22, s in cands:
            if (
                t00 * x0 + t01 * x1 + t02 >= 0.0
                and t10 * x0 + t11 * x1 + t12 >= 0.0
                and t20 * x0 + t21 * x1 + t22 >= 0.0
            ):
                a0, a1, b, ur, p0, q0, r0, p1, q1, r1 = g.laws[s]
                c = a0 * x0 + a1 * x1 + b
                if c <= OMEGA_TOL:
                    return None
                if g.box1 is not None:  # one input, a box: the seed's case
                    p, q, r = ur[0]
                    v = p * x0 + q * x1 + r
                    lo_, hi_ = g.box1
                    u = np.array([lo_ if v < lo_ else (hi_ if v > hi_ else v)])
                else:
                    u = self._inputs([p * x0 + q * x1 + r for p, q, r in ur])
                v0 = p0 * x0 + q0 * x1 + r0
                v1 = p1 * x0 + q1 * x1 + r1
                return ic_result(
                    u,
                    time.perf_counter() - t0,
                    c if c < 1.0 else 1.0,
                    np.array([v0, v1]),
                    np.array([x0 - v0, x1 - v1]),
                )
        return None

    def _fast3(self, x: Array, t0: float) -> ICResult | None:
        """The 3-D fast path (as :meth:`_fast2`)."""
        g = self._grid
        assert g is not None
        x0, x1, x2 = x.tolist()
        lo, ih, k = g.lo, g.inv_h, g.k
        i = (x0 - lo[0]) * ih[0]
        j = (x1 - lo[1]) * ih[1]
        l_ = (x2 - lo[2]) * ih[2]
        if not (0.0 <= i < k and 0.0 <= j < k and 0.0 <= l_ < k):
            return None
        rows, om, orows, cands = g.cells[(int(i) * k + int(j)) * k + int(l_)]
        gmax = g.gmax
        for a, b, c in rows:
            if a * x0 + b * x1 + c * x2 > gmax:
                return None
        if om == 1:
            return self._in_omega(x, t0)
        if om == 2:
            for a, b, c, r in orows:
                if a * x0 + b * x1 + c * x2 > r:
                    break
            else:
                return self._in_omega(x, t0)
        for (
            t00,
            t01,
            t02,
            t03,
            t10,
            t11,
            t12,
            t13,
            t20,
            t21,
            t22,
            t23,
            t30,
            t31,
            t32,
            t33,
            s,
        ) in cands:
            if (
                t00 * x0 + t01 * x1 + t02 * x2 + t03 >= 0.0
                and t10 * x0 + t11 * x1 + t12 * x2 + t13 >= 0.0
                and t20 * x0 + t21 * x1 + t22 * x2 + t23 >= 0.0
                and t30 * x0 + t31 * x1 + t32 * x2 + t33 >= 0.0
            ):
                a0, a1, a2, b, ur, p0, q0, w0, r0, p1, q1, w1, r1, p2, q2, w2, r2 = g.laws[s]
                c = a0 * x0 + a1 * x1 + a2 * x2 + b
                if c <= OMEGA_TOL:
                    return None
                u = self._inputs([p * x0 + q * x1 + w * x2 + r for p, q, w, r in ur])
                v0 = p0 * x0 + q0 * x1 + w0 * x2 + r0
                v1 = p1 * x0 + q1 * x1 + w1 * x2 + r1
                v2 = p2 * x0 + q2 * x1 + w2 * x2 + r2
                return ic_result(
                    u,
                    time.perf_counter() - t0,
                    c if c < 1.0 else 1.0,
                    np.array([v0, v1, v2]),
                    np.array([x0 - v0, x1 - v1, x2 - v2]),
                )
        return None

    def control(self, x: ArrayLike) -> ICResult:
        r"""The explicit IC input at x; raises InfeasibleError outside C_N (gauge given).

        One product :math:`[F_N/g_N; a] x + [0; b]` gives the gauge of x in :math:`C_N` and
        every simplex's plane; :math:`c^* = \max(0, \max_s (a_s^T x + b_s))`, and
        :math:`c^* = 0` is exactly :math:`x \in \Omega` (u = K x there). Then the simplex
        that holds x (:meth:`_locate`) and one affine evaluation give u and the split r_v."""
        t0 = time.perf_counter()
        if type(x) is np.ndarray and x.dtype is _F64 and x.shape == self._shape:
            if self._fast is not None:
                r = self._fast(x, t0)
                if r is not None:
                    return r
            x_ = x  # (NaN is caught by the gauge test below)
        elif type(x) is np.ndarray and x.dtype == np.float64 and x.shape == self._shape:
            x_ = x
        else:
            x_ = check_state(x, self.n, "ExplicitInterpolationControl")
        s = self._M @ x_
        s += self._off
        nF = self._nF
        gam = s[:nF].max()
        if not gam <= self._gmax:
            x_ = check_state(x_, self.n, "ExplicitInterpolationControl")  # NaN or inf
            raise _outside(x_, float(gam), "C_N")
        f = s[nF:]
        k = -1 if float(f.max()) <= OMEGA_TOL else self._locate(x_, f)
        if k < 0 or float(f[k]) <= OMEGA_TOL:  # c* = 0: x in Omega
            return ICResult(
                u=self.inputs.admissible(self.K @ x_),
                solve_time=time.perf_counter() - t0,
                c=0.0,
                r_v=0.0 * x_,
                r_o=x_.copy(),
            )
        c = float(f[k])
        p = self._part
        y = p.L[k] @ x_
        y += p.l[k]
        m = self.m
        r_v = y[m:]
        return ICResult(
            u=self.inputs.admissible(y[:m]),
            solve_time=time.perf_counter() - t0,
            c=min(1.0, c),
            r_v=r_v,
            r_o=x_ - r_v,
        )

    # ------------------------------------------------------------------ export
    def to_dict(self) -> dict[str, object]:
        """The partition and laws as plain lists (the JSON of :meth:`to_json`)."""
        p = self._part
        P = np.vstack([self.C_N.vertices, self.Omega.vertices])
        return {
            "n": self.n,
            "m": self.m,
            "K": self.K.tolist(),
            "omega": {"F": self._Fo.tolist(), "g": (self._go_tol / (1 + self.tol)).tolist()},
            "cn_gauge_rows": self._FgN.tolist(),
            "facets": {"E": p.E.tolist(), "e": p.e.tolist()},
            "regions": [
                {
                    "facet": int(p.facet_of[s]),
                    "vertices": P[p.simplices[s]].tolist(),
                    "L": p.L[s, : self.m].tolist(),
                    "l": p.l[s, : self.m].tolist(),
                    "R_v": p.L[s, self.m :].tolist(),
                    "r_v": p.l[s, self.m :].tolist(),
                    "a": p.a[s].tolist(),
                    "b": float(p.b[s]),
                    "T": p.T[s].tolist(),
                }
                for s in range(self.n_regions)
            ],
        }

    def to_json(self, path: str | Path) -> int:
        """Write the partition and laws to JSON; returns the number of bytes."""
        text = json.dumps(self.to_dict(), indent=1) + "\n"
        atomic_write_text(path, text)
        return len(text.encode())

    def to_c_header(self, path: str | Path, name: str = "icmpc_eic") -> int:
        """A C header of constant arrays (each region's plane c = a x + b, barycentric map
        and law; the region of x is the largest plane whose barycentrics are >= 0) for an
        embedded evaluation; returns the number of bytes."""
        p = self._part

        def arr(tag: str, a: Array) -> str:
            flat = ", ".join(f"{v:.17g}" for v in np.asarray(a, dtype=float).reshape(-1))
            return f"static const double {name}_{tag}[{a.size}] = {{{flat}}};\n"

        text = (
            f"/* explicit interpolation control: {self.n_regions} regions, n = {self.n}, "
            f"m = {self.m} (generated by icmpc) */\n"
            f"#define {name.upper()}_N {self.n}\n#define {name.upper()}_M {self.m}\n"
            f"#define {name.upper()}_REGIONS {self.n_regions}\n"
            + arr("K", self.K)
            + arr("omega_F", self._Fo)
            + arr("omega_g", self._go_tol / (1 + self.tol))
            + arr("plane_a", p.a)
            + arr("plane_b", p.b)
            + arr("T", p.T)
            + arr("L", p.L[:, : self.m])
            + arr("l", p.l[:, : self.m])
        )
        atomic_write_text(path, text)
        return len(text.encode())
