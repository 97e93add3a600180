"""Cost of a whole swarm: every particle times every scenario as one batched simulation.

``P`` gain vectors and ``S`` scenarios become ``N = P S`` vehicles, particle-major (vehicle
``j = p S + s`` flies scenario ``s`` with the gains of particle ``p``), flown by a single
:func:`flatpilot.sim.simulate` call for the longest scenario window; each flight is scored over its
own window (:mod:`flatpilot.tuning.costs`). Vehicles of a batch never interact, so a chunk of
particles costs exactly what it costs inside the whole swarm: executors may split the swarm at
will and get the same bits.

Examples
--------
>>> import numpy as np
>>> from flatpilot.control import HoverPD
>>> from flatpilot.vehicles import preset
>>> from flatpilot.tuning.evaluate import SwarmEvaluator
>>> from flatpilot.tuning.references import tracking_set
>>> ctrl = HoverPD(preset("crazyflie"))
>>> evaluator = SwarmEvaluator(ctrl, tracking_set(2, seed=0, flight_time=1.0), dt=0.01)
>>> costs = evaluator(np.stack([ctrl.gains_vector(), 2.0 * ctrl.gains_vector()]))
>>> costs.shape, bool(np.all(np.isfinite(costs)))
((2,), True)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flatpilot.control import QuadController
from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.sim import simulate
from flatpilot.tuning.costs import CostModel, flight_costs, particle_costs
from flatpilot.tuning.references import Scenario
from flatpilot.vehicles.quadrotor import Quadrotor

__all__ = ["SwarmEvaluator"]


@dataclass(frozen=True, eq=False)
class SwarmEvaluator:
    """Picklable ``gains (P, G) -> costs (P,)`` over a scenario set.

    Parameters
    ----------
    template : QuadController
        Controller class and model; each particle replaces its gains.
    scenarios : sequence of Scenario
    vehicle : Quadrotor, optional
        The simulated plant (default: a ``Quadrotor`` of ``template.model``).
    dt : float
        Integration and control step (s).
    record_every : int
        Score every ``record_every``-th step (the cost is a sample mean over the recorded rows).
    costs : CostModel
    """

    template: QuadController
    scenarios: tuple
    vehicle: Quadrotor | None = None
    dt: float = 0.002
    record_every: int = 1
    costs: CostModel = field(default_factory=CostModel)

    def __post_init__(self):
        if not isinstance(self.template, QuadController):
            raise InvalidInput(f"controller: expected a QuadController, got {type(self.template).__name__}")
        scenarios = tuple(self.scenarios)
        if not scenarios or not all(isinstance(s, Scenario) for s in scenarios):
            raise InvalidInput("scenarios: expected a non-empty sequence of Scenario")
        for s in scenarios:
            if hasattr(self.template, "check_reference"):
                self.template.check_reference(s.reference)
        object.__setattr__(self, "scenarios", scenarios)
        object.__setattr__(self, "vehicle", self.vehicle or Quadrotor(self.template.model))
        object.__setattr__(self, "dt", check_positive("dt", self.dt))
        if not isinstance(self.record_every, (int, np.integer)) or self.record_every < 1:
            raise InvalidInput(f"record_every: expected a positive integer, got {self.record_every!r}")

    @property
    def flight_time(self) -> float:
        """Simulated time of the batch (s): the longest scenario window."""
        return max(s.duration for s in self.scenarios)

    def simulate(self, gains):
        """Fly every particle through every scenario in one batch.

        Parameters
        ----------
        gains : array_like, shape (P, G)
            Full gain vectors (the template's ``gains_vector`` layout).

        Returns
        -------
        SimulationResult
            ``P S`` vehicles, particle-major.
        """
        g = check_array("gains", gains, shape=(None, self.template.gains_vector().size))
        controllers = [self.template.with_gains_vector(row) for row in g for _ in self.scenarios]
        references = [s.reference for s in self.scenarios] * g.shape[0]
        hover = [s.initial_state if s.initial_state is not None else self._start(s) for s in self.scenarios]
        steps = int(round(self.flight_time / self.dt))
        stride = self.record_every if steps % self.record_every == 0 else 1
        return simulate(self.vehicle, controllers, references, duration=steps * self.dt, dt=self.dt,
                        initial_state=np.tile(np.stack(hover), (g.shape[0], 1)), record_every=stride)

    def flight_costs(self, gains) -> np.ndarray:
        """Cost of each particle on each scenario, shape (P, S) (see :mod:`flatpilot.tuning.costs`)."""
        return flight_costs(self.simulate(gains), self.scenarios, self.costs)

    def __call__(self, gains) -> np.ndarray:
        """Weighted mean cost of each particle over the scenarios, shape (P,)."""
        return particle_costs(self.flight_costs(gains), self.scenarios)

    def _start(self, scenario):
        row = scenario.reference.flat_outputs(np.zeros(1))[0]
        return self.vehicle.hover_state(row[0:3], row[15])
