"""Closed-loop metrics: tracking cost, errors, constraint margins, compute time per step."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DimensionError
from .polytope import Polytope
from .simulate import Trajectory

__all__ = ["constraint_margin", "round_floats", "timing", "tracking_cost"]

Array = NDArray[np.float64]


def tracking_cost(error: ArrayLike, u: ArrayLike, Q: ArrayLike, R: ArrayLike) -> float:
    r""":math:`\sum_k e_k^T Q e_k + \bar u_k^T R \bar u_k` over the run (cf. (1.7), (2.5))."""
    E = np.atleast_2d(np.asarray(error, dtype=float))
    Uu = np.atleast_2d(np.asarray(u, dtype=float))
    Q_ = np.atleast_2d(Q)
    R_ = np.atleast_2d(R)
    return float(np.einsum("ki,ij,kj->", E, Q_, E) + np.einsum("ki,ij,kj->", Uu, R_, Uu))


def constraint_margin(P: Polytope, points: ArrayLike) -> float:
    """min over the points and the rows of g - F x (rows normalized): >= 0 means all inside,
    the value is the distance to the nearest facet at the tightest moment."""
    F, g, _ = P.minimal()._normalized
    X = np.atleast_2d(np.asarray(points, dtype=float))
    return float(np.min(g - X @ F.T))


def timing(traj: Trajectory) -> dict[str, Any]:
    """Per-step compute time [us]: median, p90, max and the series (not deterministic)."""
    t = traj.solve_time * 1e6
    return {
        "median_us": float(np.median(t)),
        "p90_us": float(np.percentile(t, 90)),
        "max_us": float(np.max(t)),
        "per_step_us": [float(v) for v in t],
    }


def round_floats(obj: Any, digits: int = 9) -> Any:
    """Floats rounded to ``digits`` significant digits (recursively), so that results files
    are byte-identical across reruns and machines up to last-bit differences."""
    if isinstance(obj, float | np.floating):
        v = float(obj)
        if v == 0.0 or not np.isfinite(v):
            return 0.0 if v == 0.0 else v
        return float(f"{v:.{digits}g}")
    if isinstance(obj, np.ndarray):
        return round_floats(obj.tolist(), digits)
    if isinstance(obj, dict):
        return {k: round_floats(v, digits) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [round_floats(v, digits) for v in obj]
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def settling_time(t: ArrayLike, error: ArrayLike, fraction: float = 0.02) -> float:
    """The first time from which the error norm stays at or below ``fraction`` of its initial
    norm (the usual 2 % settling time); the last time if it never settles, 0 if it starts at 0.
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    e = np.linalg.norm(np.atleast_2d(np.asarray(error, dtype=float)), axis=1)
    if tt.shape != e.shape:
        raise DimensionError(f"t and error need the same length, got {tt.shape} and {e.shape}")
    if e[0] == 0.0:
        return 0.0
    outside = np.flatnonzero(e > fraction * e[0])
    if outside.size == 0:
        return float(tt[0])
    k = int(outside[-1]) + 1
    return float(tt[min(k, len(tt) - 1)])
