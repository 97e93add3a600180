"""Running a campaign: plan once, fly every run in big batched compiled calls, keep per-run metrics.

The scenario is planned once (the randomization touches the vehicle, the wind, the sensors, the
gains and the initial state, never the plan). Runs are flown in chunks of ``chunk`` runs (a task
of an executor, :mod:`flatpilot.tuning.executors`, and a checkpoint), each chunk in batches of
``batch`` vehicles, one :func:`~flatpilot.sim.simulate` call each: the runs' perturbations are
per-vehicle rows of that call (plant rows with the mass and inertia scaled, gain rows, initial
states, mean wind), the gusts are drawn per run from the run's seed
(:func:`~flatpilot.sim.seeded.seeded_gusts`) and the sensor noise inside the compiled loop
(:class:`~flatpilot.sim.seeded.SeededNoise`), so no Python work is done per run. Every draw is a
function of the run's seed alone: a run's metrics are the same bits in a batch of one or of
thousands, in any chunking and on every executor. Chunks are checkpointed as they finish; a
resumed campaign flies only the chunks not yet done.

The flight is guarded by the world (``simulate(..., world=...)``): a vehicle whose body sphere
touches an obstacle, a wall or the ceiling stops with ``COLLIDED`` at that step; below the floor
with ``CRASHED``. Histories are recorded every ``record_every`` steps (100 Hz by default) and
reduced per run in one compiled pass (:mod:`flatpilot.campaigns.judge`), then dropped.

Per-run metrics (:data:`METRICS`): the simulator's exit status; whether the mission succeeded
(complete, the body sphere above the floor before the landing descent, within the landing
tolerance of the target); tracking RMSE (m) and minimum clearance (m, the guard's distance,
:func:`flatpilot.sim.guards.clearance`, and the height above the floor before the descent) over
the recorded rows; goal error (m, at the end); peak rotor thrust (N) over the recorded rows; the
time the flight ended (s).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatpilot.campaigns.judge import judge_batch
from flatpilot.campaigns.spec import CampaignSpec, run_table
from flatpilot.errors import FlatpilotError, InvalidInput

__all__ = ["METRICS", "CampaignPlan", "PlanningFailed", "prepare_campaign", "fly_runs", "run_campaign",
           "CampaignRuns", "replay_run", "RECORD_RATE"]

#: Columns of the per-run metrics array.
METRICS = ("status", "success", "rmse", "goal_error", "min_clearance", "peak_thrust", "end_time")
#: Rate (Hz) of the recorded rows the metrics are reduced from (at most every step).
RECORD_RATE = 100.0


class PlanningFailed(FlatpilotError):
    """The campaign's scenario could not be planned (no path, repair or feasibility failed)."""


@dataclass(frozen=True, eq=False)
class CampaignPlan:
    """What every run shares: the scenario, its plan, the nominal vehicle and controller (picklable).

    Attributes
    ----------
    spec : CampaignSpec
    scenario : Scenario
    trajectory : Trajectory
        The planned reference.
    params : QuadrotorParams
        The nominal vehicle (the controller's model).
    vehicle : Quadrotor
        The nominal plant (the scenario's drag); runs scale its packed row.
    controller : QuadController
        The nominal controller; runs scale its gains vector.
    radius : float
        Vehicle radius (m), the guard's body sphere.
    target : numpy.ndarray, shape (3,)
        Where the flight must end (m).
    descent_start : float
        Time (s) from which the landing descent may reach the floor (inf without landing).
    report : FlightReport
        The planning report (world, waypoints, trajectory) the replays' viewers draw.
    """

    spec: CampaignSpec
    scenario: object
    trajectory: object
    params: object
    vehicle: object
    controller: object
    radius: float
    target: np.ndarray
    descent_start: float
    report: object

    @property
    def steps(self) -> int:
        """Steps of every flight (the trajectory and the settle time)."""
        sim = self.scenario.simulation
        return int(round((self.trajectory.duration + sim.settle_time) / sim.dt))

    @property
    def record_every(self) -> int:
        """Steps between recorded rows (:data:`RECORD_RATE`)."""
        return max(1, int(round(1.0 / (RECORD_RATE * self.scenario.simulation.dt))))


