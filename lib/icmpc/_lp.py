"""Linear programs through HiGHS (highspy), the one LP back end of the set core.

Every LP in :mod:`icmpc.polytope` and :mod:`icmpc.sets` goes through :func:`solve_lp`, which
states the free-variable convention explicitly (no implicit ``x >= 0``, the classic
``linprog`` trap) and maps HiGHS statuses to three outcomes or a :class:`SolverError`.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Literal

import highspy
import numpy as np
from numpy.typing import NDArray

from .errors import SolverError

__all__ = ["LPResult", "SupportLP", "solve_lp"]

_INF = highspy.kHighsInf
_highs: highspy.Highs | None = None


def _new_highs() -> highspy.Highs:
    """A silent HiGHS instance without presolve (its banner goes to /dev/null)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            h = highspy.Highs()  # type: ignore[no-untyped-call]
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.silent()
    h.setOptionValue("presolve", "off")
    return h


def _solver() -> highspy.Highs:
    """One silent HiGHS instance, created on first use."""
    global _highs
    if _highs is None:
        _highs = _new_highs()
    return _highs


def _colwise(lp: highspy.HighsLp, A: NDArray[np.float64]) -> None:
    """Store the dense matrix A column-wise (CSC) in ``lp``."""
    nv = A.shape[1]
    nz_rows, nz_cols = np.nonzero(A.T)
    order = np.lexsort((nz_cols, nz_rows))
    cols, rows = nz_rows[order], nz_cols[order]
    start = np.searchsorted(cols, np.arange(nv + 1))
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = start.astype(np.int32)
    lp.a_matrix_.index_ = rows.astype(np.int32)
    lp.a_matrix_.value_ = A[rows, cols]


@dataclass(frozen=True)
class LPResult:
    """Outcome of :func:`solve_lp`: ``status`` and, when optimal, ``x`` and ``fun``."""

    status: Literal["optimal", "infeasible", "unbounded"]
    x: NDArray[np.float64] | None
    fun: float
    #: when optimal, HiGHS' duals: of the rows (A_ub, then A_eq) and of the variables'
    #: bounds (reduced costs), in HiGHS' sign convention (c - A^T y = reduced costs)
    row_dual: NDArray[np.float64] | None = None
    col_dual: NDArray[np.float64] | None = None
    #: when optimal, HiGHS' basis: each row's and variable's status as an int of
    #: ``highspy.HighsBasisStatus`` (0 at its lower bound, 1 basic, 2 at its upper bound,
    #: 3 a free nonbasic at zero, 4 nonbasic)
    row_status: NDArray[np.int64] | None = None
    col_status: NDArray[np.int64] | None = None


def solve_lp(
    c: NDArray[np.float64],
    A_ub: NDArray[np.float64] | None = None,
    b_ub: NDArray[np.float64] | None = None,
    A_eq: NDArray[np.float64] | None = None,
    b_eq: NDArray[np.float64] | None = None,
    lb: NDArray[np.float64] | None = None,
    ub: NDArray[np.float64] | None = None,
    certificates: bool = False,
) -> LPResult:
    r"""Solve :math:`\min c^T x` s.t. :math:`A_{ub} x \le b_{ub},\ A_{eq} x = b_{eq},\ lb \le x \le ub`.

    Variables are free unless ``lb``/``ub`` say otherwise. ``certificates``: also return
    HiGHS' duals and basis (``LPResult.row_dual`` ... ``col_status``), for a caller that
    polishes the answer.
    """
    c = np.asarray(c, dtype=float)
    nv = c.shape[0]
    blocks: list[NDArray[np.float64]] = []
    lo: list[NDArray[np.float64]] = []
    hi: list[NDArray[np.float64]] = []
    if A_ub is not None and b_ub is not None and len(b_ub):
        blocks.append(np.asarray(A_ub, dtype=float).reshape(-1, nv))
        lo.append(np.full(len(b_ub), -_INF))
        hi.append(np.asarray(b_ub, dtype=float))
    if A_eq is not None and b_eq is not None and len(b_eq):
        blocks.append(np.asarray(A_eq, dtype=float).reshape(-1, nv))
        lo.append(np.asarray(b_eq, dtype=float))
        hi.append(np.asarray(b_eq, dtype=float))
    A = np.vstack(blocks) if blocks else np.zeros((0, nv))
    h = _solver()
    h.clearModel()
    lp = highspy.HighsLp()
    lp.num_col_ = nv
    lp.num_row_ = A.shape[0]
    lp.col_cost_ = c
    lp.col_lower_ = np.full(nv, -_INF) if lb is None else np.asarray(lb, dtype=float)
    lp.col_upper_ = np.full(nv, _INF) if ub is None else np.asarray(ub, dtype=float)
    if A.shape[0]:
        lp.row_lower_ = np.concatenate(lo)
        lp.row_upper_ = np.concatenate(hi)
        _colwise(lp, A)
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    S = highspy.HighsModelStatus
    if status == S.kOptimal:
        sol = h.getSolution()
        x = np.array(sol.col_value, dtype=float)
        if not certificates:
            return LPResult("optimal", x, float(c @ x))
        basis = h.getBasis()
        return LPResult(
            "optimal",
            x,
            float(c @ x),
            np.array(sol.row_dual, dtype=float),
            np.array(sol.col_dual, dtype=float),
            np.array([int(v) for v in basis.row_status], dtype=np.int64),
            np.array([int(v) for v in basis.col_status], dtype=np.int64),
        )
    if status == S.kInfeasible:
        return LPResult("infeasible", None, float("inf"))
    if status == S.kUnbounded:
        return LPResult("unbounded", None, float("-inf"))
    if status == S.kUnboundedOrInfeasible:
        # decide feasibility with a zero objective
        feas = solve_lp(np.zeros(nv), A_ub, b_ub, A_eq, b_eq, lb, ub)
        if feas.status == "infeasible":
            return feas
        return LPResult("unbounded", None, float("-inf"))
    raise SolverError(
        f"HiGHS returned status {h.modelStatusToString(status)!r} on an LP with "
        f"{nv} variables and {A.shape[0]} constraints"
    )


