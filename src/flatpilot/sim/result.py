"""Simulation results: one object with time, states, commands, references, statuses and metrics.

Shapes: ``time (K,)``; for a batch of N vehicles ``states (K, N, n)``, ``wrench (K, N, 4)``,
``psi (K, N)``, ``rotor_thrusts (K, N, 4)``, ``references (K, N, 18)``, ``status (N,)``. A result
of a single-vehicle simulation drops the vehicle axis: ``states (K, n)``, ``status`` one
:class:`ExitStatus`.
"""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.vehicles.layout import FLAT_POS, POS, VEL

__all__ = ["ExitStatus", "SimulationResult"]


class ExitStatus(enum.IntEnum):
    """How a vehicle's simulation ended (``COMPLETE`` only if it flew the whole duration).

    ``COLLIDED``: its body sphere touched an obstacle or left the bounds of the world given to
    :func:`~flatpilot.sim.simulate` (never produced without a world); ``DIVERGED``: its state
    left the finite range; ``NONFINITE_COMMAND``: the controller wrote a non-finite number;
    ``CRASHED``: it went below the ground plane; ``LOST_TRACK``: its distance to the reference
    exceeded the tracking limit (:mod:`flatpilot.sim.guards`).
    """

    COMPLETE = 0
    COLLIDED = 1
    DIVERGED = 2
    NONFINITE_COMMAND = 3
    CRASHED = 4
    LOST_TRACK = 5

    def __bool__(self):
        return self is ExitStatus.COMPLETE