def prepare_campaign(spec: CampaignSpec) -> CampaignPlan:
    """Load and plan the campaign's scenario once, and check every run's step size.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.

    Raises
    ------
    InvalidInput
        A scenario that cannot be flown as written, or gains that make its step unstable.
    PlanningFailed
        When planning fails (the mission status and its reason in the message).
    """
    from flatpilot.scenario.builtin import resolve_scenario
    from flatpilot.scenario.pipeline import build_controller, build_vehicle, plan
    from flatpilot.vehicles import Quadrotor

    scenario = resolve_scenario(spec.scenario)
    if scenario.robot != "quadrotor":
        raise InvalidInput(f"{spec.source}: campaigns fly quadrotor scenarios; {spec.scenario} is a {scenario.robot}")
    report = plan(scenario)
    if report.trajectory is None:
        raise PlanningFailed(f"{spec.scenario}: planning failed ({report.status.name.lower()}): {report.message}")
    params, radius = build_vehicle(scenario.vehicle)
    drag = scenario.disturbances.drag
    plant = params if drag is None else params.replace(drag_coefficients=np.array(drag))
    vehicle = Quadrotor(plant, motor_dynamics=scenario.vehicle.motor_dynamics)
    controller = build_controller(scenario.controller, params)
    _check_steps(vehicle, controller, run_table(spec, np.arange(spec.runs))["gain_scale"], scenario.simulation.dt)
    return CampaignPlan(spec, scenario, report.trajectory, params, vehicle, controller, float(radius),
                        np.asarray(report.target, float), report.descent_start, report)


def _check_steps(vehicle, controller, scales, dt) -> None:
    """Refuse gain scales whose loops are unstable at ``dt`` (linearized, :mod:`flatpilot.sim.stability`)."""
    from flatpilot.sim.kinds import plant_kind
    from flatpilot.sim.stability import check_step, spectral_radius

    loops = controller.loop_gains()
    gains = controller.gains_vector()
    scales = np.unique(scales)
    doubled = controller.with_gains_vector(2.0 * gains).loop_gains()
    if loops.size == 0 or not np.allclose(doubled, 2.0 * loops, rtol=1e-12, atol=0.0):
        for s in scales:                                    # loops not linear in the gains: each scale
            check_step([vehicle], [controller.with_gains_vector(gains * s)], dt)
        return
    tau = plant_kind(vehicle).lag(vehicle)
    rho = spectral_radius((scales[:, None] * loops[None, :, 0]).ravel(), (scales[:, None] * loops[None, :, 1]).ravel(),
                          tau, dt).reshape(scales.size, -1)
    bad = np.flatnonzero(np.any(rho > 1.0 + 1e-12, axis=1))
    if bad.size:
        check_step([vehicle], [controller.with_gains_vector(gains * scales[bad[0]])], dt)   # raises, naming the limit


class _Wind:
    """The runs' wind for one batch (the ``sample(t, n)`` of :class:`~flatpilot.sim.Disturbances`): (n, K or 1, 3)."""

    def __init__(self, wind):
        self.wind = wind

    def sample(self, times, n_vehicles: int) -> dict:
        zeros = np.zeros((1, 1, 3))
        return {"wind": self.wind, "force": zeros, "torque": zeros, "noise": np.zeros((1, 1, 13))}


