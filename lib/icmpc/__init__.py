"""icmpc: set-theoretic interpolation control and MPC of a two-wheel mobile robot.

The set core: :class:`Polytope` (H-representation) and the invariant and controllable sets of
Appendix A of the report (:mod:`icmpc.sets`). Batch closed loops: :func:`simulate_batch`
and :class:`BatchResult` (:mod:`icmpc.batch`, imported on first use).
"""

import os
from typing import Any

# One BLAS thread unless the user chose otherwise (before numpy loads OpenBLAS, and for every
# process started from here: notebook kernels, sweep workers). The matrices here are small
# (at most a few hundred rows), and two processes that each run OpenBLAS's thread pool on
# this 2-core machine (the test suite's two workers, a notebook beside a sweep) made a 3 x 3
# solve_triangular take 8 ms instead of 22 us (measured side by side). Set
# OPENBLAS_NUM_THREADS yourself to override (before importing numpy or icmpc).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from .errors import (
    ConvergenceError,
    DimensionError,
    EmptySetError,
    IcmpcError,
    InfeasibleError,
    SolverError,
    UnboundedSetError,
)
from .polytope import Polytope

__version__ = "0.1.0"

__all__ = [
    "BatchResult",
    "ConvergenceError",
    "DimensionError",
    "EmptySetError",
    "IcmpcError",
    "InfeasibleError",
    "Polytope",
    "SolverError",
    "UnboundedSetError",
    "__version__",
    "simulate_batch",
]


def __getattr__(name: str) -> Any:
    """The batch API on first use (``import icmpc`` stays light: no controllers imported)."""
    if name in ("simulate_batch", "BatchResult"):
        from . import batch

        return getattr(batch, name)
    raise AttributeError(f"module 'icmpc' has no attribute {name!r}")
