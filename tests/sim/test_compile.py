"""The closed loop compiles one body per kind combination, not one per argument spelling.

Each needless specialization costs seconds of a first run: the vehicle index reached the
per-vehicle loop as ``uint64`` from the parallel body and as ``int64`` from the sequential typing
pass, which compiled the whole per-vehicle loop twice.
"""

import os
import subprocess
import sys

CHECK = """
from flatpilot.control import SE3Controller
from flatpilot.sim import Hover, closed_loop, simulate
from flatpilot.vehicles import Quadrotor, preset

p = preset("crazyflie")
quad, law = Quadrotor(p), SE3Controller(p)
simulate(quad, law, Hover([0.0, 0.0, 1.0]), duration=0.01, dt=0.002)
simulate(quad, [law, law], Hover([0.0, 0.0, 1.0]), duration=0.01, dt=0.002)
import inspect
at = list(inspect.signature(closed_loop._fly_one.py_func).parameters).index("v")
print(sorted(str(sig[at]) for sig in closed_loop._fly_one.signatures))
"""


def test_the_per_vehicle_loop_takes_one_index_type(tmp_path):
    """Typed from scratch (a private numba cache: a loop loaded from the cache shows no callee signatures)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", CHECK], env=env, capture_output=True, text=True, timeout=600, check=True)
    assert out.stdout.strip().splitlines()[-1] == "['int64']"
