"""Controllers: quadrotor (hover PD, SO(3), SE(3), planar PD), gain certificates, and ground robots.

Quadrotor controllers follow the contract of ``docs/develop.md``; their compiled kinds are
listed in :mod:`flatpilot.control.dispatch`.
"""

from flatpilot.control.base import CONTROL_OUT_DIM, QuadController
from flatpilot.control.certificate import LeeCertificate, lee_certificate, reference_force_bound
from flatpilot.control.dispatch import check_reference, wrench_batch
from flatpilot.control.ground import AicardiPoseController, FlatPDTracker, SiegwartPoseController
from flatpilot.control.hover import HoverPD
from flatpilot.control.linear import LQRResult, lqr, place
from flatpilot.control.planar import PlanarPD, PlanarQuadrotor, planar_reference
from flatpilot.control.se3 import SE3Controller
from flatpilot.control.so3 import SO3Controller

__all__ = [
    # quadrotor controllers
    "CONTROL_OUT_DIM",
    "HoverPD",
    "LeeCertificate",
    "PlanarPD",
    "PlanarQuadrotor",
    "QuadController",
    "SE3Controller",
    "SO3Controller",
    "check_reference",
    "lee_certificate",
    "planar_reference",
    "reference_force_bound",
    "wrench_batch",
    # ground robots and linear systems
    "AicardiPoseController",
    "FlatPDTracker",
    "LQRResult",
    "SiegwartPoseController",
    "lqr",
    "place",
]
