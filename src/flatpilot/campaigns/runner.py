"""Running a campaign: plan once, fly every run in batches, keep per-run metrics.

The scenario is planned once (the randomization touches the vehicle, the wind, the sensors, the
gains and the initial state, never the plan). Runs are flown in chunks of ``chunk`` runs, each
chunk one batched closed-loop simulation in sub-batches of ``batch`` vehicles (bounded memory:
metrics are reduced per run, the histories dropped). A run's flight is a pure function of the
campaign and its index, so the metrics are the same bits on every executor
(:mod:`flatpilot.tuning.executors`) and in any chunking. Chunks are checkpointed as they finish;
a resumed campaign flies only the chunks not yet done.

Per-run metrics (:data:`METRICS`): the simulator's exit status, whether the mission succeeded
(complete, no collision, within the landing tolerance of the target), tracking RMSE (m), goal
error (m), minimum clearance of the body centre (m, a lower bound near polytope edges:
:mod:`flatpilot.campaigns.clearance`), peak rotor thrust (N) and the time the flight ended (s).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatpilot.campaigns.clearance import clearance, pack_world
from flatpilot.campaigns.spec import CampaignSpec, run_table
from flatpilot.errors import FlatpilotError, InvalidInput

__all__ = ["METRICS", "CampaignPlan", "PlanningFailed", "prepare_campaign", "fly_runs", "run_campaign",
           "CampaignRuns", "replay_run"]

#: Columns of the per-run metrics array.
METRICS = ("status", "success", "rmse", "goal_error", "min_clearance", "peak_thrust", "end_time")


class PlanningFailed(FlatpilotError):
    """The campaign's scenario could not be planned (no path, repair or feasibility failed)."""


@dataclass(frozen=True, eq=False)
class CampaignPlan:
    """What every run shares: the scenario, its plan and the packed world (picklable).

    Attributes
    ----------
    spec : CampaignSpec
    scenario : Scenario
    trajectory : Trajectory
        The planned reference.
    params : QuadrotorParams
        The nominal vehicle (the controller's model).
    radius : float
        Vehicle radius (m).
    target : numpy.ndarray, shape (3,)
        Where the flight must end (m).
    descent_start : float
        Time (s) after which the landing descent is judged against the floor lowered (inf without landing).
    world, landing_world : tuple
        :func:`~flatpilot.campaigns.clearance.pack_world` of the world and of the landing world.
    report : FlightReport
        The planning report (world, waypoints, trajectory) the replays' viewers draw.
    """

    spec: CampaignSpec
    scenario: object
    trajectory: object
    params: object
    radius: float
    target: np.ndarray
    descent_start: float
    world: tuple
    landing_world: tuple
    report: object


def prepare_campaign(spec: CampaignSpec) -> CampaignPlan:
    """Load and plan the campaign's scenario once.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.

    Raises
    ------
    InvalidInput
        A scenario that cannot be flown as written.
    PlanningFailed
        When planning fails (the mission status and its reason in the message).
    """
    from flatpilot.scenario.builtin import resolve_scenario
    from flatpilot.scenario.pipeline import _landing_world, build_vehicle, plan

    scenario = resolve_scenario(spec.scenario)
    if scenario.robot != "quadrotor":
        raise InvalidInput(f"{spec.source}: campaigns fly quadrotor scenarios; {spec.scenario} is a {scenario.robot}")
    report = plan(scenario)
    if report.trajectory is None:
        raise PlanningFailed(f"{spec.scenario}: planning failed ({report.status.name.lower()}): {report.message}")
    params, radius = build_vehicle(scenario.vehicle)
    return CampaignPlan(spec, scenario, report.trajectory, params, float(radius), np.asarray(report.target, float),
                        report.descent_start, pack_world(report.world), pack_world(_landing_world(report.world, radius)), report)


class _RunDisturbances:
    """Per-run disturbances stacked for one batch (the ``sample(t, n)`` of :class:`~flatpilot.sim.Disturbances`)."""

    def __init__(self, per_run):
        self.per_run = per_run

    def sample(self, times, n_vehicles: int) -> dict:
        parts = [d.sample(times, 1) for d in self.per_run]
        out = {}
        for key in ("wind", "force", "torque", "noise"):
            length = max(p[key].shape[1] for p in parts)
            out[key] = np.ascontiguousarray(np.concatenate([np.broadcast_to(p[key], (1, length) + p[key].shape[2:])
                                                            for p in parts]))
        return out