class SupportLP:
    r"""The support of a fixed bounded polyhedron in many directions:
    :math:`h(d) = \max\{d^T x_{keep} : A x \le b\}`, the model passed to HiGHS once and
    each new direction solved from the previous optimal basis (only the objective changes, so
    the old basis stays primal feasible and nearby directions take a few pivots; about 3x
    faster than cold LPs over the tube MPC's lifted set). A warm solve that does not end
    optimal is repeated cold; the answer is an optimum either way, so only ties between
    optimal points can depend on the order of the directions.

    Parameters
    ----------
    A, b
        The polyhedron :math:`\{x : A x \le b\}` (bounded in the ``keep`` coordinates and
        not empty).
    keep
        The coordinates the directions act on.
    warm
        Start each direction from the last optimal basis (default). False: every direction
        solved as :func:`solve_lp` solves it (the model passed anew to its HiGHS instance,
        from scratch), so each answer is :func:`solve_lp`'s, bit for bit, whatever the
        directions before it; only the matrix is converted once, not per direction.
    """

    def __init__(
        self,
        A: NDArray[np.float64],
        b: NDArray[np.float64],
        keep: list[int] | NDArray[np.int64],
        warm: bool = True,
    ) -> None:
        A = np.asarray(A, dtype=float)
        b = np.asarray(b, dtype=float)
        self.keep = np.asarray(keep, dtype=np.int32)
        self.warm = bool(warm)
        self.calls = 0
        nv = A.shape[1]
        lp = highspy.HighsLp()
        lp.num_col_ = nv
        lp.num_row_ = A.shape[0]
        lp.col_cost_ = np.zeros(nv)
        lp.col_lower_ = np.full(nv, -_INF)
        lp.col_upper_ = np.full(nv, _INF)
        lp.row_lower_ = np.full(A.shape[0], -_INF)
        lp.row_upper_ = b
        _colwise(lp, A)
        self._lp = lp
        self._h = _new_highs() if self.warm else _solver()
        if self.warm:
            self._h.passModel(lp)

    def __call__(self, d: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
        """The maximiser's ``keep`` coordinates and the support value in direction d."""
        h = self._h
        d = np.asarray(d, dtype=float)
        self.calls += 1
        if self.warm:
            h.changeColsCost(len(self.keep), self.keep, -d)
        else:  # solve_lp's steps: the cost -(d on keep, 0 elsewhere), a fresh model
            cost = np.zeros(self._lp.num_col_)
            cost[self.keep] = d
            self._lp.col_cost_ = -cost
            h.clearModel()
            h.passModel(self._lp)
        for cold in (False, True) if self.warm else (True,):
            if cold and self.warm:
                h.clearSolver()
            h.run()
            if h.getModelStatus() == highspy.HighsModelStatus.kOptimal:
                x = np.array(h.getSolution().col_value, dtype=float)[self.keep]
                return x, float(d @ x)
        raise SolverError(
            f"SupportLP: HiGHS returned {h.modelStatusToString(h.getModelStatus())!r} on a "
            f"support LP in direction {np.array2string(d, precision=4)}, warm and cold: the "
            "set is empty or unbounded in that direction"
        )
