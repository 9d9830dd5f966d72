r"""The MPC's condensed QP for many states at once: the data a compiled dual active-set
solver shares between the states of one step (:mod:`icmpc.control._qp_numba`), and its call.

For a :class:`~icmpc.control.mpc._CondensedQP` in DAQP's shifted form
(:math:`\min \tfrac12 w^T H w` s.t. :math:`l \le C w \le u`, C the simple bounds then A),
:func:`qp_data` computes once per QP

.. math::

    D = H^{-1} C^T, \qquad G = C H^{-1} C^T = C D

(the Cholesky factor of H; G symmetrized), and :class:`BatchQP` solves the QPs of M states
in one compiled pass: the bounds and the shift :math:`K x` from the QP's one product
``Mx @ x + c`` per state, the minimizer w warm-started from the same start's working set
of its previous step, and the first input :math:`z_0 = w_{0:m} - (K x)_{0:m}`. Each start's
working set is its own: its inputs do not depend on the other starts, their order or the
chunk (tested). A state the solver does not finish (iteration limit, a failed check of the
point on the original rows) or finds infeasible is flagged, and the caller solves it with
DAQP, the per-state path (whose infeasible verdict is confirmed by a phase-1 LP).

Without numba (not installed, or ``ICMPC_NO_NUMBA`` set) :func:`numba_qp_available` is
False and the batch loop calls the controller state by state."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import DimensionError

__all__ = ["FAILED", "INFEASIBLE", "OK", "BatchQP", "numba_qp_available", "qp_data"]

Array = NDArray[np.float64]
#: the flags of :meth:`BatchQP.solve`
OK, INFEASIBLE, FAILED = 0, 1, 2
#: dual active-set iterations per state before it is handed to DAQP
MAX_ITER = 200
#: violation of a row accepted as feasible, relative to 1 + |bound| (DAQP's primal_tol here)
PRIMAL_TOL = 1e-10

_kernel: Callable[..., Any] | None = None
_kernel_error = ""


def numba_qp_available() -> bool:
    """Whether the compiled solver can be used (numba importable, ``ICMPC_NO_NUMBA`` unset)."""
    global _kernel, _kernel_error
    if os.environ.get("ICMPC_NO_NUMBA"):
        return False
    if _kernel is None and not _kernel_error:
        try:
            from ._qp_numba import solve_batch
        except ImportError as e:
            _kernel_error = f"numba is not importable ({e})"
            return False
        _kernel = solve_batch
    return _kernel is not None


def qp_data(qp: Any) -> tuple[Array, Array, Array, int]:
    """(G, D^T, A^T, n_s) of a condensed QP (module docstring; the transposes contiguous,
    as the kernel reads them)."""
    H = np.asarray(qp.H, dtype=float)
    nv = H.shape[0]
    A = np.ascontiguousarray(qp.A, dtype=float)
    ns = qp.n_con - A.shape[0]
    C = np.vstack([np.eye(nv)[:ns], A])
    cf = scipy.linalg.cho_factor(H, lower=True)
    D = np.ascontiguousarray(scipy.linalg.cho_solve(cf, C.T))
    G = C @ D
    G = np.ascontiguousarray(0.5 * (G + G.T))
    # the kernel reads D's columns and A's columns: their transposes, contiguous
    return G, np.ascontiguousarray(D.T), np.ascontiguousarray(A.T), ns


class BatchQP:
    """The compiled solver for the QPs of one controller over the starts of a batch: one
    working set per start (``starts`` of them), the QP data per QP (kept by identity)."""

    def __init__(self, n_vars: int, m: int, starts: int) -> None:
        if n_vars < 1 or not 1 <= m <= n_vars or starts < 1:
            raise DimensionError(
                f"BatchQP: n_vars >= 1, 1 <= m <= n_vars and starts >= 1, got {n_vars}, {m}, "
                f"{starts}"
            )
        if not numba_qp_available():
            raise DimensionError(
                f"BatchQP needs numba ({_kernel_error or 'ICMPC_NO_NUMBA is set'}): pip install "
                "numba, unset ICMPC_NO_NUMBA, or run the MPC per state (backend='numpy')"
            )
        self.m = m
        self.WS = np.zeros((starts, n_vars), dtype=np.int64)
        self.WN = np.zeros(starts, dtype=np.int64)
        self._data: dict[int, tuple[Any, tuple[Array, Array, Array, int]]] = {}

    def _of(self, qp: Any) -> tuple[Array, Array, Array, int]:
        hit = self._data.get(id(qp))
        if hit is not None and hit[0] is qp:
            return hit[1]
        if len(self._data) >= 512:
            self._data.clear()
        data = qp_data(qp)
        self._data[id(qp)] = (qp, data)
        return data

    def forget(self, who: NDArray[np.int64]) -> None:
        """Empty the working sets of these starts (their next solve starts cold)."""
        self.WN[who] = 0

    def solve(self, qp: Any, E: Array, who: NDArray[np.int64]) -> tuple[Array, NDArray[np.int8]]:
        """The first inputs z_0 (rows, before the projection into U) of the states E (rows)
        of the starts ``who``, and a flag per state (OK, INFEASIBLE, FAILED; z_0 is
        meaningful where OK)."""
        kernel = _kernel
        if kernel is None:  # (built only where numba_qp_available(): not reached)
            raise DimensionError("BatchQP.solve: the compiled kernel is not loaded")
        E = np.ascontiguousarray(E, dtype=float)
        who = np.ascontiguousarray(who, dtype=np.int64)
        # the kernel does not check its indices: a bad one here, not a stray write there
        if E.ndim != 2 or E.shape[1] != qp.Mx.shape[1] or who.shape != (E.shape[0],):
            raise DimensionError(
                f"BatchQP.solve: states of shape (M, {qp.Mx.shape[1]}) and one start index "
                f"each, got {E.shape} and {who.shape}"
            )
        if who.size and (int(who.min()) < 0 or int(who.max()) >= self.WN.shape[0]):
            raise DimensionError(
                f"BatchQP.solve: start indices must be in [0, {self.WN.shape[0]}) (the starts "
                f"this solver was built for), got {int(who.min())} .. {int(who.max())}"
            )
        G, DT, AT, ns = self._of(qp)
        if DT.shape[1] != self.WS.shape[1]:
            raise DimensionError(
                f"BatchQP.solve: a QP in {DT.shape[1]} variables, the solver was built for "
                f"{self.WS.shape[1]}"
            )
        M = E.shape[0]
        Z = np.zeros((M, self.m))
        flags = np.zeros(M, dtype=np.int8)
        nv = DT.shape[1]
        self.Yv = np.zeros((M, nv + 1))
        self.Yi = np.zeros((M, nv + 1), dtype=np.int64)
        self.Yn = np.zeros(M, dtype=np.int64)
        kernel(
            E,
            who,
            qp.Mx,
            qp.c,
            int(qp.n_con),
            self.m,
            G,
            DT,
            AT,
            int(ns),
            self.WS,
            self.WN,
            MAX_ITER,
            PRIMAL_TOL,
            Z,
            flags,
            self.Yv,
            self.Yi,
            self.Yn,
        )
        return Z, flags

    def infeasibility_bound(self, qp: Any, x: Any, i: int) -> float:
        r"""A lower bound on the phase-1 value of state ``x`` (row i of the last
        :meth:`solve`, flagged INFEASIBLE) from its Farkas certificate, independent of
        the solver's path: with the one-sided rows :math:`\sigma_j C_j w \le \sigma_j b_j`,
        weights :math:`y \ge 0`, :math:`r = \sum_j y_j \sigma_j C_j^T` (zero up to
        rounding) and :math:`|w_k| \le W_k` (the simple bounds widened by 1), every
        :math:`w` with :math:`\hat C w \le \hat b + t` (rows normalized, as the phase-1 LP
        of :meth:`~icmpc.control.mpc._ConstrainedMPC._phase1`) has

        .. math::

            t \ge rac{-\sum_j y_j \sigma_j b_j - \sum_k |r_k| W_k}{\sum_j y_j \|C_j\|},

        so a bound above the LP's tolerance is its verdict. -inf where it cannot be formed
        (no simple bounds on every entry of w)."""
        _, DT, AT, ns = self._of(qp)
        nv = DT.shape[1]
        nc = int(qp.n_con)
        if ns < nv:
            return float("-inf")
        n = int(self.Yn[i])
        y = self.Yv[i, :n]
        j = self.Yi[i, :n]
        rows = np.where(j < nc, j, j - nc)
        sig = np.where(j < nc, 1.0, -1.0)
        v = qp.Mx[: 2 * nc] @ np.asarray(x, dtype=float) + qp.c[: 2 * nc]
        b = np.where(j < nc, v[rows], v[nc + rows])
        C = np.vstack([np.eye(nv)[:ns], AT.T])
        r = (y * sig) @ C[rows]
        W = np.maximum(np.abs(v[:ns]), np.abs(v[nc : nc + ns])) + 1.0
        den = float(y @ np.linalg.norm(C[rows], axis=1))
        if not (np.all(y >= 0) and den > 0):  # (the kernel writes y >= 0)
            return float("-inf")
        return (float(-(y * sig) @ b) - float(np.abs(r) @ W)) / den
