"""Tuning flights: reference flights drawn from a seed, and attitude steps.

A :class:`TuningFlight` is one flight of a tuning set: a reference (the protocol of
:mod:`flatpilot.sim.reference`), an optional initial state, what it measures (``"tracking"``:
position RMSE in m, seed 001's validation cost; ``"attitude"``: RMS attitude error in rad after a
step) and over how long (s).

Random sets cycle through four shapes with parameters drawn from ``numpy.random.default_rng``:
circles (radius 0.5-1.5 m, period 4-7 s, either direction), figure eights (half-width
0.5-1.2 m, period 5-8 s), rest-to-rest steps along seed 001's seventh-order minimum-snap profile
(0.5-1.5 m in 2-3.5 s, then hold) and Lee's helix (advance 0.2-0.5 m/s, amplitudes 0.4 m): accelerations up to about
4 m/s^2, within reach of a near-hover controller on a Crazyflie. Every flight starts at
1 m altitude. Tuning flights (:func:`tracking_set`) are drawn from the harder half of each range
(larger, faster; ``hardness = 0.5``), so the gains are shaped by the most demanding flights of the
family. Each flight starts near its reference: 0.1 m, 0.1 m/s and 0.1 rad of tilt off, in random
directions; :func:`held_out_set` draws from the whole range and from an independent stream of the
same seed, so it never repeats a tuning flight.

Examples
--------
>>> from flatpilot.tuning.flights import scenario_set
>>> [s.name for s in scenario_set("mixed", count=4, seed=0, flight_time=3.0)]
['circle-0', 'figure8-1', 'step-2', 'helix-3', 'attitude-step']
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flatpilot.errors import InvalidInput, check_array, check_positive
from flatpilot.trajectory import Circle, Helix, Hover, Lemniscate, Line, Trajectory

__all__ = ["TuningFlight", "SCENARIO_SETS", "SCENARIO_KINDS", "scenario_set", "tracking_set", "held_out_set",
           "attitude_step"]

#: What a scenario measures.
SCENARIO_KINDS = ("tracking", "attitude")

#: Built-in tuning sets accepted by :func:`scenario_set` (besides a trajectory JSON path).
SCENARIO_SETS = ("mixed", "tracking", "attitude")

_START = np.array([0.0, 0.0, 1.0])
_SHAPES = ("circle", "figure8", "step", "helix")


@dataclass(frozen=True, eq=False)
class TuningFlight:
    """One flight of a tuning set.

    Parameters
    ----------
    name : str
    reference : object
        ``duration`` (s) and ``flat_outputs(t (K,)) -> (K, 18)``.
    duration : float
        Time over which the cost is measured (s), from ``t = 0``.
    kind : {"tracking", "attitude"}
        ``tracking``: position RMSE (m); ``attitude``: RMS rotation angle between the body and the
        reference heading ``Rz(yaw)`` (rad).
    initial_state : array_like, shape (13,), optional
        Default: on the reference at ``t = 0`` (position, velocity, attitude and body rates from
        the flatness map) plus ``start_offset``.
    weight : float
        Relative weight in a particle's cost.
    start_offset : array_like, shape (13,), optional
        Added to the on-reference start state (state layout; the quaternion is renormalized by the
        simulator): a small initial error for the gains to remove, since exact feed-forward on a
        perfect model leaves nothing to tune.
    """

    name: str
    reference: object
    duration: float
    kind: str = "tracking"
    initial_state: np.ndarray | None = None
    weight: float = 1.0
    start_offset: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in SCENARIO_KINDS:
            raise InvalidInput(f"scenario kind: expected one of {', '.join(SCENARIO_KINDS)}, got {self.kind!r}")
        if not callable(getattr(self.reference, "flat_outputs", None)):
            raise InvalidInput(f"scenario {self.name!r}: reference has no flat_outputs(t) method")
        object.__setattr__(self, "duration", check_positive("duration", self.duration))
        object.__setattr__(self, "weight", check_positive("weight", self.weight))
        for name in ("initial_state", "start_offset"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, check_array(name, getattr(self, name), shape=(13,)))


def tracking_set(count: int, seed: int, flight_time: float, hardness: float = 0.5) -> list[TuningFlight]:
    """``count`` random tracking flights of ``flight_time`` seconds (shapes cycle, see module).

    Parameters
    ----------
    count : int
        Number of flights (at least 1).
    seed : int
        Seed of the parameter draws.
    flight_time : float
        Duration of every flight (s).
    hardness : float
        Lower end, in ``[0, 1)``, of the part of each parameter range drawn from: 0 the whole range,
        0.5 its harder half (from the middle to the largest, fastest value).

    Returns
    -------
    list of TuningFlight
        Named ``"<shape>-<i>"``.

    Examples
    --------
    >>> flights = tracking_set(2, seed=3, flight_time=5.0)
    >>> [f.name for f in flights], flights[0].duration
    (['circle-0', 'figure8-1'], 5.0)
    """
    rng = np.random.default_rng([_check_count(seed, "seed", 0), 0])
    return _random_flights(count, rng, flight_time, hardness)


def held_out_set(count: int, seed: int, flight_time: float) -> list[TuningFlight]:
    """Like :func:`tracking_set` over the whole ranges, from an independent random stream: flights never used in tuning.

    Parameters
    ----------
    count : int
        Number of flights (at least 1).
    seed : int
        Seed of the parameter draws (the stream differs from :func:`tracking_set`'s for the same seed).
    flight_time : float
        Duration of every flight (s).

    Examples
    --------
    >>> a, b = tracking_set(1, 0, 4.0)[0], held_out_set(1, 0, 4.0)[0]
    >>> bool(a.reference.radius != b.reference.radius)
    True
    """
    return _random_flights(count, np.random.default_rng([_check_count(seed, "seed", 0), 1]), flight_time, 0.0)


def attitude_step(angle: float = 0.5, axis=(1.0, 1.0, 0.0), duration: float = 2.0) -> TuningFlight:
    """Recover level hover at 1 m from a tilt of ``angle`` (rad) about the body ``axis``.

    Parameters
    ----------
    angle : float
        Initial tilt (rad).
    axis : array_like, shape (3,)
        Rotation axis (normalized here), horizontal for a pure tilt.
    duration : float
        Cost window (s).

    Returns
    -------
    TuningFlight
        Of kind ``"attitude"``.

    Examples
    --------
    >>> step = attitude_step(0.3, axis=(1, 0, 0))
    >>> step.initial_state[6:10].round(4).tolist()
    [0.1494, 0.0, 0.0, 0.9888]
    """
    u = check_array("axis", axis, shape=(3,))
    norm = np.linalg.norm(u)
    if norm == 0:
        raise InvalidInput("axis: must be non-zero")
    half = 0.5 * float(angle)
    x0 = np.zeros(13)
    x0[0:3] = _START
    x0[6:10] = np.append(np.sin(half) * u / norm, np.cos(half))     # scalar-last, from heading 0
    return TuningFlight("attitude-step", Hover(_START), duration, kind="attitude", initial_state=x0)


def scenario_set(name: str, count: int, seed: int, flight_time: float) -> list[TuningFlight]:
    """A tuning set by name, or the flights of a trajectory JSON file.

    Parameters
    ----------
    name : str
        ``"mixed"`` (``count`` random flights and an attitude step), ``"tracking"`` (the flights
        only), ``"attitude"`` (steps about four axes), or the path of a trajectory JSON file
        (:meth:`flatpilot.trajectory.Trajectory.load`; flown over its own duration, plus an attitude
        step).
    count : int
        As :func:`tracking_set`.
    seed : int
        As :func:`tracking_set`.
    flight_time : float
        As :func:`tracking_set`.

    Raises
    ------
    InvalidInput
        For an unknown name (neither a set nor an existing ``.json`` file).
    FileFormatError
        When the trajectory file cannot be read.
    """
    step_time = min(2.0, check_positive("flight_time", flight_time))
    if name == "mixed":
        return tracking_set(count, seed, flight_time) + [attitude_step(duration=step_time)]
    if name == "tracking":
        return tracking_set(count, seed, flight_time)
    if name == "attitude":
        axes = [(1, 0, 0), (0, 1, 0), (1, 1, 0), (1, -1, 0.5)]
        return [_renamed(attitude_step(0.5, a, step_time), f"attitude-step-{i}") for i, a in enumerate(axes)]
    path = Path(name)
    if path.suffix == ".json" and path.is_file():
        trajectory = Trajectory.load(path)
        return [TuningFlight(path.stem, trajectory, trajectory.duration), attitude_step(duration=step_time)]
    raise InvalidInput(f"scenario: expected one of {', '.join(SCENARIO_SETS)} or a trajectory .json file, got {name!r}")


def _renamed(scenario, name):
    return TuningFlight(name, scenario.reference, scenario.duration, scenario.kind, scenario.initial_state,
                    scenario.weight, scenario.start_offset)


def _random_flights(count, rng, flight_time, hardness):
    count = _check_count(count, "count", 1)
    flight_time = check_positive("flight_time", flight_time)
    if not 0.0 <= hardness < 1.0:
        raise InvalidInput(f"hardness: expected a fraction in [0, 1), got {hardness!r}")
    def draw(easy, hard):
        start = easy + hardness * (hard - easy)
        return start + (hard - start) * rng.random()

    flights = []
    for i in range(count):
        shape = _SHAPES[i % len(_SHAPES)]
        reference = _draw(shape, rng, draw, flight_time)
        flights.append(TuningFlight(f"{shape}-{i}", reference, flight_time, start_offset=_start_offset(rng)))
    return flights


def _start_offset(rng):
    """0.1 m off in position, 0.1 m/s in velocity, tilted 0.1 rad, each in a random direction."""
    unit = lambda v: v / np.linalg.norm(v)  # noqa: E731
    offset = np.zeros(13)
    offset[0:3] = 0.1 * unit(rng.normal(size=3))
    offset[3:6] = 0.1 * unit(rng.normal(size=3))
    offset[6:8] = 0.05 * unit(rng.normal(size=2))        # half of 0.1 rad about a horizontal axis
    return offset


def _draw(shape, rng, draw, flight_time):
    """One flight of ``shape``; ``draw(easy, hard)`` picks each parameter between its easy and hard end."""
    if shape == "circle":
        radius = draw(0.5, 1.5)
        return Circle(_START - [radius, 0.0, 0.0], radius, rng.choice([-1.0, 1.0]) * draw(7.0, 4.0),
                      duration=flight_time)
    if shape == "figure8":
        return Lemniscate(_START, draw(0.5, 1.2), draw(8.0, 5.0), duration=flight_time)
    if shape == "step":
        direction = rng.normal(size=3)
        end = _START + draw(0.5, 1.5) * direction / np.linalg.norm(direction)
        return Line(_START, end, min(draw(3.5, 2.0), flight_time))
    return Helix(center=_START - [0.0, 0.0, 0.4], advance=draw(0.2, 0.5), amplitude=(0.4, 0.4), duration=flight_time)


def _check_count(value, name, least):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise InvalidInput(f"{name}: expected an integer >= {least}, got {value!r}")
    return int(value)
