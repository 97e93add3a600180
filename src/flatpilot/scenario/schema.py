"""Scenario files: TOML validated into frozen dataclasses, every error naming file, key and expectation.

A scenario says where (world), who (vehicle), what (mission), and how (planner, trajectory,
controller, disturbances, simulation). Every table and key is optional except the mission's
start and goal (which a RotorPy world file may give instead); ``flatpilot scenario new`` writes a
commented template with all of them.

Examples
--------
>>> from flatpilot.scenario import parse_scenario
>>> s = parse_scenario('''
... [world]
... builtin = "window"
... [mission]
... start = [1.5, 3.0, 1.0]
... goal = [8.5, 3.0, 1.0]
... ''', source="inline.toml")
>>> s.world.builtin, s.planner.algorithm, s.controller.kind
('window', 'astar', 'se3')
>>> parse_scenario('[mission]\\nstart = [0, 0, 1]\\ngoal = [1, 1, 1]\\nspeed = 3', source="x.toml")
Traceback (most recent call last):
...
flatpilot.errors.InvalidInput: x.toml: [mission] unknown key 'speed'; expected one of: goal, land, landing_height, landing_tolerance, start, touchdown_speed, waypoints, yaw
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flatpilot.errors import FileFormatError, InvalidInput

__all__ = [
    "Scenario", "WorldSpec", "VehicleSpec", "MissionSpec", "PlannerSpec", "TrajectorySpec",
    "ControllerSpec", "DisturbanceSpec", "SimulationSpec", "EstimationSpec", "PayloadSpec", "WindowSpec",
    "parse_scenario", "load_scenario",
]

PLANNERS = ("astar", "dijkstra", "jps", "rrtstar", "prm")
TIME_ALLOCATIONS = ("trapezoidal", "optimize")
TRAJECTORY_METHODS = ("min-snap", "time-optimal")
YAW_MODES = ("constant", "facing")
CONTROLLERS = ("se3", "so3", "pd")
ROBOTS = ("quadrotor", "unicycle", "car")
FILTERS = {"quadrotor": ("none", "ekf", "complementary"), "unicycle": ("none", "ekf", "ukf"), "car": ("none",)}
PAYLOAD_CONTROLLERS = ("cable", "se3")


@dataclass(frozen=True)
class WorldSpec:
    """Where: a built-in world, a world file (flatpilot or RotorPy/MEAM620 JSON), or inline boxes."""

    builtin: str | None = "rubble"
    file: str | None = None
    map: str | None = None               # a MovingAI .map file (2-D, for ground robots)
    map_resolution: float = 1.0          # m per cell of the map file
    bounds: tuple | None = None          # (xmin, xmax, ymin, ymax, zmin, zmax), with inline boxes
    boxes: tuple = ()                    # ((xmin, xmax, ymin, ymax, zmin, zmax), ...)
    polytopes: tuple = ()                # (((x, y, z), ...), ...): convex hulls of vertex lists
    seed: int = 0                        # layout seed of the random built-in worlds


@dataclass(frozen=True)
class VehicleSpec:
    """Who: a parameter preset, optional overrides of its fields, and the collision radius."""

    preset: str = "crazyflie"
    overrides: dict = field(default_factory=dict)
    radius: float | None = None          # m; default: arm length + a propeller (1.5 x arm)
    motor_dynamics: bool = False
    wheelbase: float = 0.5               # m, robot = "car"
    max_steer: float = 0.6               # rad, robot = "car", below pi/2


@dataclass(frozen=True)
class MissionSpec:
    """What: fly from ``start`` to ``goal`` (through ``waypoints`` if given), optionally landing."""

    start: tuple = ()
    goal: tuple | None = None
    waypoints: tuple = ()                # extra points visited in order before the goal
    yaw: float = 0.0                     # rad, heading at the start (and throughout with yaw "constant")
    land: bool = False                   # descend vertically onto the goal at the end
    landing_height: float = 0.05         # m, body centre above the goal when landed
    landing_tolerance: float = 0.10      # m, success radius around the landing point
    touchdown_speed: float = 0.5         # m/s, meeting the floor slower than this in the descent is landing


@dataclass(frozen=True)
class PlannerSpec:
    """How to search: algorithm, grid resolution and safety margin added to the vehicle radius."""

    algorithm: str = "astar"
    resolution: float = 0.1              # m
    safety_margin: float = 0.1           # m
    max_iterations: int = 20000          # sampling planners
    approach_height: float = 0.6         # m above a landing goal where the search ends


@dataclass(frozen=True)
class TrajectorySpec:
    """How to move: polynomial order, time allocation, limits, yaw mode, collision repair."""

    order: int = 4                       # 4 = minimum snap
    time_allocation: str = "optimize"
    v_max: float = 1.0                   # m/s, top speed (time scaling enforces it)
    a_max: float = 1.0                   # m/s^2, for the initial trapezoidal allocation
    time_weight: float = 500.0           # c_tau of J + c_tau sum(T), with "optimize"
    yaw: str = "constant"
    max_repair_rounds: int = 12
    max_tilt: float = 0.6                # rad, time-scale the trajectory to stay below
    max_body_rate: float = 6.0           # rad/s
    method: str = "min-snap"             # or "time-optimal": direct optimal control from the min-snap plan


@dataclass(frozen=True)
class ControllerSpec:
    """Which controller; gains inline (``[controller.gains]``) or from a gains TOML file."""

    kind: str = "se3"
    gains: dict = field(default_factory=dict)
    gains_file: str | None = None
    allow_vehicle_mismatch: bool = False  # fly gains_file gains tuned for another vehicle


@dataclass(frozen=True)
class DisturbanceSpec:
    """Wind, gusts and sensor noise, as :class:`flatpilot.sim.Disturbances` (seeded by the scenario)."""

    wind: tuple = (0.0, 0.0, 0.0)        # m/s, world frame
    gust_std: float = 0.0                # m/s
    gust_time_constant: float = 1.0      # s
    position_noise: float = 0.0          # m
    velocity_noise: float = 0.0          # m/s
    attitude_noise: float = 0.0          # rad
    rate_noise: float = 0.0              # rad/s
    drag: tuple | None = None            # N s/m body drag (the preset's when absent)


@dataclass(frozen=True)
class SimulationSpec:
    """The flight: step and how long to keep flying after the trajectory ends."""

    dt: float = 0.002                    # s
    settle_time: float = 2.0             # s


@dataclass(frozen=True)
class EstimationSpec:
    """What the controller reads: the truth (``filter = "none"``) or a filter's estimate.

    Quadrotors: ``"ekf"`` (the multiplicative EKF on SO(3)) or ``"complementary"``; ground robots:
    ``"ekf"`` or ``"ukf"``. Sensor keys left out keep the defaults of
    :mod:`flatpilot.estimation.sensors` (the vehicle preset's IMU, motion capture, a magnetometer;
    for ground robots odometry and GPS, landmarks when given).
    """

    filter: str = "none"
    imu: str | None = None               # bmi088 | mpu6000 (default: the vehicle preset's)
    position_rate: float | None = None   # Hz, position fixes (motion capture / GPS)
    position_noise: float | None = None  # m per axis
    position_latency: float | None = None  # s
    position_dropout: float | None = None  # probability a fix is lost
    heading_rate: float | None = None    # Hz, magnetometer (quadrotor)
    heading_noise: float | None = None   # rad
    odometry_noise: tuple | None = None  # [m/s, rad/s] wheel odometry (ground robots)
    slip: float | None = None            # relative speed error per sample
    landmarks: tuple | None = None       # [[x, y], ...] m, range-bearing beacons (ground robots)
    range_noise: float | None = None     # m
    bearing_noise: float | None = None   # rad
    max_range: float | None = None       # m
    landmark_rate: float | None = None   # Hz


@dataclass(frozen=True)
class WindowSpec:
    """A wall with a rectangular opening the load is flown through (``[payload.window]``).

    The wall stands across the ``[world] bounds`` (the room) at ``x = wall_x``; the opening's
    corners are ``(y, z)`` pairs. The other keys tune the window planner
    (:mod:`flatpilot.trajectory.payload_window`).

    Attributes
    ----------
    opening_lower, opening_upper : tuple of float
        ``(y, z)`` corners of the opening (m).
    wall_x : float
        Centre of the wall along x (m).
    duration : float
        Flight time of the planned trajectory (s).
    vias : int
        Free via points of the load.
    clearance : float
        Planning margin on every distance (m).
    start_top : float or None
        Top edge (m) of the taller opening the planner starts from before lowering it to the
        real one; None: plan the real opening directly.
    steps : int
        Lowering steps from ``start_top`` to the opening's top edge.
    dt : float
        Constraint sampling step of the planner (s).
    max_iter : int
        Iteration limit of each solve.
    """

    opening_lower: tuple = (-0.6, 1.0)
    opening_upper: tuple = (0.6, 1.8)
    wall_x: float = 0.0
    duration: float = 3.0
    vias: int = 4
    clearance: float = 0.045
    start_top: float | None = None
    steps: int = 0
    dt: float = 0.01
    max_iter: int = 150


@dataclass(frozen=True)
class PayloadSpec:
    """A load hung from the quadrotor on a cable (:class:`flatpilot.vehicles.payload.PayloadParams`).

    Attributes
    ----------
    mass : float
        Load mass, kg, > 0; the rotors must lift the pair.
    cable_length : float
        Cable length, m, > 0.
    load_radius : float
        Radius of the load's collision sphere, m, >= 0.
    controller : str
        ``"cable"`` (the geometric controller on the load) or ``"se3"`` (the quadrotor's SE(3) law
        fed the pair's flatness feed-forward).
    window : WindowSpec or None
        ``[payload.window]``: fly the load through an opening in a wall (the window planner)
        instead of searching the world.
    """

    mass: float = 0.1
    cable_length: float = 1.0
    load_radius: float = 0.05
    controller: str = "cable"
    window: WindowSpec | None = None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; ``source`` is the file (or label) it came from."""

    name: str = "scenario"              # names the report folder: one plain folder name
    description: str = ""
    seed: int = 0
    robot: str = "quadrotor"             # quadrotor | unicycle | car
    world: WorldSpec = field(default_factory=WorldSpec)
    vehicle: VehicleSpec = field(default_factory=VehicleSpec)
    mission: MissionSpec = field(default_factory=MissionSpec)
    planner: PlannerSpec = field(default_factory=PlannerSpec)
    trajectory: TrajectorySpec = field(default_factory=TrajectorySpec)
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    disturbances: DisturbanceSpec = field(default_factory=DisturbanceSpec)
    simulation: SimulationSpec = field(default_factory=SimulationSpec)
    estimation: EstimationSpec = field(default_factory=EstimationSpec)
    payload: PayloadSpec | None = None   # a suspended load, flown by the payload loop
    source: str = "<scenario>"

    def replace(self, **changes) -> "Scenario":
        """A copy with top-level fields changed (e.g. ``seed``)."""
        return dataclasses.replace(self, **changes)


_TABLES = {
    "world": WorldSpec, "vehicle": VehicleSpec, "mission": MissionSpec, "planner": PlannerSpec,
    "trajectory": TrajectorySpec, "controller": ControllerSpec, "disturbances": DisturbanceSpec,
    "simulation": SimulationSpec, "estimation": EstimationSpec, "payload": PayloadSpec,
}
_TOP = {"name", "description", "seed", "robot"}


class _Where:
    """Formats ``file: [table] key: message``."""

    def __init__(self, source, table=None):
        self.source, self.table = source, table

    def fail(self, key, message):
        where = f"[{self.table}] " if self.table else ""
        key_part = f"{key}: " if key else ""
        raise InvalidInput(f"{self.source}: {where}{key_part}{message}")


def _number(w, key, value, *, positive=False, non_negative=False, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        w.fail(key, f"expected a number, got {value!r}")
    if integer and not isinstance(value, int):
        w.fail(key, f"expected an integer, got {value!r}")
    if not np.isfinite(value):
        w.fail(key, f"expected a finite number, got {value!r}")
    if positive and value <= 0:
        w.fail(key, f"expected a positive number, got {value!r}")
    if non_negative and value < 0:
        w.fail(key, f"expected a non-negative number, got {value!r}")
    return value


def _vector(w, key, value, length):
    if not isinstance(value, (list, tuple)) or len(value) != length:
        w.fail(key, f"expected a list of {length} numbers, got {value!r}")
    return tuple(float(_number(w, f"{key}[{i}]", v)) for i, v in enumerate(value))


def _extents(w, key, value):
    """``[xmin, xmax, ymin, ymax, zmin, zmax]`` with every min below its max."""
    e = _vector(w, key, value, 6)
    for axis, (lo, hi) in zip("xyz", zip(e[0::2], e[1::2])):
        if not lo < hi:
            w.fail(key, f"{axis}min must be below {axis}max, got {lo:g} and {hi:g}")
    return e


def _gain_values(w, key, value):
    """A table of gains: each a number or a list of numbers."""
    if not isinstance(value, dict):
        w.fail(key, f"expected a table of gain values, got {value!r}")
    for name, v in value.items():
        items = v if isinstance(v, list) else [v]
        if not items or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items):
            w.fail(f"{key}.{name}", f"expected a number or a list of numbers, got {v!r}")
        for x in items:
            _number(w, f"{key}.{name}", x)
    return dict(value)


def _overrides(w, key, value):
    """``[vehicle.overrides]``: known parameter fields with numbers (or lists of numbers) as values."""
    from flatpilot.vehicles.params import QuadrotorParams

    if not isinstance(value, dict):
        w.fail(key, f"expected a table of parameter fields, got {value!r}")
    known = sorted(f.name for f in dataclasses.fields(QuadrotorParams) if f.name not in ("name", "source"))
    for name, v in value.items():
        if name not in known:
            w.fail(f"{key}.{name}", f"unknown vehicle parameter; expected one of: {', '.join(known)}")
        if name == "frame":
            _string(w, f"{key}.{name}", v)
            continue
        items = v if isinstance(v, list) else [v]
        flat = [x for item in items for x in (item if isinstance(item, list) else [item])]
        if not flat or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in flat):
            w.fail(f"{key}.{name}", f"expected a number or a list of numbers, got {v!r}")
        for x in flat:
            _number(w, f"{key}.{name}", x)
    return dict(value)


