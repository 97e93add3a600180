"""The closed loop compiles one body per kind combination, not one per argument spelling.

Each needless specialization costs seconds of a first run: the vehicle index reached the
per-vehicle loop as ``uint64`` from the parallel body and as ``int64`` from the sequential typing
pass, which compiled the whole per-vehicle loop twice.
"""

import os
import subprocess
import sys

CHECK = """
import numpy as np
from flatpilot.control import SE3Controller
from flatpilot.sim import Hover, closed_loop, simulate
from flatpilot.vehicles import Quadrotor, preset

p = preset("crazyflie")
quad, law = Quadrotor(p), SE3Controller(p)
simulate(quad, law, Hover([0.0, 0.0, 1.0]), duration=0.01, dt=0.002)
simulate(quad, [law, law], Hover([0.0, 0.0, 1.0]), duration=0.01, dt=0.002)


class Fixed:  # flat outputs handed over as one array, writable or not (a writable one is read in place)
    duration = 0.01

    def __init__(self, writeable):
        self.rows = Hover([0.0, 0.0, 1.0]).flat_outputs(np.arange(6) * 0.002)
        self.rows.flags.writeable = writeable

    def flat_outputs(self, t):
        return self.rows


flown = [simulate(quad, law, ref, duration=0.01, dt=0.002).states for ref in (Fixed(True), Fixed(False))]
assert np.array_equal(flown[0], flown[1])
import inspect
at = list(inspect.signature(closed_loop._fly_one.py_func).parameters).index("v")
print(len(closed_loop.run_closed_loop.signatures), sorted(str(sig[at]) for sig in closed_loop._fly_one.signatures))
"""


def test_the_per_vehicle_loop_takes_one_index_type(tmp_path):
    """Typed from scratch (a private numba cache: a loop loaded from the cache shows no callee signatures)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", CHECK], env=env, capture_output=True, text=True, timeout=600, check=True)
    assert out.stdout.strip().splitlines()[-1] == "1 ['int64']"


def _loop_kernels():
    """Every flatpilot dispatcher the registered kinds' kernels reach through the names they call."""
    from numba.core.registry import CPUDispatcher

    import flatpilot.estimation.flight  # noqa: F401  (registers the filters)
    import flatpilot.sim.seeded  # noqa: F401  (registers the seeded noise)
    from flatpilot.control.dispatch import registered_controllers
    from flatpilot.sim.kinds import registered_estimators, registered_plants

    roots = [k.kernel for k in registered_controllers().values()]
    roots += [k.kernel for k in registered_estimators().values()]
    for kind in registered_plants().values():
        roots += [kind.actuate, kind.step, kind.state_ok, kind.kinematics, kind.collides, kind.free_distance]
    seen, todo = {}, list(roots)
    while todo:
        d = todo.pop()
        name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
        if name in seen or not name.startswith("flatpilot."):
            continue
        seen[name] = d
        for ref in d.py_func.__code__.co_names:
            target = d.py_func.__globals__.get(ref)
            if isinstance(target, CPUDispatcher):
                todo.append(target)
    return seen


def test_every_kernel_the_loop_reaches_is_compiled_without_reference_counting():
    """numba keys a compiled kernel by its argument types, not its options: each carries ``LOOP_KERNEL``
    itself, or one compiled first elsewhere (with reference counting) would be linked into the loop."""
    from numba.core.caching import NullCache

    from flatpilot.kernels import LOOP_KERNEL

    kernels = _loop_kernels()
    assert len(kernels) > 60 and "flatpilot.vehicles.quadrotor.derivative_kernel" in kernels
    options = {k: v for k, v in LOOP_KERNEL.items() if k != "cache"}       # the cache is the dispatcher's
    missing = sorted(name for name, d in kernels.items()
                     if any(d.targetoptions.get(k) != v for k, v in options.items()) or isinstance(d._cache, NullCache))
    assert missing == []