@dataclass(eq=False)
class SimulationResult:
    """Histories of a (batch of) closed-loop simulation(s); see the module docstring for shapes.

    Attributes
    ----------
    time : numpy.ndarray, shape (K,)
        Recorded times (s).
    states_batch : numpy.ndarray, shape (K, N, n)
    control_batch : numpy.ndarray, shape (K, N, 5)
        Controller output ``[F, Mx, My, Mz, Psi]`` (wanted wrench, before allocation).
    thrusts_batch : numpy.ndarray, shape (K, N, 4)
        Rotor thrusts actually applied (N), after saturation.
    refs : numpy.ndarray, shape (R, K, 18)
        The distinct references on the recorded grid; ``ref_index`` (N,) says whose is whose.
    status_codes : numpy.ndarray of int, shape (N,)
    end_time : numpy.ndarray, shape (N,)
        Time (s) each vehicle stopped (the duration when complete).
    saturated_fraction : numpy.ndarray, shape (N,)
        Fraction of steps in which allocation had to give.
    dt : float
        The step (s).
    end_position, end_velocity : numpy.ndarray, shape (N, 3)
        Where each vehicle was and how fast it moved (m, m/s, world) at ``end_time``: the place
        and speed of a crash or collision.
    estimates_batch : numpy.ndarray, shape (K, N, m), optional
        The state each controller was given, recorded when an estimator other than the
        measured state ran.
    single : bool
        Whether the simulation was of one vehicle (drops the vehicle axis in the properties).
    """

    time: np.ndarray
    states_batch: np.ndarray
    control_batch: np.ndarray
    thrusts_batch: np.ndarray
    refs: np.ndarray
    ref_index: np.ndarray
    status_codes: np.ndarray
    end_time: np.ndarray
    saturated_fraction: np.ndarray
    dt: float
    end_position: np.ndarray | None = None
    end_velocity: np.ndarray | None = None
    estimates_batch: np.ndarray | None = None
    single: bool = False

    def __post_init__(self):
        last = self.states_batch[-1]
        if self.end_position is None:
            self.end_position = np.array(last[:, POS])
        if self.end_velocity is None:
            self.end_velocity = np.array(last[:, VEL])

    def _out(self, a):
        return a[:, 0] if self.single else a

    @property
    def n_vehicles(self) -> int:
        return self.states_batch.shape[1]

    @property
    def states(self) -> np.ndarray:
        """States, (K, n) or (K, N, n)."""
        return self._out(self.states_batch)

    @property
    def positions(self) -> np.ndarray:
        """Positions (m), (K, 3) or (K, N, 3)."""
        return self._out(self.states_batch[..., POS])

    @property
    def wrench(self) -> np.ndarray:
        """Commanded ``[F, Mx, My, Mz]`` (N, N m), (K, 4) or (K, N, 4)."""
        return self._out(self.control_batch[..., :4])

    @property
    def psi(self) -> np.ndarray:
        """Attitude error function ``Psi`` reported by the controller, (K,) or (K, N)."""
        return self._out(self.control_batch[..., 4])

    @property
    def rotor_thrusts(self) -> np.ndarray:
        """Applied rotor thrusts (N), (K, 4) or (K, N, 4)."""
        return self._out(self.thrusts_batch)

    @property
    def references(self) -> np.ndarray:
        """Flat reference of each vehicle on the recorded grid, (K, 18) or (K, N, 18)."""
        return self._out(np.swapaxes(self.refs[self.ref_index], 0, 1))

    @property
    def status(self):
        """:class:`ExitStatus` (single) or an array of them (batch)."""
        statuses = [ExitStatus(int(c)) for c in self.status_codes]
        return statuses[0] if self.single else np.array(statuses, dtype=object)

    @property
    def end_speed(self):
        """Speed (m/s) at ``end_time``: a float (single) or shape (N,)."""
        speed = np.linalg.norm(self.end_velocity, axis=-1)
        return float(speed[0]) if self.single else speed

    @property
    def estimates(self):
        """The state each controller was given, (K, m) or (K, N, m); None when not recorded."""
        return None if self.estimates_batch is None else self._out(self.estimates_batch)

    @property
    def position_error(self) -> np.ndarray:
        """``p - p_ref`` (m), (K, 3) or (K, N, 3)."""
        ref = np.swapaxes(self.refs[self.ref_index][:, :, FLAT_POS], 0, 1)
        return self._out(self.states_batch[..., POS] - ref)

    def metrics(self) -> dict:
        """Summary numbers per vehicle (floats for one vehicle, arrays of shape (N,) for a batch).

        ``position_rmse`` (m, seed 001's cost) and ``max_position_error`` over the time each vehicle
        flew, ``final_position_error`` (m), ``max_psi`` and ``mean_psi``, ``control_effort``
        (time integral of the summed squared rotor thrusts, N^2 s), ``saturated_fraction``,
        ``end_time`` (s).
        """
        from flatpilot.sim.metrics import flight_metrics

        return flight_metrics(self)

    def save(self, path) -> Path:
        """Write the result to an ``.npz`` file (written to a temporary name, then renamed)."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(
            tmp, time=self.time, states=self.states_batch, control=self.control_batch,
            thrusts=self.thrusts_batch, refs=self.refs, ref_index=self.ref_index,
            status=self.status_codes, end_time=self.end_time, saturated_fraction=self.saturated_fraction,
            end_position=self.end_position, end_velocity=self.end_velocity,
            **({} if self.estimates_batch is None else {"estimates": self.estimates_batch}),
            meta=np.array(json.dumps({"dt": self.dt, "single": self.single, "format": "flatpilot-sim-1"})),
        )
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path) -> "SimulationResult":
        """Read a result written by :meth:`save`.

        Raises
        ------
        FileFormatError
            When the file is not a flatpilot simulation result.
        """
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                if meta.get("format") != "flatpilot-sim-1":
                    raise KeyError("format")
                return cls(
                    time=z["time"], states_batch=z["states"], control_batch=z["control"],
                    thrusts_batch=z["thrusts"], refs=z["refs"], ref_index=z["ref_index"],
                    status_codes=z["status"], end_time=z["end_time"],
                    saturated_fraction=z["saturated_fraction"], dt=float(meta["dt"]),
                    end_position=z["end_position"] if "end_position" in z else None,
                    end_velocity=z["end_velocity"] if "end_velocity" in z else None,
                    estimates_batch=z["estimates"] if "estimates" in z else None, single=bool(meta["single"]),
                )
        except (OSError, KeyError, ValueError) as exc:
            raise FileFormatError(path, f"not a flatpilot simulation result ({exc})") from None

    def vehicle(self, i: int) -> "SimulationResult":
        """The single-vehicle result of vehicle ``i`` of a batch."""
        if not 0 <= i < self.n_vehicles:
            raise InvalidInput(f"i: vehicle index out of range 0..{self.n_vehicles - 1}, got {i}")
        sl = slice(i, i + 1)
        return SimulationResult(
            self.time, self.states_batch[:, sl], self.control_batch[:, sl], self.thrusts_batch[:, sl],
            self.refs, self.ref_index[sl], self.status_codes[sl], self.end_time[sl],
            self.saturated_fraction[sl], self.dt, self.end_position[sl], self.end_velocity[sl],
            None if self.estimates_batch is None else self.estimates_batch[:, sl], single=True,
        )

    def plot(self, path=None, **kwargs):
        """Plot positions against the reference, errors, ``Psi`` and rotor thrusts.

        Delegates to :func:`flatpilot.viz.flight.plot_flight`; writes a PNG when ``path`` is given
        and returns the matplotlib figure.
        """
        from flatpilot.viz.flight import plot_flight

        return plot_flight(self if self.single else self.vehicle(0), path=path, **kwargs)
