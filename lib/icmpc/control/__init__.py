"""Controllers of the report, each built once and called per step with ``control(x)``.

- :class:`LQR` (u = K x, the report's sign) and :func:`dlqr`
- :class:`VertexControl` (Appendix B), :class:`MinkowskiControl` (Appendix C)
- :class:`InterpolationControl` (Algorithm 1, nominal and robust),
  :class:`ImprovedInterpolationControl` (Algorithm 2: lifted (1.20)-(1.21), Minkowski (1.22))
- :class:`ExplicitInterpolationControl`: Algorithm 1's partition of C_N and its affine laws,
  no optimization online
- :func:`design_tracking_ic`: the tracking IC on the robot-frame error (both inputs,
  curved references, robust for the exact unicycle step)
- :class:`MPC` (eqs. (2.5)-(2.11); ``prediction="frozen"`` is MPC1, ``"time-varying"`` MPC2)
- :class:`LinearMPC` and :class:`TrackingMPC`: MPC with state, input and terminal
  constraints on the IC's own model and sets (the fair IC-versus-MPC study)
"""

from .base import (
    DEFAULT_LP_SOLVER,
    DEFAULT_QP_SOLVER,
    ControlResult,
    ICResult,
    MinkowskiResult,
    MPCResult,
    VertexResult,
)
from .explicit import ExplicitInterpolationControl
from .interpolation import (
    ICDesign,
    ImprovedInterpolationControl,
    InterpolationControl,
    design_ic,
    design_tracking_ic,
)
from .lqr import LQR, dlqr
from .mpc import MPC, LinearMPC, TrackingMPC, condense, condense_loop
from .vertex import MinkowskiControl, VertexControl

__all__ = [
    "DEFAULT_LP_SOLVER",
    "DEFAULT_QP_SOLVER",
    "LQR",
    "MPC",
    "ControlResult",
    "ExplicitInterpolationControl",
    "ICDesign",
    "ICResult",
    "ImprovedInterpolationControl",
    "InterpolationControl",
    "LinearMPC",
    "MPCResult",
    "MinkowskiControl",
    "MinkowskiResult",
    "TrackingMPC",
    "VertexControl",
    "VertexResult",
    "condense",
    "condense_loop",
    "design_ic",
    "design_tracking_ic",
    "dlqr",
]
