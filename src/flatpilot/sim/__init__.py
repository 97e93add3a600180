"""Integration, closed-loop simulation, disturbances, results and metrics."""

from flatpilot.sim.disturbances import Disturbances, Impulse
from flatpilot.sim.integrate import euler_step, integrate, rk4_step
from flatpilot.sim.open_loop import simulate_open_loop
from flatpilot.sim.reference import Hover
from flatpilot.sim.result import ExitStatus, SimulationResult
from flatpilot.sim.simulate import simulate

__all__ = [
    "Disturbances",
    "ExitStatus",
    "Hover",
    "Impulse",
    "SimulationResult",
    "euler_step",
    "integrate",
    "rk4_step",
    "simulate",
    "simulate_open_loop",
]