def _choice(w, key, value, options):
    if value not in options:
        w.fail(key, f"expected one of {', '.join(options)}, got {value!r}")
    return value


def _string(w, key, value):
    if not isinstance(value, str):
        w.fail(key, f"expected a string, got {value!r}")
    return value


def _bool(w, key, value):
    if not isinstance(value, bool):
        w.fail(key, f"expected true or false, got {value!r}")
    return value


def _check_keys(w, data, cls):
    known = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in known:
            w.fail(None, f"unknown key {key!r}; expected one of: {', '.join(sorted(known))}")


def _world(w, d):
    out = {}
    for key, value in d.items():
        if key in ("builtin", "file", "map"):
            out[key] = _string(w, key, value)
        elif key == "map_resolution":
            out[key] = float(_number(w, key, value, positive=True))
        elif key == "bounds":
            out[key] = _extents(w, key, value)
        elif key == "boxes":
            if not isinstance(value, list):
                w.fail(key, f"expected a list of [xmin, xmax, ymin, ymax, zmin, zmax], got {value!r}")
            out[key] = tuple(_extents(w, f"boxes[{i}]", b) for i, b in enumerate(value))
        elif key == "polytopes":
            if not isinstance(value, list) or not all(isinstance(v, list) and len(v) >= 4 for v in value):
                w.fail(key, "expected a list of vertex lists, each at least 4 points [x, y, z]")
            out[key] = tuple(tuple(_vector(w, f"polytopes[{i}][{j}]", v, 3) for j, v in enumerate(poly))
                             for i, poly in enumerate(value))
        elif key == "seed":
            out[key] = int(_number(w, key, value, non_negative=True, integer=True))
    given = [k for k in ("builtin", "file", "map") if k in out] + (["bounds"] if "bounds" in out else [])
    if len(given) > 1:
        w.fail(None, f"give one of builtin, file, map or bounds (+ boxes, polytopes), not {' and '.join(given)}")
    if given and given[0] != "builtin":
        out.setdefault("builtin", None)
    if ("boxes" in out or "polytopes" in out) and "bounds" not in out:
        w.fail("bounds", "inline obstacles need bounds = [xmin, xmax, ymin, ymax, zmin, zmax]")
    return out


