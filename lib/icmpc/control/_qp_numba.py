r"""A compiled dual active-set solver for the MPC's condensed QP, many states at once (numba,
compiled on first call, cached on disk). Importing this module imports numba: only
:func:`icmpc.control.batch_qp.numba_qp_available` does, on demand.

The QP is the shifted form of :class:`icmpc.control.mpc._CondensedQP` (no linear term):

.. math::

    \min_w \tfrac12 w^T H w \quad \text{s.t.} \quad l \le C w \le u, \qquad
    C = \begin{bmatrix} [\,I_{n_s}\ \ 0\,] \\ A \end{bmatrix},

the first :math:`n_s` rows simple bounds on w, the rest the rows of A (a lower bound below
:data:`NO_BOUND` is absent). Each two-sided row is two one-sided rows
:math:`\sigma C_i w \le \sigma b_i` (:math:`\sigma = +1` with :math:`b = u`, :math:`-1` with
:math:`b = l`); index j < n_c is the upper row j, :math:`j \ge n_c` the lower row
:math:`j - n_c`. With :math:`D = H^{-1} C^T` and :math:`G = C H^{-1} C^T` (one per QP,
shared by every state), the dual of the QP over the working set W is

.. math::

    \max_{\lambda \ge 0}\ -\tfrac12 \lambda^T \tilde G_{WW} \lambda - d_W^T \lambda, \qquad
    \tilde G_{ab} = \sigma_a \sigma_b G_{i_a i_b}, \quad d_a = \sigma_a b_{i_a},

with the primal point :math:`w = -\sum_a \sigma_a \lambda_a D_{:, i_a}` and
:math:`C w = -\sum_a \sigma_a \lambda_a G_{:, i_a}`. The method is the dual active-set
iteration of Goldfarb and Idnani (1983) in the form of Arnström, Bemporad and Axehill
(2022, the algorithm of DAQP): solve the equality system of W; if a multiplier is negative,
step from the current (dual feasible) :math:`\lambda` towards it and drop the blocking row;
else add the most violated row, and where it is linearly dependent on W (the pivot of
:math:`\tilde G` vanishes) first move along the dual ray that keeps w until a multiplier of
W reaches zero (no such multiplier: the QP is infeasible). The working set of the previous
step of the same start is the warm start (lambda = 0 on it), so a start's inputs depend on
its own history only, never on which other start was solved before.

The Cholesky factor of :math:`\tilde G_{WW}` gains a row when a row joins W and is
recomputed after a row leaves it (W has at most :math:`n_v` rows, about 5-15 here). A converged point is checked on the original rows
(the simple bounds on w itself and :math:`A w` from the product, not from G) before it is
returned; anything else (iteration limit, a failed check, a lost factor) returns a flag, and
the caller solves that state with DAQP instead."""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

__all__ = ["solve_batch"]

#: flags of solve_batch (batch_qp.OK, INFEASIBLE, FAILED)
_OK, _INFEASIBLE, _FAILED = 0, 1, 2
#: a lower bound below this is absent (the condensed QP writes -1e30 there)
NO_BOUND = -1e29
#: a pivot of the dual Gram matrix below this times its diagonal entry: dependent row
_PIVOT = 1e-11
#: a weight of a dependent row's combination at most this is zero (its rounding residue)
_RAY = 1e-12


@numba.njit(cache=True, nogil=True)
def _factor(G: Any, rows: Any, sig: Any, nw: int, L: Any) -> bool:
    """Lower Cholesky factor of the dual Gram matrix of W into L[:nw, :nw]."""
    for a in range(nw):
        for b in range(a + 1):
            L[a, b] = sig[a] * sig[b] * G[rows[a], rows[b]]
    for j in range(nw):
        s = L[j, j]
        for p in range(j):
            s -= L[j, p] * L[j, p]
        if not s > _PIVOT * G[rows[j], rows[j]]:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, nw):
            t = L[i, j]
            for p in range(j):
                t -= L[i, p] * L[j, p]
            L[i, j] = t / d
    return True


@numba.njit(cache=True, nogil=True)
def _append(G: Any, rows: Any, sig: Any, nw: int, L: Any, ell: Any) -> float:
    """The pivot of row ``nw`` (placed at rows[nw], sig[nw]) appended to the factor L of
    rows 0..nw-1: ell = L^{-1} g (into ``ell``, g the Gram column of the new row) and the
    pivot G_jj - ell^T ell; where it exceeds the threshold, L gains the row."""
    r = rows[nw]
    s = sig[nw]
    piv = G[r, r]
    for a in range(nw):
        t = sig[a] * s * G[rows[a], r]
        for p in range(a):
            t -= L[a, p] * ell[p]
        t /= L[a, a]
        ell[a] = t
        piv -= t * t
    if piv > _PIVOT * G[r, r]:
        for a in range(nw):
            L[nw, a] = ell[a]
        L[nw, nw] = math.sqrt(piv)
    return float(piv)


