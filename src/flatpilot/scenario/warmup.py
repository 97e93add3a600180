"""Compile the flight's closed loop in a second process while the first one plans.

On a fresh install the compiled loop for a scenario's (plant, estimator, controller) kinds is
not in numba's disk cache yet: compiling it is the longest stage of a first ``flatpilot fly``.
The search and the trajectory compile kernels of their own, one core's work, so
``flatpilot fly`` starts this module in a second process (:func:`start_warmup`) when the loop is
not cached: it flies the scenario's vehicle and controller for two steps of a hover, which
compiles the loop into the cache, and the main process waits for it (:meth:`Warmup.wait`) just
before its own flight, which then loads the loop from the cache. Nothing else is shared: the
second process reads the scenario from its standard input and writes only numba's cache, and a
warm-up that fails or is stopped costs nothing but the main process compiling the loop itself.

Quadrotor scenarios are warmed, on the true state or on a filter's estimate (not ground robots
or payloads, which fly other loops).
"""

from __future__ import annotations

import pickle
import subprocess
import sys
from collections.abc import Callable

import numpy as np

__all__ = ["Warmup", "start_warmup", "loop_is_cached", "warm_flight", "main"]


class Warmup:
    """A running warm-up process.

    Parameters
    ----------
    process : subprocess.Popen
        The second process (``python -m flatpilot.scenario.warmup``).
    """

    def __init__(self, process):
        self.process = process

    def wait(self, timeout: float = 600.0, idle: Callable[[], None] | None = None) -> None:
        """Block until the warm-up has finished (at most ``timeout`` seconds, then stop it).

        Parameters
        ----------
        timeout : float
            Seconds to wait.
        idle : callable, optional
            Called first when the warm-up is still running: work for the otherwise idle wait.
        """
        if idle is not None and self.process.poll() is None:
            idle()
        try:
            self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.stop()

    def stop(self) -> None:
        """Stop the warm-up if it is still running (numba writes each cache file whole, or not)."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


def _warmable(scenario) -> bool:
    return scenario.robot not in ("unicycle", "car") and scenario.payload is None


def _kind_keys(scenario):
    """The (plant, estimator, controller) keys of the scenario's flight."""
    from flatpilot.control.dispatch import controller_kind
    from flatpilot.scenario.pipeline import QUAD_FILTER_KINDS, build_controller, build_vehicle
    from flatpilot.sim.kinds import Measured, estimator_kind, plant_kind, registered_estimators
    from flatpilot.vehicles import Quadrotor

    params, _ = build_vehicle(scenario.vehicle)
    vehicle = Quadrotor(params, motor_dynamics=scenario.vehicle.motor_dynamics)
    if scenario.estimation.filter == "none":
        estimator = estimator_kind(Measured())
    else:
        import flatpilot.estimation.flight  # noqa: F401  (registers the filters' kinds)

        estimator = registered_estimators()[QUAD_FILTER_KINDS[scenario.estimation.filter]]
    return (plant_kind(vehicle).key, estimator.key, controller_kind(build_controller(scenario.controller, params)).key)


def loop_is_cached(keys) -> bool:
    """Whether numba's disk cache holds a closed loop specialized for the kind ``keys``.

    Reads the loop's cache index (numba's own file); any failure to read it counts as "not
    cached".

    Parameters
    ----------
    keys : tuple of int
        (plant, estimator, controller) kind keys.
    """
    from flatpilot.sim.closed_loop import run_closed_loop

    try:
        index = run_closed_loop._cache._cache_file._load_index()
        literal = lambda t: getattr(t, "literal_value", None)  # noqa: E731
        return any(tuple(literal(t) for t in key[0][:3]) == tuple(keys) for key in index)
    except Exception:  # noqa: BLE001  (an unreadable or changed index: not cached)
        return False


def start_warmup(scenario) -> Warmup | None:
    """Start compiling the scenario's loop in a second process, when it is warmable and not cached.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    Warmup or None
        ``None`` when there is nothing to warm (already cached, or a scenario this module does
        not fly) or the process could not start.
    """
    if not _warmable(scenario):
        return None
    try:
        if loop_is_cached(_kind_keys(scenario)):
            return None
        process = subprocess.Popen([sys.executable, "-m", "flatpilot.scenario.warmup"], stdin=subprocess.PIPE,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        process.stdin.write(pickle.dumps(scenario))
        process.stdin.close()
    except Exception:  # noqa: BLE001  (no warm-up: the main process compiles, as it would anyway)
        return None
    return Warmup(process)


def warm_flight(scenario) -> None:
    """Fly the scenario's vehicle and controller for two steps of a hover at its start (compiles the loop).

    Parameters
    ----------
    scenario : Scenario
    """
    from flatpilot.scenario.pipeline import build_vehicle, flight_setup, fly_on_scenario_estimates
    from flatpilot.sim import Hover, simulate

    params, _ = build_vehicle(scenario.vehicle)
    yaw = float(scenario.mission.yaw)
    vehicle, controller, x0, disturbances = flight_setup(scenario, params, yaw)
    dt = scenario.simulation.dt
    hover = Hover(np.array(scenario.mission.start), yaw=yaw)
    if scenario.estimation.filter == "none":
        simulate(vehicle, controller, hover, duration=2 * dt, dt=dt, initial_state=x0, disturbances=disturbances)
    else:
        fly_on_scenario_estimates(scenario, vehicle, controller, hover, x0, disturbances, 2 * dt)


def main() -> None:
    """Entry of the second process: the pickled scenario on standard input."""
    warm_flight(pickle.load(sys.stdin.buffer))


if __name__ == "__main__":
    main()