def _vehicle(w, d):
    out = {}
    for key, value in d.items():
        if key == "preset":
            out[key] = _string(w, key, value)
        elif key == "overrides":
            out[key] = _overrides(w, key, value)
        elif key == "radius":
            out[key] = float(_number(w, key, value, positive=True))
        elif key == "motor_dynamics":
            out[key] = _bool(w, key, value)
        elif key == "wheelbase":
            out[key] = float(_number(w, key, value, positive=True))
        elif key == "max_steer":
            out[key] = float(_number(w, key, value, positive=True))
            if out[key] >= np.pi / 2:
                w.fail(key, f"must be below pi/2 rad (tan(phi) is unbounded there), got {value!r}")
    return out


def _mission(w, d):
    out = {}
    for key, value in d.items():
        if key in ("start", "goal"):
            out[key] = _vector(w, key, value, 3)
        elif key == "waypoints":
            if not isinstance(value, list):
                w.fail(key, f"expected a list of [x, y, z], got {value!r}")
            out[key] = tuple(_vector(w, f"waypoints[{i}]", p, 3) for i, p in enumerate(value))
        elif key == "yaw":
            out[key] = float(_number(w, key, value))
        elif key == "land":
            out[key] = _bool(w, key, value)
        elif key == "landing_height":
            out[key] = float(_number(w, key, value, non_negative=True))
        elif key in ("landing_tolerance", "touchdown_speed"):
            out[key] = float(_number(w, key, value, positive=True))
    return out