@numba.njit(cache=True, nogil=True)
def _solve_chol(L: Any, nw: int, b: Any, out: Any) -> None:
    """out[:nw] = (L L^T)^{-1} b[:nw]."""
    for i in range(nw):
        t = b[i]
        for p in range(i):
            t -= L[i, p] * out[p]
        out[i] = t / L[i, i]
    for i in range(nw - 1, -1, -1):
        t = out[i]
        for p in range(i + 1, nw):
            t -= L[p, i] * out[p]
        out[i] = t / L[i, i]


@numba.njit(cache=True, nogil=True)
def _drop(a: int, nw: int, rows: Any, sig: Any, lam: Any, ids: Any) -> int:
    for b in range(a, nw - 1):
        rows[b] = rows[b + 1]
        sig[b] = sig[b + 1]
        lam[b] = lam[b + 1]
        ids[b] = ids[b + 1]
    return nw - 1


@numba.njit(cache=True, nogil=True)
def _one(
    G: Any,
    DT: Any,
    AT: Any,
    ns: int,
    up: Any,
    lo: Any,
    ws: Any,
    nw0: int,
    w: Any,
    maxit: int,
    tol: float,
    L: Any,
    rows: Any,
    sig: Any,
    lam: Any,
    ids: Any,
    buf: Any,
    lst: Any,
    z: Any,
    cw: Any,
    yv: Any,
    yi: Any,
) -> tuple[int, int]:
    """One QP (module docstring): w into ``w``, the final working set into ``ws``; returns
    (flag, its size). Infeasible: the certificate's weights and one-sided rows into ``yv``,
    ``yi``, and their number instead of the size."""
    nc = G.shape[0]
    nv = DT.shape[1]
    nw = 0
    # the warm start: the previous working set, each row kept if independent of the kept
    for q in range(nw0):
        j = ws[q]
        r = j if j < nc else j - nc
        if j >= nc and lo[r] < NO_BOUND:
            continue
        if nw >= nv:
            break
        rows[nw] = r
        sig[nw] = 1.0 if j < nc else -1.0
        ids[nw] = j
        lam[nw] = 0.0
        if _append(G, rows, sig, nw, L, buf) > _PIVOT * G[r, r]:
            nw += 1
    valid = True  # L is the factor of the working set's Gram matrix
    for _ in range(maxit):
        if nw > 0:
            if not valid and not _factor(G, rows, sig, nw, L):
                return _FAILED, 0
            valid = True
            for a in range(nw):
                r = rows[a]
                buf[a] = -(up[r] if sig[a] > 0 else -lo[r])
            _solve_chol(L, nw, buf, lst)
            blk = -1
            alpha = 1.0
            for a in range(nw):
                if lst[a] < 0.0:
                    t = lam[a] / (lam[a] - lst[a])
                    if blk < 0 or t < alpha:
                        alpha = t
                        blk = a
            if blk >= 0:
                for a in range(nw):
                    lam[a] += alpha * (lst[a] - lam[a])
                nw = _drop(blk, nw, rows, sig, lam, ids)
                valid = False
                continue
            for a in range(nw):
                lam[a] = lst[a]
        # C w from G, and the most violated one-sided row
        # (G is symmetric: its rows, read contiguously, one independent sum per row of C)
        for i in range(nc):
            cw[i] = 0.0
        for a in range(nw):
            f = sig[a] * lam[a]
            Gr = G[rows[a]]
            for i in range(nc):
                cw[i] -= f * Gr[i]
        jbest = -1
        vbest = 0.0
        for i in range(nc):
            v = cw[i] - up[i]
            if v > tol * (1.0 + abs(up[i])) and v > vbest:
                vbest = v
                jbest = i
            if lo[i] >= NO_BOUND:
                v = lo[i] - cw[i]
                if v > tol * (1.0 + abs(lo[i])) and v > vbest:
                    vbest = v
                    jbest = nc + i
        if jbest < 0:  # optimal: the primal point, checked on the original rows
            for k in range(nv):
                w[k] = 0.0
            for a in range(nw):
                f = sig[a] * lam[a]
                Dr = DT[rows[a]]
                for k in range(nv):
                    w[k] -= f * Dr[k]
            # A w, a column of A at a time (one independent sum per row)
            na = nc - ns
            for i in range(na):
                cw[i] = 0.0
            for k in range(nv):
                wk = w[k]
                for i in range(na):
                    cw[i] += AT[k, i] * wk
            for i in range(nc):
                t = w[i] if i < ns else cw[i - ns]
                if t - up[i] > 10.0 * tol * (1.0 + abs(up[i])):
                    return _FAILED, 0
                if lo[i] >= NO_BOUND and lo[i] - t > 10.0 * tol * (1.0 + abs(lo[i])):
                    return _FAILED, 0
            for a in range(nw):
                ws[a] = ids[a]
            return _OK, nw
        rj = jbest if jbest < nc else jbest - nc
        sj = 1.0 if jbest < nc else -1.0
        for a in range(nw):
            if ids[a] == jbest:  # an active row found violated: rounding beyond tol
                return _FAILED, 0
        # is row j dependent on W? its pivot in the factor (ell = L^{-1} Gt_Wj)
        rows[nw] = rj
        sig[nw] = sj
        ids[nw] = jbest
        lam[nw] = 0.0
        piv = _append(G, rows, sig, nw, L, buf)  # (L has room for a row beyond n_v)
        if nw < nv and piv > _PIVOT * G[rj, rj]:
            nw += 1
            continue
        # z = Gt_WW^{-1} Gt_Wj = L^{-T} ell
        for i in range(nw - 1, -1, -1):
            t = buf[i]
            for p in range(i + 1, nw):
                t -= L[p, i] * z[p]
            z[i] = t / L[i, i]
        # dependent: along the ray lam_W - t z, lam_j = t (w unchanged) until a
        # multiplier of W reaches zero; none: the dual is unbounded, the QP infeasible
        blk = -1
        tb = 0.0
        for a in range(nw):
            if z[a] > _RAY:
                t = lam[a] / z[a]
                if blk < 0 or t < tb:
                    tb = t
                    blk = a
        if blk < 0:  # the ray is a Farkas certificate: y_j = 1, y_W = -z >= 0 (to _RAY)
            for a in range(nw):
                yv[a] = max(-z[a], 0.0)  # (a rounding residue of z: its row dropped)
                yi[a] = ids[a]
            yv[nw] = 1.0
            yi[nw] = jbest
            return _INFEASIBLE, nw + 1
        for a in range(nw):
            lam[a] -= tb * z[a]
        nw = _drop(blk, nw, rows, sig, lam, ids)
        valid = False
        rows[nw] = rj
        sig[nw] = sj
        ids[nw] = jbest
        lam[nw] = tb
        nw += 1
    return _FAILED, 0