def _flight_inputs(plan: CampaignPlan, table: dict, rows: slice) -> dict:
    """The per-vehicle rows of one batch: plant, gains, initial states, wind, sensor noise."""
    from flatpilot.sim.kinds import plant_kind
    from flatpilot.sim.seeded import SeededNoise, seeded_gusts
    from flatpilot.vehicles.layout import PLANT_INERTIA, PLANT_INERTIA_INV, PLANT_MASS

    s, vehicle, params = plan.scenario, plan.vehicle, plan.vehicle.params
    d = s.disturbances
    pick = {k: v[rows] for k, v in table.items()}
    n = pick["mass_scale"].size
    plant = np.tile(plant_kind(vehicle).pack(vehicle), (n, 1))
    inertia = params.inertia[None] * pick["inertia_scale"][:, None, None]
    plant[:, PLANT_MASS] = params.mass * pick["mass_scale"]
    plant[:, PLANT_INERTIA:PLANT_INERTIA + 9] = inertia.reshape(n, 9)
    plant[:, PLANT_INERTIA_INV:PLANT_INERTIA_INV + 9] = np.linalg.inv(inertia).reshape(n, 9)
    gains = plan.controller.gains_vector()[None] * pick["gain_scale"][:, None]
    yaw0 = float(plan.trajectory.flat_outputs(np.zeros(1))[0, 15])
    x0 = np.tile(vehicle.hover_state(np.array(s.mission.start, float), yaw=yaw0), (n, 1))
    x0[:, 0:3] += pick["start_offset"][:, None] * pick["start_direction"]
    if vehicle.motor_dynamics:
        x0[:, 13:17] = np.sqrt(params.hover_thrust * pick["mass_scale"] / params.k_thrust)[:, None]
    heading = pick["wind_heading"]
    mean = np.array(d.wind) + pick["wind_speed"][:, None] * np.column_stack([np.cos(heading), np.sin(heading), np.zeros(n)])
    sigma = np.maximum(d.gust_std, pick["gust_std"])
    seeds = pick["disturbance_seed"]
    wind = (mean[:, None, :] if not np.any(sigma > 0)
            else seeded_gusts(seeds, sigma, d.gust_time_constant, s.simulation.dt, plan.steps, mean))
    std = np.column_stack([np.maximum(getattr(d, k), pick[k]) for k in ("position_noise", "velocity_noise",
                                                                        "attitude_noise", "rate_noise")])
    return {"plant_rows": plant, "gain_rows": gains, "initial_state": x0, "disturbances": _Wind(wind),
            "estimator": SeededNoise(std, seeds)}


def _fly(plan: CampaignPlan, inputs: dict, record_every: int):
    from flatpilot.sim import simulate

    sim = plan.scenario.simulation
    return simulate(plan.vehicle, plan.controller, plan.trajectory, duration=plan.steps * sim.dt, dt=sim.dt,
                    world=plan.report.world, radius=plan.radius, record_every=record_every, check_step=False,
                    **inputs)


def fly_runs(plan: CampaignPlan, indices, *, batch: int = 512, timings: dict | None = None) -> np.ndarray:
    """Fly the runs ``indices`` and reduce each to its metrics.

    Parameters
    ----------
    plan : CampaignPlan
        From :func:`prepare_campaign`.
    indices : array_like of int, shape (n,)
        Run indices.
    batch : int, optional
        Vehicles per batched simulation (memory: about ``batch x (steps / record_every x 180 +
        steps x 24)`` bytes, the recorded rows and the gusts).
    timings : dict, optional
        Seconds spent per stage (``table``, ``inputs``, ``simulate``, ``judge``) are added to it.

    Returns
    -------
    numpy.ndarray, shape (n, len(METRICS))
    """
    from flatpilot.sim.guards import pack_world

    clock = _Clock(timings)
    idx = np.asarray(indices, dtype=np.int64).ravel()
    with clock("table"):
        table = run_table(plan.spec, idx)
        world = pack_world(plan.report.world)
        floor = float(plan.report.world.bounds.lower[2])
    out = np.empty((idx.size, len(METRICS)))
    for start in range(0, idx.size, batch):
        rows = slice(start, min(start + batch, idx.size))
        with clock("inputs"):
            inputs = _flight_inputs(plan, table, rows)
        with clock("simulate"):
            result = _fly(plan, inputs, plan.record_every)
        with clock("judge"):
            mission = plan.scenario.mission        # descent_start is inf without a landing: no touchdown
            out[rows] = judge_batch(result, world, floor, plan.descent_start, plan.target, plan.radius,
                                    mission.landing_tolerance, mission.touchdown_speed)
    return out


class _Clock:
    """Context managers adding the seconds of each stage to a dict (nothing without one)."""

    def __init__(self, timings):
        self.timings = timings

    def __call__(self, stage):
        return _Stage(self.timings, stage)


class _Stage:
    def __init__(self, timings, stage):
        self.timings, self.stage = timings, stage

    def __enter__(self):
        self.start = time.perf_counter()

    def __exit__(self, *exc):
        if self.timings is not None:
            self.timings[self.stage] = self.timings.get(self.stage, 0.0) + time.perf_counter() - self.start
        return False