_POSITIVE = {
    "planner": ("resolution", "approach_height"),
    "trajectory": ("v_max", "a_max", "time_weight", "max_tilt", "max_body_rate"),
    "simulation": ("dt",),
    "disturbances": ("gust_time_constant",),
    "payload": ("mass", "cable_length"),
}
_NON_NEGATIVE = {
    "planner": ("safety_margin",),
    "simulation": ("settle_time",),
    "disturbances": ("gust_std", "position_noise", "velocity_noise", "attitude_noise", "rate_noise"),
    "payload": ("load_radius",),
}
_INTEGERS = {"planner": ("max_iterations",), "trajectory": ("order", "max_repair_rounds")}
_CHOICES = {
    ("planner", "algorithm"): PLANNERS, ("trajectory", "time_allocation"): TIME_ALLOCATIONS,
    ("trajectory", "method"): TRAJECTORY_METHODS,
    ("trajectory", "yaw"): YAW_MODES, ("controller", "kind"): CONTROLLERS,
    ("payload", "controller"): PAYLOAD_CONTROLLERS,
}


def _generic(w, table, d):
    out = {}
    for key, value in d.items():
        if (table, key) in _CHOICES:
            out[key] = _choice(w, key, value, _CHOICES[(table, key)])
        elif key in _POSITIVE.get(table, ()):
            out[key] = float(_number(w, key, value, positive=True))
        elif key in _NON_NEGATIVE.get(table, ()):
            out[key] = float(_number(w, key, value, non_negative=True))
        elif key in _INTEGERS.get(table, ()):
            out[key] = int(_number(w, key, value, positive=True, integer=True))
        elif key in ("wind", "drag"):
            out[key] = _vector(w, key, value, 3)
        elif key == "gains":
            out[key] = _gain_values(w, key, value)
        elif key == "gains_file":
            out[key] = _string(w, key, value)
        elif key == "allow_vehicle_mismatch":
            out[key] = _bool(w, key, value)
    return out