@numba.njit(cache=True, nogil=True)
def solve_batch(
    E: Any,
    who: Any,
    Mx: Any,
    c: Any,
    nc: int,
    m: int,
    G: Any,
    DT: Any,
    AT: Any,
    ns: int,
    WS: Any,
    WN: Any,
    maxit: int,
    tol: float,
    Z: Any,
    flags: Any,
    Yv: Any,
    Yi: Any,
    Yn: Any,
) -> None:
    """The QPs of the states E[i] (rows): the bounds and the shift from ``Mx @ x + c`` (the
    products in a fixed order, per state), w by :func:`_one` warm-started from the working
    set ``WS[who[i], :WN[who[i]]]`` (updated in place), the first m entries of the unshifted
    input sequence :math:`z = w - K x` into Z[i] and the flag into flags[i]; for an
    infeasible QP its Farkas certificate, ``Yn[i]`` weights ``Yv[i]`` on the one-sided rows
    ``Yi[i]`` (the working set is then emptied)."""
    n = E.shape[1]
    nv = DT.shape[1]
    R = Mx.shape[0]
    L = np.empty((nv + 1, nv + 1))
    rows = np.empty(nv + 1, dtype=np.int64)
    ids = np.empty(nv + 1, dtype=np.int64)
    sig = np.empty(nv + 1)
    lam = np.empty(nv + 1)
    buf = np.empty(nv + 1)
    lst = np.empty(nv + 1)
    z = np.empty(nv + 1)
    cw = np.empty(nc)
    v = np.empty(R)
    w = np.empty(nv)
    for i in range(E.shape[0]):
        for r in range(2 * nc + m):
            t = Mx[r, 0] * E[i, 0]
            for k in range(1, n):
                t += Mx[r, k] * E[i, k]
            v[r] = t + c[r]
        s = who[i]
        flag, nw = _one(
            G,
            DT,
            AT,
            ns,
            v[:nc],
            v[nc : 2 * nc],
            WS[s],
            WN[s],
            w,
            maxit,
            tol,
            L,
            rows,
            sig,
            lam,
            ids,
            buf,
            lst,
            z,
            cw,
            Yv[i],
            Yi[i],
        )
        flags[i] = flag
        if flag == _INFEASIBLE:
            Yn[i] = nw
            WN[s] = 0
        else:
            WN[s] = nw
        if flag == _OK:
            for k in range(m):
                Z[i, k] = w[k] - v[2 * nc + k]
