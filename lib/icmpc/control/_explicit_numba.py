"""The compiled kernels of :mod:`icmpc.control.explicit_kernel` (numba, compiled on first
call, cached on disk). Importing this module imports numba: only
:func:`icmpc.control.explicit_kernel.numba_available` does, on demand.

The data are the packed arrays of ``explicit_kernel._pack`` (a float array F and an int
array I with a header of offsets); the arithmetic is that of the controller's fast path, in
its order, without fastmath (no reassociation, no fused multiply-add)."""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

__all__ = ["entry_point", "locate_batch", "locate_one"]

# status codes (explicit_kernel.OK, OMEGA, INFEASIBLE, FALLBACK)
_OK, _OMEGA, _INFEASIBLE, _FALLBACK = 0, 1, 2, 3
_OMEGA_TOL = 1e-12  # explicit.OMEGA_TOL
_GAUGE_MARGIN = 1e-12  # explicit_kernel.GAUGE_MARGIN


@numba.njit(cache=True, nogil=True)
def _clip(v: float, lo: float, hi: float) -> float:
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@numba.njit(cache=True, nogil=True)
def _one(x: Any, F: Any, I: Any, U: Any, row: int) -> tuple[int, float]:
    """The kernel at x, u into U[row]; returns (status, c)."""
    n = I[0]
    m = I[1]
    k = I[2]
    p_rows, p_om, p_orows, p_cand, p_cidx = I[6], I[7], I[8], I[9], I[10]
    f_lo, f_ih, f_gmax, f_rows, f_orows = I[11], I[12], I[13], I[14], I[15]
    f_T, f_law, f_box, f_K, f_FgN, f_gn = I[16], I[17], I[18], I[19], I[20], I[21]
    nF = I[4]
    gmax = F[f_gmax]
    status = _FALLBACK
    c_out = 0.0
    # 1. the grid cell
    cell = 0
    inside = True
    for j in range(n):
        t = (x[j] - F[f_lo + j]) * F[f_ih + j]
        if not (t >= 0.0 and t < k):
            inside = False
            break
        cell = cell * k + int(t)
    if inside:
        # 2. the cell's gauge rows
        ok = True
        for r in range(I[p_rows + cell], I[p_rows + cell + 1]):
            base = f_rows + r * n
            acc = F[base] * x[0]
            for j in range(1, n):
                acc = acc + F[base + j] * x[j]
            if acc > gmax:
                ok = False
                break
        if ok:
            # 3. Omega
            om = I[p_om + cell]
            in_om = om == 1
            if om == 2:
                in_om = True
                for r in range(I[p_orows + cell], I[p_orows + cell + 1]):
                    base = f_orows + r * (n + 1)
                    acc = F[base] * x[0]
                    for j in range(1, n):
                        acc = acc + F[base + j] * x[j]
                    if acc > F[base + n]:
                        in_om = False
                        break
            if in_om:
                for i in range(m):
                    base = f_K + i * n
                    acc = F[base] * x[0]
                    for j in range(1, n):
                        acc = acc + F[base + j] * x[j]
                    # + 0.0 as the numpy path's affine term (K x + 0): -0.0 becomes 0.0
                    acc = acc + 0.0
                    U[row, i] = _clip(acc, F[f_box + 2 * i], F[f_box + 2 * i + 1])
                return _OMEGA, 0.0
            # 4. the first candidate simplex holding x
            nn = (n + 1) * (n + 1)
            lw = (n + 1) * (m + 1)
            for q in range(I[p_cand + cell], I[p_cand + cell + 1]):
                s = I[p_cidx + q]
                base = f_T + s * nn
                hit = True
                for i in range(n + 1):
                    b = base + i * (n + 1)
                    acc = F[b] * x[0]
                    for j in range(1, n):
                        acc = acc + F[b + j] * x[j]
                    acc = acc + F[b + n]
                    if not acc >= 0.0:
                        hit = False
                        break
                if hit:
                    b = f_law + s * lw
                    c = F[b] * x[0]
                    for j in range(1, n):
                        c = c + F[b + j] * x[j]
                    c = c + F[b + n]
                    if c <= _OMEGA_TOL:
                        break  # not certified
                    for i in range(m):
                        bi = b + (n + 1) * (i + 1)
                        acc = F[bi] * x[0]
                        for j in range(1, n):
                            acc = acc + F[bi + j] * x[j]
                        acc = acc + F[bi + n]
                        U[row, i] = _clip(acc, F[f_box + 2 * i], F[f_box + 2 * i + 1])
                    status = _OK
                    c_out = c if c < 1.0 else 1.0
                    break
    if status == _OK:
        return status, c_out
    for i in range(m):
        U[row, i] = 0.0
    # not certified: outside C_N for certain, or the controller decides
    gam = -np.inf
    l1 = 0.0
    for j in range(n):
        l1 += abs(x[j])
    for r in range(nF):
        base = f_FgN + r * n
        acc = F[base] * x[0]
        for j in range(1, n):
            acc = acc + F[base + j] * x[j]
        acc = acc + 0.0
        if acc > gam:
            gam = acc
    if gam > gmax + _GAUGE_MARGIN * (1.0 + F[f_gn] * l1):
        return _INFEASIBLE, 0.0
    return _FALLBACK, 0.0


