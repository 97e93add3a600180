"""Rotations and frame conventions (see :mod:`flatpilot.geometry.rotations`)."""

from flatpilot.geometry.rotations import (
    attitude_error,
    attitude_error_function,
    body_rates_to_euler_rates,
    euler_rates_to_body_rates,
    euler_zxy_to_rotmat,
    hat,
    quat_to_rotmat,
    rotmat_to_euler_zxy,
    rotmat_to_quat,
    vee,
)

__all__ = [
    "attitude_error",
    "attitude_error_function",
    "body_rates_to_euler_rates",
    "euler_rates_to_body_rates",
    "euler_zxy_to_rotmat",
    "hat",
    "quat_to_rotmat",
    "rotmat_to_euler_zxy",
    "rotmat_to_quat",
    "vee",
]
