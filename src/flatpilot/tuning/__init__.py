"""Gain tuning by particle swarm optimization over batched simulations (seed 001).

- :mod:`~flatpilot.tuning.pso`: ask/tell global-best particle swarm with serializable state;
- :mod:`~flatpilot.tuning.flights`: tuning flights (random flights, attitude steps, held-out sets);
- :mod:`~flatpilot.tuning.costs`: finite costs (position RMSE, attitude step, saturation, crashes);
- :mod:`~flatpilot.tuning.space`: the log-gain search space and its bounds;
- :mod:`~flatpilot.tuning.evaluate`: the swarm times the scenarios as one batched simulation;
- :mod:`~flatpilot.tuning.executors`: in-process, process pool and ``dask.distributed`` executors;
- :mod:`~flatpilot.tuning.gains`: the gains TOML file and its loader;
- :mod:`~flatpilot.tuning.tune`: :func:`tune` and :func:`resume` with checkpoints and validation.

The particle swarm is written here rather than taken from pyswarms, pymoo or nevergrad; the
reasons are in :mod:`flatpilot.tuning.pso`.
"""

from flatpilot.tuning.costs import CostModel
from flatpilot.tuning.evaluate import SwarmEvaluator
from flatpilot.tuning.executors import InProcessExecutor, open_executor
from flatpilot.tuning.gains import CONTROLLERS, load_gains, save_gains
from flatpilot.tuning.pso import ParticleSwarm
from flatpilot.tuning.flights import TuningFlight, attitude_step, held_out_set, scenario_set, tracking_set
from flatpilot.tuning.space import GainSpace
from flatpilot.tuning.tune import TuningProblem, TuningResult, ValidationReport, load_checkpoint, resume, tune

__all__ = [
    "CONTROLLERS",
    "CostModel",
    "GainSpace",
    "InProcessExecutor",
    "ParticleSwarm",
    "TuningFlight",
    "SwarmEvaluator",
    "TuningProblem",
    "TuningResult",
    "ValidationReport",
    "attitude_step",
    "held_out_set",
    "load_checkpoint",
    "load_gains",
    "open_executor",
    "resume",
    "save_gains",
    "scenario_set",
    "tracking_set",
    "tune",
]
