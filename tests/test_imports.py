"""What a quadrotor flight imports: the libraries that only other robots and other stages need stay
unloaded, so ``flatpilot fly`` does not wait for them (scipy.signal and scipy.stats alone took
0.6 s of every flight, scipy.interpolate with scipy.optimize another 0.15 s)."""

import subprocess
import sys

_FLIGHT = """
import sys
import numpy as np
import flatpilot.scenario.pipeline, flatpilot.scenario.report, flatpilot.trajectory, flatpilot.sim, flatpilot.world
from flatpilot.sim import Disturbances
Disturbances(wind=[1.0, 0.0, 0.0], gust_std=0.3, seed=1).sample(np.linspace(0.0, 1.0, 101), n_vehicles=2)
print(" ".join(name for name in {names!r} if name in sys.modules))
"""
_UNUSED = ("scipy.signal", "scipy.stats", "scipy.interpolate", "scipy.optimize", "mpmath",
           "flatpilot.trajectory.planar_basis", "flatpilot.trajectory.timed_path")


def test_a_quadrotor_flight_leaves_the_other_robots_libraries_unloaded():
    out = subprocess.run([sys.executable, "-c", _FLIGHT.format(names=_UNUSED)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == []


def test_the_ground_names_still_load_on_first_use():
    import flatpilot.trajectory as trajectory
    from flatpilot.trajectory.planar_basis import BSplineBasis

    assert trajectory.BSplineBasis is BSplineBasis and "BSplineBasis" in dir(trajectory)
