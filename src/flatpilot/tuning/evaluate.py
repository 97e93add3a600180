"""Cost of a whole swarm: every particle times every scenario as one batched simulation.

``P`` gain vectors and ``S`` scenarios become ``N = P S`` vehicles, particle-major (vehicle
``j = p S + s`` flies scenario ``s`` with the gains of particle ``p``), flown by a single
:func:`flatpilot.sim.simulate` call for the longest scenario window, each vehicle starting on its
reference plus the scenario's offset (unless the scenario gives an initial state); each flight is scored over its
own window (:mod:`flatpilot.tuning.costs`). The step is checked against the template's
largest stable step once; a particle whose gains are unstable at that step is not refused: its
flight ends early (``DIVERGED``, ``CRASHED``, ``LOST_TRACK``) and is scored as such. Each scenario's reference is sampled once on the
simulation's time grid and reused by every particle and iteration (the same numbers the reference
itself gives). Vehicles of a batch never interact, so a chunk of
particles costs exactly what it costs inside the whole swarm: executors may split the swarm at
will and get the same bits.

Examples
--------
>>> import numpy as np
>>> from flatpilot.control import HoverPD
>>> from flatpilot.vehicles import preset
>>> from flatpilot.tuning.evaluate import SwarmEvaluator
>>> from flatpilot.tuning.flights import tracking_set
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
from flatpilot.errors import InvalidInput, check_positive
from flatpilot.sim import simulate
from flatpilot.sim.stability import check_step
from flatpilot.tuning.costs import CostModel, flight_costs, particle_costs
from flatpilot.trajectory.flatness import flat_state
from flatpilot.tuning.flights import TuningFlight
from flatpilot.vehicles.quadrotor import Quadrotor

__all__ = ["SwarmEvaluator", "SampledReference"]


class SampledReference:
    """A reference that remembers its flat outputs on the last time grid it was asked for.

    Parameters
    ----------
    reference : object
        ``duration`` (s) and ``flat_outputs(t (K,)) -> (K, 18)``.

    The memory is not pickled: a copy sent to another process samples again once.

    Examples
    --------
    >>> import numpy as np
    >>> from flatpilot.trajectory import Circle
    >>> ref = SampledReference(Circle([0, 0, 1], 1.0, 4.0))
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> ref.flat_outputs(t) is ref.flat_outputs(t.copy())
    True
    """

    def __init__(self, reference):
        self.reference = reference
        self._grid = self._values = None

    @property
    def duration(self) -> float:
        """The wrapped reference's duration (s)."""
        return self.reference.duration

    @property
    def derivatives(self) -> int:
        """Highest position derivative the wrapped reference provides (default 4)."""
        return getattr(self.reference, "derivatives", 4)

    def flat_outputs(self, t) -> np.ndarray:
        """Flat outputs at times ``t`` (K,) (s), shape (K, 18); computed once per distinct grid."""
        t = np.asarray(t, dtype=float)
        if self._grid is None or self._grid.shape != t.shape or not np.array_equal(self._grid, t):
            self._values = self.reference.flat_outputs(t)
            self._grid = t.copy()
        return self._values

    def __getstate__(self):
        return {"reference": self.reference}

    def __setstate__(self, state):
        self.__init__(state["reference"])


@dataclass(frozen=True, eq=False)
class SwarmEvaluator:
    """Picklable ``gains (P, G) -> costs (P,)`` over a scenario set.

    Parameters
    ----------
    template : QuadController
        Controller class and model; each particle replaces its gains.
    scenarios : sequence of TuningFlight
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
        if not scenarios or not all(isinstance(s, TuningFlight) for s in scenarios):
            raise InvalidInput("scenarios: expected a non-empty sequence of TuningFlight")
        for s in scenarios:
            if hasattr(self.template, "check_reference"):
                self.template.check_reference(s.reference)
        object.__setattr__(self, "scenarios", scenarios)
        object.__setattr__(self, "_sampled", tuple(SampledReference(s.reference) for s in scenarios))
        object.__setattr__(self, "vehicle", self.vehicle or Quadrotor(self.template.model))
        object.__setattr__(self, "dt", check_positive("dt", self.dt))
        check_step([self.vehicle], [self.template], self.dt)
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
        g = self.template.check_gain_rows(gains)
        references = list(self._sampled) * g.shape[0]
        hover = [s.initial_state if s.initial_state is not None else self._start(s) for s in self.scenarios]
        return simulate(self.vehicle, self.template, references, duration=self.flight_time, dt=self.dt,
                        initial_state=np.tile(np.stack(hover), (g.shape[0], 1)), record_every=self.record_every,
                        check_step=False, gain_rows=np.repeat(g, len(self.scenarios), axis=0))

    def flight_costs(self, gains) -> np.ndarray:
        """Cost of each particle on each scenario, shape (P, S) (see :mod:`flatpilot.tuning.costs`)."""
        return flight_costs(self.simulate(gains), self.scenarios, self.costs)

    def __call__(self, gains) -> np.ndarray:
        """Weighted mean cost of each particle over the scenarios, shape (P,)."""
        return particle_costs(self.flight_costs(gains), self.scenarios)

    def _start(self, scenario):
        """On the reference at t = 0 (position, velocity, attitude, body rates), plus the scenario's offset."""
        start = flat_state(scenario.reference.flat_outputs(np.zeros(1)), self.template.model).states()[0]
        return start if scenario.start_offset is None else start + scenario.start_offset