@dataclass(frozen=True, eq=False)
class CampaignRuns:
    """Every run's metrics and parameters.

    Attributes
    ----------
    spec : CampaignSpec
    metrics : numpy.ndarray, shape (runs, len(METRICS))
    parameters : dict of str to numpy.ndarray
        :func:`~flatpilot.campaigns.spec.run_table` of all runs.
    """

    spec: CampaignSpec
    metrics: np.ndarray
    parameters: dict

    def column(self, name: str) -> np.ndarray:
        """One metric over the runs, shape (runs,)."""
        return self.metrics[:, METRICS.index(name)]


def run_campaign(spec: CampaignSpec, *, executor="local", chunk: int = 2048, batch: int = 512, checkpoint=None,
                 progress: bool = False, plan: CampaignPlan | None = None) -> CampaignRuns:
    """Plan once and fly every run of ``spec``.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.
    executor : str or Executor, optional
        As :func:`flatpilot.tuning.executors.open_executor` (``"local"``, ``"process"``, ``"dask"``,
        ``"dask://HOST:PORT"``, an executor or a Dask client).
    chunk : int, optional
        Runs per submitted task (and per checkpoint).
    batch : int, optional
        Vehicles per batched simulation inside a task.
    checkpoint : path-like, optional
        A JSON file updated after every chunk; when it exists and describes this campaign the
        chunks it holds are not flown again.
    progress : bool, optional
        A progress bar over the chunks (on a terminal).
    plan : CampaignPlan, optional
        A plan already made for ``spec``.

    Returns
    -------
    CampaignRuns
    """
    from tqdm import tqdm

    from flatpilot.tuning.executors import open_executor

    if not isinstance(chunk, int) or chunk < 1 or not isinstance(batch, int) or batch < 1:
        raise InvalidInput(f"chunk, batch: expected positive integers, got {chunk!r}, {batch!r}")
    plan = prepare_campaign(spec) if plan is None else plan
    starts = list(range(0, spec.runs, chunk))
    done = _load_checkpoint(checkpoint, spec, chunk)
    metrics = np.full((spec.runs, len(METRICS)), np.nan)
    for s, values in done.items():
        metrics[s:s + len(values)] = values
    todo = [s for s in starts if s not in done]
    with open_executor(executor) as pool, tqdm(total=len(starts), initial=len(starts) - len(todo),
                                               disable=None if progress else True, unit="chunk") as bar:
        futures = {s: pool.submit(fly_runs, plan, np.arange(s, min(s + chunk, spec.runs)), batch=batch) for s in todo}
        for s in todo:
            values = futures[s].result()
            metrics[s:s + len(values)] = values
            done[s] = values
            _save_checkpoint(checkpoint, spec, chunk, done)
            bar.update(1)
    return CampaignRuns(spec, metrics, run_table(spec, np.arange(spec.runs)))


def replay_run(plan: CampaignPlan, index: int):
    """The full flight of run ``index`` (a :class:`~flatpilot.sim.SimulationResult` of one vehicle).

    Parameters
    ----------
    plan : CampaignPlan
        The campaign's plan.
    index : int
        The run.
    """
    table = run_table(plan.spec, [int(index)])
    return _fly(plan, _flight_inputs(plan, table, slice(0, 1)), 1).vehicle(0)


def _checkpoint_key(spec, chunk):
    return {"campaign": spec.to_dict(), "chunk": chunk}


def _load_checkpoint(path, spec, chunk) -> dict:
    if path is None or not Path(path).exists():
        return {}
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InvalidInput(f"{path}: not a campaign checkpoint ({exc})") from None
    if data.get("key") != _checkpoint_key(spec, chunk):
        raise InvalidInput(f"{path}: a checkpoint of another campaign (or another chunk size)")
    return {int(s): np.array(v, dtype=float) for s, v in data["chunks"].items()}


def _save_checkpoint(path, spec, chunk, done) -> None:
    if path is None:
        return
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps({"key": _checkpoint_key(spec, chunk),
                               "chunks": {str(s): v.tolist() for s, v in sorted(done.items())}}))
    os.replace(tmp, path)
