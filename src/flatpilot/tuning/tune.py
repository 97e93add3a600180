"""Tune a controller's gains by particle swarm over batched simulations, with checkpoints.

:func:`tune` validates a :class:`TuningProblem` (controller, vehicle, scenario set, swarm, bounds,
cost weights), opens the executor, and runs the swarm (:mod:`flatpilot.tuning.pso`) in the
log-gain space of :mod:`flatpilot.tuning.space`. Particle 0 starts on the default gains, so the
tuned gains never cost more than the defaults on the tuning set. Tuning flies a derated plant
(``thrust_margin`` of each rotor's maximum withheld) so the gains keep headroom. Each iteration
evaluates the whole swarm times the scenario set (:mod:`flatpilot.tuning.evaluate`), then writes the
checkpoint (when asked): the problem, the swarm with its random generator, and the convergence
data, as JSON. :func:`resume` continues from a checkpoint and ends with exactly the result of an
uninterrupted run. The tuned and default gains are finally flown on held-out flights
(:func:`flatpilot.tuning.flights.held_out_set`) and compared by position RMSE.

Examples
--------
>>> from flatpilot.tuning import tune
>>> result = tune(controller="pd", particles=4, iterations=2, scenario_count=1, flight_time=1.0,
...               dt=0.01, record_every=1, validation_count=1)
>>> len(result.history), bool(result.best_cost <= result.default_cost)
(2, True)
"""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flatpilot.control import QuadController
from flatpilot.errors import FileFormatError, InvalidInput, check_positive
from flatpilot.tuning.costs import CostModel, tracking_rmse
from flatpilot.tuning.evaluate import SwarmEvaluator
from flatpilot.tuning.executors import check_executor_spec, map_chunks, open_executor
from flatpilot.tuning.gains import controller_class, save_gains
from flatpilot.tuning.pso import ParticleSwarm
from flatpilot.tuning.flights import held_out_set, scenario_set
from flatpilot.tuning.space import GainSpace
from flatpilot.vehicles.params import load_params, preset, preset_names
from flatpilot.vehicles.quadrotor import Quadrotor

__all__ = ["TuningProblem", "TuningResult", "ValidationReport", "CHECKPOINT_FORMAT", "tune", "resume",
           "load_checkpoint"]

#: Format tag of a tuning checkpoint.
CHECKPOINT_FORMAT = "flatpilot-tune-checkpoint-1"


