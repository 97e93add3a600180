"""flatpilot: plan and fly robots through obstacle-dense worlds.

world -> occupancy grid -> path search -> minimum-snap trajectory -> differential flatness ->
controller -> nonlinear simulation -> metrics, plots and an interactive viewer.

Subpackages are imported on demand; ``import flatpilot`` stays cheap.
"""

from importlib import import_module

__version__ = "0.1.0"

_SUBPACKAGES = {
    "errors", "output", "geometry", "vehicles", "world", "planning", "trajectory", "control",
    "sim", "estimation", "optimal", "tuning", "teams", "viz", "scenario", "campaigns",
}


def __getattr__(name):
    if name in _SUBPACKAGES:
        return import_module(f"flatpilot.{name}")
    raise AttributeError(f"module 'flatpilot' has no attribute {name!r}")
