"""Vehicle models and parameter sets."""

from flatpilot.vehicles.ground import ChainedSystem, ExtendedUnicycle, KinematicCar, Unicycle
from flatpilot.vehicles.linear import LinearSystem
from flatpilot.vehicles.mixing import allocate, rotor_thrusts_to_wrench, wrench_to_rotor_thrusts
from flatpilot.vehicles.params import QuadrotorParams, load_params, preset, preset_names
from flatpilot.vehicles.planar import PlanarQuadrotor
from flatpilot.vehicles.quadrotor import Quadrotor

__all__ = [
    "ChainedSystem",
    "ExtendedUnicycle",
    "KinematicCar",
    "LinearSystem",
    "PlanarQuadrotor",
    "Quadrotor",
    "QuadrotorParams",
    "allocate",
    "load_params",
    "preset",
    "preset_names",
    "rotor_thrusts_to_wrench",
    "Unicycle",
    "wrench_to_rotor_thrusts",
]