@numba.njit(cache=True, nogil=True)
def _one3(x: Any, F: Any, I: Any, U: Any, row: int) -> tuple[int, float]:
    """:func:`_one` for n = 3, m = 2 written out (the same operations in the same order)."""
    k = I[2]
    x0, x1, x2 = x[0], x[1], x[2]
    f_lo, f_ih = I[11], I[12]
    t0 = (x0 - F[f_lo]) * F[f_ih]
    t1 = (x1 - F[f_lo + 1]) * F[f_ih + 1]
    t2 = (x2 - F[f_lo + 2]) * F[f_ih + 2]
    if not (t0 >= 0.0 and t0 < k and t1 >= 0.0 and t1 < k and t2 >= 0.0 and t2 < k):
        return _one(x, F, I, U, row)
    cell = (int(t0) * k + int(t1)) * k + int(t2)
    gmax = F[I[13]]
    p_rows = I[6]
    f_rows = I[14]
    for r in range(I[p_rows + cell], I[p_rows + cell + 1]):
        b = f_rows + 3 * r
        if F[b] * x0 + F[b + 1] * x1 + F[b + 2] * x2 > gmax:
            return _one(x, F, I, U, row)
    om = I[I[7] + cell]
    if om != 0:
        return _one(x, F, I, U, row)  # Omega, or a cell that meets it
    p_cand, p_cidx, f_T, f_law, f_box = I[9], I[10], I[16], I[17], I[18]
    for q in range(I[p_cand + cell], I[p_cand + cell + 1]):
        s = I[p_cidx + q]
        b = f_T + 16 * s
        if not (F[b] * x0 + F[b + 1] * x1 + F[b + 2] * x2 + F[b + 3] >= 0.0):
            continue
        if not (F[b + 4] * x0 + F[b + 5] * x1 + F[b + 6] * x2 + F[b + 7] >= 0.0):
            continue
        if not (F[b + 8] * x0 + F[b + 9] * x1 + F[b + 10] * x2 + F[b + 11] >= 0.0):
            continue
        if not (F[b + 12] * x0 + F[b + 13] * x1 + F[b + 14] * x2 + F[b + 15] >= 0.0):
            continue
        b = f_law + 12 * s
        c = F[b] * x0 + F[b + 1] * x1 + F[b + 2] * x2 + F[b + 3]
        if c <= _OMEGA_TOL:
            return _one(x, F, I, U, row)
        u0 = F[b + 4] * x0 + F[b + 5] * x1 + F[b + 6] * x2 + F[b + 7]
        u1 = F[b + 8] * x0 + F[b + 9] * x1 + F[b + 10] * x2 + F[b + 11]
        U[row, 0] = _clip(u0, F[f_box], F[f_box + 1])
        U[row, 1] = _clip(u1, F[f_box + 2], F[f_box + 3])
        return _OK, (c if c < 1.0 else 1.0)
    return _one(x, F, I, U, row)


@numba.njit(cache=True, nogil=True)
def locate_one(x: Any, F: Any, I: Any, out: Any) -> int:
    """One state: u into out[:m], c into out[m]; returns the status."""
    m = I[1]
    U = out[:m].reshape((1, m))
    if I[0] == 3 and m == 2:
        st, c = _one3(x, F, I, U, 0)
    else:
        st, c = _one(x, F, I, U, 0)
    out[m] = c
    return st


@numba.njit(cache=True, nogil=True)
def locate_batch(X: Any, F: Any, I: Any, U: Any, C: Any, S: Any) -> None:
    """The rows of X: inputs into U, coefficients into C, status into S."""
    if I[0] == 3 and I[1] == 2:
        for r in range(X.shape[0]):
            st, c = _one3(X[r], F, I, U, r)
            C[r] = c
            S[r] = st
    else:
        for r in range(X.shape[0]):
            st, c = _one(X[r], F, I, U, r)
            C[r] = c
            S[r] = st


def entry_point(x: Any, F: Any, I: Any, out: Any) -> Any:
    """The compiled overload of :func:`locate_one` for the types of these arguments (compiled
    or loaded from the cache now), callable without numba's per-call type dispatch; the
    dispatcher itself where numba does not expose the overload."""
    locate_one(x, F, I, out)
    try:
        sig = tuple(numba.typeof(a) for a in (x, F, I, out))  # type: ignore[no-untyped-call]
        ep = locate_one.overloads[sig].entry_point  # type: ignore[attr-defined]
        ep(x, F, I, out)
    except (AttributeError, KeyError, TypeError):  # pragma: no cover - numba internals moved
        return locate_one
    return ep
