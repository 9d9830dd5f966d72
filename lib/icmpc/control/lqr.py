"""Discrete-time LQR with the report's sign convention u = K x."""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .._check import as_float_array, show
from ..errors import DimensionError, InfeasibleError, SolverError
from ..polytope import Polytope
from .base import ControlResult, check_state

__all__ = ["LQR", "dlqr"]


def dlqr(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike) -> NDArray[np.float64]:
    r"""Infinite-horizon LQR gain for :math:`x^+ = A x + B u`, cost
    :math:`\sum x^T Q x + u^T R u` (cf. (1.7)).

    .. math::

        P = A^T P A - A^T P B (R + B^T P B)^{-1} B^T P A + Q, \qquad
        K = -(R + B^T P B)^{-1} B^T P A.

    Sign: the report writes :math:`u = K x` (its (1.10), :math:`K^* = [-1.4114, -1.9075]`), so
    the returned K is *minus* MATLAB's ``dlqr`` and python-control's ``dlqr`` gain (they use
    u = -K x).

    Raises
    ------
    DimensionError
        On mismatched shapes, a Q that is not symmetric positive semidefinite or an R that is
        not symmetric positive definite.
    SolverError
        If the Riccati equation has no stabilizing solution (e.g. (A, B) not stabilizable).
    """
    A_ = np.atleast_2d(as_float_array("dlqr", "A", A, "a finite square matrix"))
    B_ = as_float_array("dlqr", "B", B, "a finite matrix with as many rows as A")
    if B_.ndim == 1:
        B_ = B_.reshape(-1, 1)
    Q_ = np.atleast_2d(as_float_array("dlqr", "Q", Q, "a finite symmetric matrix"))
    R_ = np.atleast_2d(as_float_array("dlqr", "R", R, "a finite symmetric matrix"))
    if B_.ndim != 2 or B_.size == 0:
        raise DimensionError(f"dlqr: B must be a nonempty 2-D matrix, got shape {B_.shape}")
    n, m = B_.shape
    for name, M, shape in (
        ("A", A_, (n, n)),
        ("B", B_, (n, m)),
        ("Q", Q_, (n, n)),
        ("R", R_, (m, m)),
    ):
        if M.shape != shape:
            raise DimensionError(
                f"dlqr: {name} must have shape {shape} (B is {B_.shape}: n = {n} states, "
                f"m = {m} inputs), got {M.shape}"
            )
        if not np.all(np.isfinite(M)):
            raise DimensionError(f"dlqr: {name} holds NaN or inf: {show(M)}")
    if not np.allclose(Q_, Q_.T) or np.min(np.linalg.eigvalsh((Q_ + Q_.T) / 2)) < -1e-12 * max(
        1.0, float(np.max(np.abs(Q_)))
    ):
        raise DimensionError("dlqr: Q must be symmetric positive semidefinite")
    if not np.allclose(R_, R_.T) or np.min(np.linalg.eigvalsh((R_ + R_.T) / 2)) <= 0:
        raise DimensionError(
            f"dlqr: R must be symmetric positive definite; its smallest eigenvalue is "
            f"{np.min(np.linalg.eigvalsh((R_ + R_.T) / 2)):.3g}"
        )
    try:
        P = scipy.linalg.solve_discrete_are(A_, B_, Q_, R_)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as e:
        raise SolverError(
            f"dlqr: the discrete Riccati equation has no stabilizing solution: {e}"
        ) from e
    K = np.asarray(-np.linalg.solve(R_ + B_.T @ P @ B_, B_.T @ P @ A_), dtype=float)
    if not np.all(np.isfinite(K)) or not np.all(np.isfinite(P)):
        raise SolverError(
            "dlqr: the Riccati solution is not finite; check the scaling of A, B, Q, R"
        )
    return K


class LQR:
    """The linear law u = K x (report sign), as a controller object.

    ``U`` (optional) is checked: an input outside it raises :class:`InfeasibleError`, so a
    closed loop never applies an inadmissible input silently."""

    def __init__(self, K: ArrayLike, U: Polytope | None = None) -> None:
        K_ = np.atleast_2d(as_float_array("LQR", "K", K, "a finite gain matrix (m, n)"))
        if K_.ndim != 2 or K_.size == 0:
            raise DimensionError(f"LQR: K must be a nonempty (m, n) matrix, got shape {K_.shape}")
        if not np.all(np.isfinite(K_)):
            raise DimensionError(f"LQR: K holds NaN or inf: {show(K_)}; all entries must be finite")
        self.K = K_
        self.m, self.n = self.K.shape
        if U is not None and not isinstance(U, Polytope):
            raise DimensionError(f"LQR: U must be a Polytope or None, got {type(U).__name__}")
        if U is not None and U.dim != self.m:
            raise DimensionError(f"LQR: U lives in R^{U.dim} but K gives {self.m} inputs")
        self.U = U

    def control(self, x: ArrayLike) -> ControlResult:
        t0 = time.perf_counter()
        x_ = check_state(as_float_array("LQR.control", "x", x, "a state vector"), self.n, "LQR")
        u = self.K @ x_
        if self.U is not None and not self.U.contains(u):
            raise InfeasibleError(f"LQR: u = K x = {u} at x = {x_} is outside U")
        return ControlResult(u=u, solve_time=time.perf_counter() - t0)