_WINDOW_POSITIVE = ("duration", "clearance", "dt")
_WINDOW_COUNTS = {"vias": 1, "max_iter": 1, "steps": 0}


def _window(source, d):
    """``[payload.window]``: the opening's corners, the wall and the planner's settings."""
    w = _Where(source, "payload.window")
    if not isinstance(d, dict):
        w.fail(None, f"expected a table, got {d!r}")
    _check_keys(w, d, WindowSpec)
    out = {}
    for key, value in d.items():
        if key in ("opening_lower", "opening_upper"):
            out[key] = _vector(w, key, value, 2)
        elif key in ("wall_x", "start_top"):
            out[key] = float(_number(w, key, value))
        elif key in _WINDOW_POSITIVE:
            out[key] = float(_number(w, key, value, positive=True))
        else:
            out[key] = int(_number(w, key, value, non_negative=True, integer=True))
            if out[key] < _WINDOW_COUNTS[key]:
                w.fail(key, f"expected an integer >= {_WINDOW_COUNTS[key]}, got {value!r}")
    spec = WindowSpec(**out)
    for axis, lo, hi in zip("yz", spec.opening_lower, spec.opening_upper):
        if not lo < hi:
            w.fail("opening_upper", f"the opening's {axis} must rise from opening_lower to opening_upper, "
                                    f"got {lo:g} and {hi:g}")
    if spec.start_top is not None and spec.start_top < spec.opening_upper[1]:
        w.fail("start_top", f"expected at least the opening's top edge {spec.opening_upper[1]:g} m, got {spec.start_top:g}")
    return spec