@dataclass(frozen=True)
class TuningProblem:
    """Everything that determines a tuning result (the executor does not).

    Parameters
    ----------
    controller : {"pd", "so3", "se3"}
        :class:`~flatpilot.control.HoverPD`, :class:`~flatpilot.control.SO3Controller`,
        :class:`~flatpilot.control.SE3Controller`.
    vehicle : str
        A preset name (:func:`flatpilot.vehicles.preset_names`) or a parameter TOML file; plant and
        controller model alike.
    scenario : str
        A set of :func:`flatpilot.tuning.flights.scenario_set` or a trajectory JSON file.
    scenario_count : int
        Random flights in the set.
    flight_time : float
        Duration of each random flight (s).
    dt : float
        Control and integration step (s).
    record_every : int
        Score every ``record_every``-th step.
    particles, iterations : int
        Swarm size and number of iterations.
    seed : int
        Seeds the scenario draws and the swarm.
    gains : tuple of str, optional
        Gains to tune (default: all of the controller's).
    bounds : dict, optional
        ``{gain: (low, high)}`` in gain units (see :meth:`GainSpace.around`).
    spread : float
        Default bounds ``[g / spread, g * spread]`` around each default gain ``g``.
    tie_xy : bool
        One decision variable for the x and y components of per-axis gains.
    inertia : float or (float, float)
        Constant or linearly decreasing inertia weight.
    cognitive, social, velocity_clamp : float
        Swarm coefficients (:class:`~flatpilot.tuning.pso.ParticleSwarm`).
    validation_count : int
        Held-out flights for the before/after comparison (flown on the true vehicle).
    thrust_margin : float
        Fraction of each rotor's maximum thrust withheld from the plant during tuning, in
        ``[0, 1)``: the gains must fly the tuning set with that much headroom left, so a harder
        held-out flight does not find them already at the rotor limit (where the collective
        thrust, served first, starves the attitude and the vehicle is lost).
    attitude_weight, saturation_weight, crash_cost, lost_distance : float
        Cost weights (:class:`~flatpilot.tuning.costs.CostModel`).
    """

    controller: str = "pd"
    vehicle: str = "crazyflie"
    scenario: str = "mixed"
    scenario_count: int = 4
    flight_time: float = 10.0
    dt: float = 0.002
    record_every: int = 5
    particles: int = 32
    iterations: int = 50
    seed: int = 0
    gains: tuple | None = None
    bounds: dict | None = None
    spread: float = 4.0
    tie_xy: bool = True
    inertia: float | tuple = 0.7298
    cognitive: float = 1.49618
    social: float = 1.49618
    velocity_clamp: float = 0.5
    validation_count: int = 4
    thrust_margin: float = 0.1
    attitude_weight: float = 0.5
    saturation_weight: float = 0.2
    crash_cost: float = 100.0
    lost_distance: float = 2.0

    def __post_init__(self):
        for name in ("particles", "iterations", "scenario_count", "validation_count", "record_every"):
            _check_int(name, getattr(self, name), least=1)
        _check_int("seed", self.seed, least=0)
        check_positive("flight_time", self.flight_time)
        check_positive("dt", self.dt)
        if not 0.0 <= self.thrust_margin < 1.0:
            raise InvalidInput(f"thrust_margin: expected a fraction in [0, 1), got {self.thrust_margin!r}")
        if self.gains is not None:
            object.__setattr__(self, "gains", tuple(self.gains))
        if isinstance(self.inertia, list):
            object.__setattr__(self, "inertia", tuple(self.inertia))
        if self.bounds is not None:
            object.__setattr__(self, "bounds", _normalized_bounds(self.bounds))

    def template(self) -> QuadController:
        """The controller with default gains for the vehicle model."""
        return controller_class(self.controller)(self.model())

    def model(self):
        """The vehicle's :class:`~flatpilot.vehicles.QuadrotorParams`."""
        if self.vehicle in preset_names():
            return preset(self.vehicle)
        if Path(self.vehicle).suffix == ".toml" and Path(self.vehicle).is_file():
            return load_params(self.vehicle)
        raise InvalidInput(f"vehicle: expected a preset ({', '.join(preset_names())}) or a parameter .toml file, "
                           f"got {self.vehicle!r}")

    def space(self) -> GainSpace:
        """The search space around the default gains."""
        return GainSpace.around(self.template(), self.gains, self.bounds, self.spread, self.tie_xy)

    def evaluator(self, scenarios=None) -> SwarmEvaluator:
        """The swarm evaluator on the tuning set with the derated plant, or on ``scenarios`` with the true one."""
        model = self.model()
        if scenarios is None:
            scenarios = scenario_set(self.scenario, self.scenario_count, self.seed, self.flight_time)
            model = dataclasses.replace(model, rotor_thrust_max=model.rotor_thrust_max * (1.0 - self.thrust_margin))
        return SwarmEvaluator(self.template(), scenarios, vehicle=Quadrotor(model), dt=self.dt,
                              record_every=self.record_every, costs=self.cost_model())

    def cost_model(self) -> CostModel:
        """The cost weights."""
        return CostModel(self.attitude_weight, self.saturation_weight, self.crash_cost, self.lost_distance)

    def swarm(self, space: GainSpace) -> ParticleSwarm:
        """A fresh swarm over ``space``, particle 0 on the default gains."""
        lower, upper = space.search_bounds()
        start = space.to_position(space.template.gains_vector())[None, :]
        return ParticleSwarm(lower, upper, self.particles, inertia=self.inertia, cognitive=self.cognitive,
                             social=self.social, velocity_clamp=self.velocity_clamp, iterations=self.iterations,
                             initial=start, seed=self.seed)

    def to_dict(self) -> dict:
        """JSON-compatible settings (bounds as lists)."""
        out = dataclasses.asdict(self)
        out["gains"] = None if self.gains is None else list(self.gains)
        out["inertia"] = list(self.inertia) if isinstance(self.inertia, tuple) else self.inertia
        if self.bounds is not None:
            out["bounds"] = {k: [list(v) if isinstance(v, tuple) else v for v in lh] for k, lh in self.bounds.items()}
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "TuningProblem":
        """Inverse of :meth:`to_dict`; :class:`InvalidInput` naming an unknown setting."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidInput(f"tuning problem: unknown setting {unknown[0]!r}")
        return cls(**data)


@dataclass(frozen=True, eq=False)
class ValidationReport:
    """Default against tuned gains on held-out flights.

    Attributes
    ----------
    names : tuple of str, length V
    default_rmse, tuned_rmse : numpy.ndarray, shape (V,)
        Position RMSE (m) of each flight.
    default_status, tuned_status : numpy.ndarray of int, shape (V,)
        :class:`~flatpilot.sim.ExitStatus` codes.
    result : SimulationResult
        ``2 V`` vehicles: the default flights, then the tuned ones.
    """

    names: tuple
    default_rmse: np.ndarray
    tuned_rmse: np.ndarray
    default_status: np.ndarray
    tuned_status: np.ndarray
    result: object = field(repr=False)

    @property
    def improvement(self) -> float:
        """Relative reduction of the mean RMSE, ``1 - mean(tuned) / mean(default)``."""
        return float(1.0 - self.tuned_rmse.mean() / self.default_rmse.mean())


@dataclass(frozen=True, eq=False)
class TuningResult:
    """What :func:`tune` found.

    Attributes
    ----------
    problem : TuningProblem
    controller, default : QuadController
        Tuned and default controllers.
    best_cost, default_cost : float
        Tuning-set cost of each on the derated plant (m-equivalent, :mod:`flatpilot.tuning.costs`).
    history, median_costs : numpy.ndarray, shape (K,)
        Best-so-far and swarm-median cost after each iteration.
    best_position : numpy.ndarray, shape (D,)
        The swarm's best in search coordinates (``ln`` of the tuned gains).
    validation : ValidationReport
    """

    problem: TuningProblem
    controller: QuadController
    default: QuadController
    best_cost: float
    default_cost: float
    history: np.ndarray
    median_costs: np.ndarray
    best_position: np.ndarray
    validation: ValidationReport

    def write(self, out_dir) -> dict:
        """Write ``gains.toml`` and ``convergence.csv`` (iteration, best and median cost) to ``out_dir``.

        Returns
        -------
        dict
            ``{"gains": Path, "convergence": Path}``.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        provenance = {"cost": self.best_cost, "default_cost": self.default_cost,
                      "held_out_improvement": self.validation.improvement, "particles": self.problem.particles,
                      "iterations": self.problem.iterations, "seed": self.problem.seed,
                      "scenario": self.problem.scenario}
        gains = save_gains(out / "gains.toml", self.controller, vehicle=self.problem.vehicle, tuning=provenance)
        convergence = out / "convergence.csv"
        with open(convergence, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["iteration", "best_cost", "median_cost"])
            for k, (best, median) in enumerate(zip(self.history, self.median_costs), start=1):
                writer.writerow([k, repr(float(best)), repr(float(median))])
        return {"gains": gains, "convergence": convergence}


