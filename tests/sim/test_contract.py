"""The plant / estimator / controller contract: registered kinds, the worked example of
docs/develop.md, a controller written in Python, and the on-disk cache of the specialized loop."""

import importlib.util
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from flatpilot.control import HoverPD, SE3Controller
from flatpilot.control.dispatch import controller_kind, registered_controllers
from flatpilot.errors import InvalidInput
from flatpilot.sim import Disturbances, Hover, simulate
from flatpilot.sim.kinds import plant_kind, registered_estimators, registered_plants
from flatpilot.trajectory import Circle
from flatpilot.vehicles import Quadrotor, preset

DEVELOP = Path(__file__).resolve().parents[2] / "docs" / "develop.md"


def _develop_example() -> str:
    text = DEVELOP.read_text()
    start = text.index("Worked example")
    return re.search(r"```python\n(.*?)```", text[start:], re.S).group(1)


def test_develop_example_adds_a_controller(tmp_path):
    """The docs' example registers a new kind; the compiled loop flies it exactly as its law says.

    With no moments at a level attitude the vehicle stays level, and the held thrust
    ``m (g + a_z)`` makes ``z`` follow the sampled PD recursion exactly (RK4 is exact for a
    constant acceleration over the step). The rigid body: the preset's rotor drag would add a
    velocity-dependent force the recursion does not have.
    """
    # imported as a module of its own, as a user's file would be (numba caches its kernel by file)
    source = tmp_path / "level_pd_example.py"
    source.write_text(_develop_example())
    spec = importlib.util.spec_from_file_location("level_pd_example", source)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    LevelPD = module.LevelPD
    assert registered_controllers()["level_pd"].cls is LevelPD
    p = preset("hummingbird").without_aerodynamics()
    quad = Quadrotor(p)
    dt, steps = 0.002, 1500
    res = simulate(quad, LevelPD(p), Hover([0.0, 0.0, 1.5]), duration=steps * dt, dt=dt,
                   initial_state=quad.hover_state([0.0, 0.0, 1.0]))
    assert res.status
    z, v = 1.0, 0.0
    expected = [z]
    for _ in range(steps):
        a = -3.0 * v - 4.0 * (z - 1.5)
        z, v = z + dt * v + 0.5 * dt * dt * a, v + dt * a
        expected.append(z)
    np.testing.assert_allclose(res.positions[:, 2], expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.positions[:, :2], 0.0, atol=1e-15)


class PythonSE3:
    """A controller written in Python: calls SE3Controller's batched wrench (not a registered kind)."""

    def __init__(self, params):
        self.inner = SE3Controller(params)
        self.needs = 4
        self.calls = 0

    def wrench(self, states, refs):
        self.calls += 1
        return self.inner.wrench(states, refs)


@pytest.mark.parametrize("motors", [False, True])
def test_python_controller_flies_like_the_compiled_kind(motors):
    """The slower Python path runs the same plant, estimator and guards: identical bits."""
    p = preset("hummingbird")
    quads = [Quadrotor(p, motor_dynamics=motors), Quadrotor(p.replace(mass=0.55), motor_dynamics=motors)]
    refs = [Circle([0, 0, 1.0], 0.5, 3.0), Hover([0.2, 0.0, 1.2])]
    x0 = np.stack([quads[0].hover_state([0.3, 0.0, 1.0]), quads[1].hover_state([0.0, 0.1, 1.0])])
    noise = Disturbances(wind=[1.0, 0.0, 0.0], gust_std=0.5, position_noise=1e-3, seed=4)
    law = PythonSE3(p)
    ours = simulate(quads, law, refs, duration=1.0, initial_state=x0, disturbances=noise, record_every=2)
    compiled = simulate(quads, SE3Controller(p), refs, duration=1.0, initial_state=x0, disturbances=noise,
                        record_every=2)
    assert law.calls == 501
    assert list(ours.status) == list(compiled.status)
    for name in ("states_batch", "control_batch", "thrusts_batch", "end_time", "saturated_fraction", "end_position"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(compiled, name), err_msg=name)


def test_python_controller_output_is_checked():
    class Wrong:
        def wrench(self, states, refs):
            return np.zeros((states.shape[0], 3))

    p = preset("crazyflie")
    with pytest.raises(InvalidInput, match="controller.wrench"):
        simulate(Quadrotor(p), Wrong(), Hover([0, 0, 1.0]), duration=0.1)


def test_unknown_kinds_are_refused_by_name():
    p = preset("crazyflie")
    with pytest.raises(InvalidInput, match="plant kind"):
        simulate(object(), HoverPD(p), Hover([0, 0, 1.0]), duration=0.1)
    with pytest.raises(InvalidInput, match="not a registered controller kind"):
        simulate(Quadrotor(p), object(), Hover([0, 0, 1.0]), duration=0.1)
    with pytest.raises(InvalidInput, match="estimator"):
        simulate(Quadrotor(p), HoverPD(p), Hover([0, 0, 1.0]), duration=0.1, estimator=object())


def test_builtin_kinds_are_registered():
    assert {"hover", "so3", "se3"} <= set(registered_controllers())
    assert {"quadrotor", "quadrotor_motors"} <= set(registered_plants())
    assert "measured" in registered_estimators()
    p = preset("crazyflie")
    assert controller_kind(SE3Controller(p)).name == "se3"
    assert plant_kind(Quadrotor(p, motor_dynamics=True)).name == "quadrotor_motors"


def test_specialized_loop_is_loaded_from_the_disk_cache(tmp_path):
    """A second process loads the compiled (plant, estimator, controller) loop instead of compiling it."""
    script = textwrap.dedent("""
        from flatpilot.control import HoverPD
        from flatpilot.sim import Hover, simulate
        from flatpilot.sim.closed_loop import run_closed_loop
        from flatpilot.vehicles import Quadrotor, preset
        p = preset("crazyflie")
        simulate(Quadrotor(p), HoverPD(p), Hover([0, 0, 1.0]), duration=0.01)
        print(sum(run_closed_loop.stats.cache_hits.values()))
    """)
    runs = [subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
            for _ in range(2)]
    assert int(runs[1].stdout.split()[-1]) >= 1