def _payload(source, w, d):
    """``[payload]``: the load's numbers and an optional ``[payload.window]``."""
    window = d.get("window")
    out = _generic(w, "payload", {k: v for k, v in d.items() if k != "window"})
    if window is not None:
        out["window"] = _window(source, window)
    return out


_ESTIMATION_RATES = ("position_rate", "heading_rate", "landmark_rate", "max_range")
_ESTIMATION_NOISES = ("position_noise", "position_latency", "heading_noise", "slip", "range_noise", "bearing_noise")


def _estimation(w, d):
    out = {}
    for key, value in d.items():
        if key == "filter":
            out[key] = _choice(w, key, value, ("none", "ekf", "ukf", "complementary"))
        elif key == "imu":
            out[key] = _choice(w, key, value, ("bmi088", "mpu6000"))
        elif key in _ESTIMATION_RATES:
            out[key] = float(_number(w, key, value, positive=True))
        elif key in _ESTIMATION_NOISES:
            out[key] = float(_number(w, key, value, non_negative=True))
        elif key == "position_dropout":
            out[key] = float(_number(w, key, value, non_negative=True))
            if out[key] >= 1.0:
                w.fail(key, f"expected a probability in [0, 1), got {value!r}")
        elif key == "odometry_noise":
            out[key] = _vector(w, key, value, 2)
            if min(out[key]) < 0:
                w.fail(key, f"expected non-negative [m/s, rad/s], got {value!r}")
        elif key == "landmarks":
            if not isinstance(value, list) or not value:
                w.fail(key, f"expected a list of [x, y] positions, got {value!r}")
            out[key] = tuple(_vector(w, key, v, 2) for v in value)
    return out