def tune(problem: TuningProblem | None = None, *, executor="local", workers: int | None = None,
         checkpoint=None, progress: Callable[[int, float], None] | None = None, **settings) -> TuningResult:
    """Tune gains by particle swarm; see the module docstring.

    Parameters
    ----------
    problem : TuningProblem, optional
        Or its fields as keyword ``settings`` (not both).
    executor : str, Executor or distributed.Client
        Where the swarm is evaluated (:func:`flatpilot.tuning.executors.open_executor`).
    workers : int, optional
        Workers of a process pool or a local Dask cluster.
    checkpoint : str or Path, optional
        JSON file rewritten after every iteration (continue with :func:`resume`).
    progress : callable, optional
        ``progress(iterations_done, best_cost)`` after every iteration.
    **settings
        Fields of :class:`TuningProblem`, when ``problem`` is not given.

    Returns
    -------
    TuningResult

    Raises
    ------
    InvalidInput
        For any bad setting, gain name, bound, executor or unreachable scheduler, before any
        simulation.
    """
    if problem is not None and settings:
        raise InvalidInput(f"tune: pass a TuningProblem or settings, not both (got {sorted(settings)[0]!r})")
    if problem is None:
        problem = _problem_from(settings)
    space = problem.space()
    return _run(problem, space, problem.swarm(space), {"median_costs": [], "default_cost": None},
                executor, workers, checkpoint, progress)


def resume(checkpoint, *, executor="local", workers: int | None = None,
           progress: Callable[[int, float], None] | None = None) -> TuningResult:
    """Continue the run saved in ``checkpoint`` (and keep checkpointing there).

    Parameters
    ----------
    checkpoint : str or Path
        The checkpoint JSON file (rewritten as the run goes on).
    executor : str, Executor or distributed.Client, optional
        As :func:`tune`.
    workers : int, optional
        As :func:`tune`.
    progress : callable, optional
        As :func:`tune`.

    Raises
    ------
    FileFormatError
        When the checkpoint is missing, corrupt or inconsistent (naming the cause).
    """
    problem, swarm, record = load_checkpoint(checkpoint)
    return _run(problem, problem.space(), swarm, record, executor, workers, checkpoint, progress)


