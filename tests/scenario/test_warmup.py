"""The first-run warm-up: a second process compiles exactly the loop the flight then loads."""

import os
import subprocess
import sys

import pytest

from flatpilot.scenario import builtin_scenario
from flatpilot.scenario.warmup import _kind_keys, loop_is_cached, start_warmup, warm_flight

FLY_AND_COUNT = """
from flatpilot.scenario import builtin_scenario
from flatpilot.scenario.pipeline import fly
from flatpilot.sim.closed_loop import run_closed_loop

report = fly(builtin_scenario("rubble"))
print(bool(report), sum(run_closed_loop.stats.cache_hits.values()), sum(run_closed_loop.stats.cache_misses.values()))
"""


def test_the_warm_flight_compiles_the_loop_the_mission_flies(tmp_path):
    """Warm in one process, fly in another with the same (private) cache: the flight compiles no loop."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    warm = "import pickle, sys; from flatpilot.scenario import builtin_scenario; sys.stdout.buffer.write(pickle.dumps(builtin_scenario('rubble')))"
    scenario = subprocess.run([sys.executable, "-c", warm], capture_output=True, check=True).stdout
    subprocess.run([sys.executable, "-m", "flatpilot.scenario.warmup"], input=scenario, env=env, check=True,
                   capture_output=True, timeout=600)
    out = subprocess.run([sys.executable, "-c", FLY_AND_COUNT], env=env, capture_output=True, text=True, check=True,
                         timeout=600)
    assert out.stdout.split() == ["True", "1", "0"]


@pytest.mark.parametrize("name", ["rubble", "rubble-ekf"])
def test_a_cached_loop_is_seen_and_not_warmed_again(name):
    """On the true state and on the MEKF: the keys the warm-up looks for are those its flight compiles."""
    scenario = builtin_scenario(name)
    warm_flight(scenario)                                  # this process compiles (or loads) the loop
    assert loop_is_cached(_kind_keys(scenario))
    assert not loop_is_cached((1, 2, 3))
    assert start_warmup(scenario) is None


def test_scenarios_that_fly_other_loops_are_not_warmed():
    for name in ("warehouse-car", "payload"):
        assert start_warmup(builtin_scenario(name)) is None


def test_the_wait_does_its_idle_work_only_while_the_warmup_runs():
    from flatpilot.scenario.warmup import Warmup

    calls = []
    running = Warmup(subprocess.Popen([sys.executable, "-c", "import time; time.sleep(1.0)"]))
    running.wait(idle=lambda: calls.append(running.process.poll()))
    assert calls == [None] and running.process.returncode == 0
    done = Warmup(subprocess.Popen([sys.executable, "-c", "pass"]))
    done.process.wait()
    done.wait(idle=lambda: calls.append("late"))
    assert calls == [None]


def test_the_report_modules_load_ahead_of_the_report():
    """In a fresh process (this one may have loaded them already): not loaded before, loaded after."""
    check = """
import sys
from flatpilot.scenario.report import preload
wanted = {"flatpilot.viz.world_plot", "flatpilot.viz.viewer", "mpl_toolkits.mplot3d"}
before = wanted & set(sys.modules)
preload()
print(sorted(before), sorted(wanted - set(sys.modules)))
"""
    out = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, check=True, timeout=300)
    assert out.stdout.split() == ["[]", "[]"]