def _check_filter_robot(source, scenario):
    allowed = FILTERS[scenario.robot]
    chosen = scenario.estimation.filter
    w = _Where(source, "estimation")
    if chosen not in allowed:
        w.fail("filter", f"{chosen!r} is not a filter for a {scenario.robot}; expected one of: {', '.join(allowed)}")
    for key in ("position_rate", "heading_rate", "landmark_rate"):
        rate = getattr(scenario.estimation, key)
        if rate is not None and rate * scenario.simulation.dt > 1.0 + 1e-9:
            w.fail(key, f"{rate:g} Hz is above the loop rate {1.0 / scenario.simulation.dt:g} Hz ([simulation] dt)")


def parse_scenario(text: str, source: str = "<scenario>", base_dir=None) -> Scenario:
    """Validate TOML text into a :class:`Scenario`.

    Relative file names inside (world ``file``, ``gains_file``) are resolved against
    ``base_dir`` (the scenario file's folder).

    Raises
    ------
    FileFormatError
        When the text is not valid TOML (with the line).
    InvalidInput
        For an unknown table or key, a wrong type or value (naming the source, table and key).
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(source, f"invalid TOML ({exc})", getattr(exc, "lineno", None)) from None
    top = _Where(source)
    kwargs = {"source": source}
    for key, value in data.items():
        if key in _TABLES:
            if not isinstance(value, dict):
                top.fail(key, "expected a table")
            w = _Where(source, key)
            _check_keys(w, value, _TABLES[key])
            parse = {"world": _world, "vehicle": _vehicle, "mission": _mission, "estimation": _estimation,
                     "payload": lambda where, d: _payload(source, where, d)}.get(key)
            fields = parse(w, value) if parse else _generic(w, key, value)
            kwargs[key] = _TABLES[key](**fields)
        elif key == "name":
            from flatpilot.output import check_name

            kwargs[key] = check_name(_string(top, key, value), f"{source}: name")
        elif key == "description":
            kwargs[key] = _string(top, key, value)
        elif key == "robot":
            kwargs[key] = _choice(top, key, value, ROBOTS)
        elif key == "seed":
            kwargs[key] = int(_number(top, key, value, non_negative=True, integer=True))
        else:
            top.fail(None, f"unknown key {key!r}; expected one of: {', '.join(sorted(_TOP | set(_TABLES)))}")
    _check_mission_points(source, kwargs)
    scenario = Scenario(**kwargs)
    _check_filter_robot(source, scenario)
    if scenario.payload is not None and scenario.robot != "quadrotor":
        _Where(source, "payload").fail(None, f"a load hangs from a quadrotor; this scenario's robot is {scenario.robot!r}")
    return _resolve_paths(scenario, Path(base_dir) if base_dir else None)


def _check_mission_points(source, kwargs):
    """Start and goal are required, unless a world file may give them (RotorPy course worlds)."""
    mission = kwargs.get("mission", MissionSpec())
    from_file = kwargs.get("world", WorldSpec()).file is not None
    w = _Where(source, "mission")
    if not mission.start and not from_file:
        w.fail("start", "missing; expected [x, y, z] in m")
    if mission.goal is None and not from_file:
        w.fail("goal", "missing; expected [x, y, z] in m")


def _resolve_paths(s: Scenario, base: Path | None) -> Scenario:
    if base is None:
        return s
    world, ctrl = s.world, s.controller
    for key in ("file", "map"):
        value = getattr(world, key)
        if value and not Path(value).is_absolute():
            world = dataclasses.replace(world, **{key: str(base / value)})
    if ctrl.gains_file and not Path(ctrl.gains_file).is_absolute():
        ctrl = dataclasses.replace(ctrl, gains_file=str(base / ctrl.gains_file))
    return dataclasses.replace(s, world=world, controller=ctrl)


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file (see :func:`parse_scenario`).

    Raises
    ------
    FileFormatError
        When the file is missing, a folder, unreadable, not UTF-8 or not TOML.
    InvalidInput
        When its content is invalid.
    """
    from flatpilot.world.files import read_text

    path = Path(path)
    return parse_scenario(read_text(path, "scenario file"), source=str(path), base_dir=path.parent)
