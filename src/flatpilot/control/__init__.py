"""Controllers: quadrotor (hover PD, SO(3), SE(3), planar PD) and ground robots."""

from flatpilot.control.base import CONTROL_OUT_DIM, QuadController
from flatpilot.control.hover import HoverPD

__all__ = ["CONTROL_OUT_DIM", "HoverPD", "QuadController"]