def _batch_inputs(plan: CampaignPlan, table: dict, rows: slice):
    from flatpilot.scenario.pipeline import build_controller
    from flatpilot.sim import Disturbances
    from flatpilot.vehicles import Quadrotor

    s = plan.scenario
    nominal = build_controller(s.controller, plan.params)
    d = s.disturbances
    drag = None if d.drag is None else np.array(d.drag)
    vehicles, controllers, disturbances, starts = [], [], [], []
    traj = plan.trajectory
    yaw0 = float(traj.flat_outputs(np.zeros(1))[0, 15])
    for i in range(rows.start, rows.stop):
        plant = plan.params.replace(mass=plan.params.mass * table["mass_scale"][i],
                                    inertia=plan.params.inertia * table["inertia_scale"][i])
        if drag is not None:
            plant = plant.replace(drag_coefficients=drag)
        vehicle = Quadrotor(plant, motor_dynamics=s.vehicle.motor_dynamics)
        vehicles.append(vehicle)
        controllers.append(nominal.with_gains_vector(nominal.gains_vector() * table["gain_scale"][i]))
        heading = table["wind_heading"][i]
        wind = np.array(d.wind) + table["wind_speed"][i] * np.array([np.cos(heading), np.sin(heading), 0.0])
        noise = {k: max(getattr(d, k), table[k][i]) for k in ("position_noise", "velocity_noise", "attitude_noise",
                                                             "rate_noise")}
        disturbances.append(Disturbances(wind=wind, gust_std=max(d.gust_std, table["gust_std"][i]),
                                         gust_time_constant=d.gust_time_constant, seed=int(table["disturbance_seed"][i]),
                                         **noise))
        start = np.array(s.mission.start) + table["start_offset"][i] * table["start_direction"][i]
        starts.append(vehicle.hover_state(start, yaw=yaw0))
    return vehicles, controllers, _RunDisturbances(disturbances), np.array(starts)


def fly_runs(plan: CampaignPlan, indices, *, batch: int = 64) -> np.ndarray:
    """Fly the runs ``indices`` and reduce each to its metrics.

    Parameters
    ----------
    plan : CampaignPlan
        From :func:`prepare_campaign`.
    indices : array_like of int, shape (n,)
        Run indices.
    batch : int, optional
        Vehicles per batched simulation (memory: about ``batch x steps x 200`` bytes).

    Returns
    -------
    numpy.ndarray, shape (n, len(METRICS))
    """
    idx = np.asarray(indices, dtype=np.int64).ravel()
    table = run_table(plan.spec, idx)
    out = np.empty((idx.size, len(METRICS)))
    for start in range(0, idx.size, batch):
        rows = slice(start, min(start + batch, idx.size))
        out[rows] = _judge(plan, _simulate(plan, table, rows))
    return out


def _simulate(plan, table, rows):
    from flatpilot.sim import simulate

    vehicles, controllers, disturbances, x0 = _batch_inputs(plan, table, rows)
    sim = plan.scenario.simulation
    return simulate(vehicles, controllers, plan.trajectory, duration=plan.trajectory.duration + sim.settle_time,
                    dt=sim.dt, initial_state=x0, disturbances=disturbances)


def _judge(plan: CampaignPlan, result) -> np.ndarray:
    from flatpilot.sim import ExitStatus

    t = result.time
    pos = result.states_batch[:, :, 0:3]                     # (K, n, 3)
    ref = result.refs[result.ref_index][:, :, 0:3]           # (n, K, 3)
    n = pos.shape[1]
    out = np.empty((n, len(METRICS)))
    for v in range(n):
        flown = t <= result.end_time[v] + 1e-12
        p = pos[flown, v]
        err = np.linalg.norm(p - ref[v, flown], axis=1)
        before = t[flown] < plan.descent_start
        gap = np.empty(p.shape[0])
        gap[before] = clearance(plan.world, p[before])
        gap[~before] = clearance(plan.landing_world, p[~before])
        status = int(result.status_codes[v])
        goal_error = float(np.linalg.norm(p[-1] - plan.target))
        ok = (status == int(ExitStatus.COMPLETE) and gap.min() >= plan.radius
              and goal_error <= plan.scenario.mission.landing_tolerance)
        out[v] = (status, float(ok), float(np.sqrt(np.mean(err**2))), goal_error, float(gap.min()),
                  float(result.thrusts_batch[flown, v].max()), float(result.end_time[v]))
    return out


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


def run_campaign(spec: CampaignSpec, *, executor="local", chunk: int = 512, batch: int = 64, checkpoint=None,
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
    return _simulate(plan, table, slice(0, 1)).vehicle(0)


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