def load_checkpoint(path) -> tuple[TuningProblem, ParticleSwarm, dict]:
    """Read a checkpoint: the problem, the swarm and the convergence record.

    Parameters
    ----------
    path : str or Path
        The checkpoint JSON file.

    Raises
    ------
    FileFormatError
        When the file is unreadable, not JSON, of another format, or its swarm does not match
        its problem.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as exc:
        raise FileFormatError(path, f"cannot read checkpoint ({exc.strerror or exc})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(path, f"corrupt checkpoint, not JSON ({exc})", line=getattr(exc, "lineno", None)) \
            from None
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise FileFormatError(path, f"not a tuning checkpoint (expected format {CHECKPOINT_FORMAT!r})")
    try:
        problem = TuningProblem.from_dict(data["problem"])
        swarm = ParticleSwarm.from_state(data["swarm"])
        record = {"median_costs": [float(c) for c in data["median_costs"]], "default_cost": data["default_cost"]}
        _check_consistent(problem, swarm, record)
    except (KeyError, TypeError, ValueError) as exc:
        raise FileFormatError(path, f"corrupt checkpoint ({exc})") from None
    return problem, swarm, record


def _problem_from(settings):
    try:
        return TuningProblem(**settings)
    except TypeError:
        known = {f.name for f in dataclasses.fields(TuningProblem)}
        unknown = sorted(set(settings) - known)
        raise InvalidInput(f"tune: unknown setting {unknown[0]!r}") from None


def _check_consistent(problem, swarm, record):
    lower, upper = problem.space().search_bounds()
    if swarm.particles != problem.particles or swarm.dimensions != lower.size:
        raise InvalidInput("swarm size or dimensions differ from the problem's")
    if not (np.array_equal(swarm.lower, lower) and np.array_equal(swarm.upper, upper)):
        raise InvalidInput("swarm bounds differ from the problem's")
    if swarm.iteration > problem.iterations or len(record["median_costs"]) != swarm.iteration:
        raise InvalidInput("iteration count inconsistent with the problem or the convergence record")


def _run(problem, space, swarm, record, executor, workers, checkpoint, progress):
    evaluator = problem.evaluator()
    spec = check_executor_spec(executor)
    with open_executor(spec, workers) as pool:
        while swarm.iteration < problem.iterations:
            costs = map_chunks(pool, evaluator, space.to_gains(swarm.ask()))
            if record["default_cost"] is None:
                record["default_cost"] = float(costs[0])
            record["median_costs"].append(float(np.median(costs)))
            swarm.tell(costs)
            if checkpoint is not None:
                _write_checkpoint(checkpoint, problem, swarm, record)
            if progress is not None:
                progress(swarm.iteration, swarm.best_cost)
    tuned = space.controller(space.to_gains(swarm.best_position[None, :])[0])
    return TuningResult(problem, tuned, space.template, swarm.best_cost, record["default_cost"],
                        np.array(swarm.history), np.array(record["median_costs"]), swarm.best_position,
                        _validate(problem, space.template, tuned))


def _validate(problem, default, tuned):
    flights = held_out_set(problem.validation_count, problem.seed, problem.flight_time)
    evaluator = problem.evaluator(flights)
    result = evaluator.simulate(np.stack([default.gains_vector(), tuned.gains_vector()]))
    rmse = tracking_rmse(result, np.tile([f.duration for f in flights], 2))
    V = len(flights)
    return ValidationReport(tuple(f.name for f in flights), rmse[:V], rmse[V:], result.status_codes[:V],
                            result.status_codes[V:], result)


def _write_checkpoint(path, problem, swarm, record):
    path = Path(path)
    data = {"format": CHECKPOINT_FORMAT, "problem": problem.to_dict(), "swarm": swarm.state_dict(),
            "median_costs": record["median_costs"], "default_cost": record["default_cost"]}
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data), encoding="utf-8")
    tmp.replace(path)


def _normalized_bounds(bounds):
    """``{gain: (low, high)}`` with floats, or tuples of floats for per-component bounds."""
    if not isinstance(bounds, dict):
        raise InvalidInput(f"bounds: expected a dict {{gain: (low, high)}}, got {type(bounds).__name__}")
    out = {}
    for name, pair in bounds.items():
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise InvalidInput(f"bounds[{name!r}]: expected (low, high), got {pair!r}")
        out[name] = tuple(_number_or_numbers(f"bounds[{name!r}]", v) for v in pair)
    return out


def _number_or_numbers(name, value):
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        a = None
    if a is None or a.ndim > 1:
        raise InvalidInput(f"{name}: expected a number or a list of numbers, got {value!r}")
    return float(a) if a.ndim == 0 else tuple(a.tolist())


def _check_int(name, value, least):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise InvalidInput(f"{name}: expected an integer >= {least}, got {value!r}")
