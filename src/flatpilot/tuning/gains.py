"""Controller names and the gains TOML file that ``flatpilot tune`` writes and ``flatpilot fly`` reads.

Format (``format = "flatpilot-gains-2"``)::

    format = "flatpilot-gains-2"
    controller = "pd"              # pd (HoverPD) | so3 (SO3Controller) | se3 (SE3Controller)

    [vehicle]                      # the model the gains were tuned for
    name = "crazyflie"             # preset or parameter file (informational)
    mass = 0.03                    # kg; these five are compared with the model flown
    inertia = [[1.43e-05, 0.0, 0.0], [0.0, 1.43e-05, 0.0], [0.0, 0.0, 2.89e-05]]  # kg m^2
    arm_length = 0.046             # m
    rotor_thrust_min = 0.0         # N
    rotor_thrust_max = 0.15        # N

    [gains]                        # names and units as the controller class's fields
    kp_position = [7.5, 7.5, 12.0] # a per-axis gain: 3 numbers, or one number for all axes
    kd_position = [4.4, 4.4, 5.6]
    kp_attitude = [250.0, 250.0, 60.0]
    kd_attitude = [25.0, 25.0, 12.0]

    [tuning]                       # optional provenance, never read back into the controller
    cost = 0.031
    default_cost = 0.052

A gain missing from ``[gains]`` takes the controller's default for the model it is loaded with;
unknown keys, unknown gain names and wrong sizes are errors naming the key and the file.
:func:`load_gains` refuses gains tuned for another vehicle (a ``[vehicle]`` parameter differing
by more than a relative 1e-6 from the model's) and files that do not say (``flatpilot-gains-1``,
whose ``vehicle`` was only a name), unless ``allow_vehicle_mismatch=True`` (the scenario key
``[controller] allow_vehicle_mismatch = true``).

Examples
--------
>>> import tempfile, pathlib
>>> from flatpilot.control import HoverPD
>>> from flatpilot.vehicles import preset
>>> from flatpilot.tuning.gains import save_gains, load_gains
>>> path = pathlib.Path(tempfile.mkdtemp()) / "gains.toml"
>>> _ = save_gains(path, HoverPD(preset("crazyflie"), kp_position=[9.0, 9.0, 14.0]), vehicle="crazyflie")
>>> load_gains(path, preset("crazyflie")).kp_position.tolist()
[9.0, 9.0, 14.0]
>>> load_gains(path, preset("hummingbird"))
Traceback (most recent call last):
...
flatpilot.errors.InvalidInput: ...: tuned for crazyflie (mass 0.03 kg), not for this vehicle, hummingbird (mass ... kg); re-tune for it, or set allow_vehicle_mismatch = true in [controller]
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from flatpilot.control import HoverPD, QuadController, SE3Controller, SO3Controller
from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.vehicles.params import QuadrotorParams

__all__ = ["CONTROLLERS", "GAINS_FORMAT", "IDENTITY_FIELDS", "controller_class", "controller_name", "save_gains",
           "load_gains", "vehicle_identity"]

#: Controller names of the CLI and the gains file.
CONTROLLERS = {"pd": HoverPD, "so3": SO3Controller, "se3": SE3Controller}

#: Format tag of the gains file.
GAINS_FORMAT = "flatpilot-gains-2"
_FORMAT_1 = "flatpilot-gains-1"  # read, but records no vehicle parameters

#: The vehicle parameters a gains file records and compares (with their units).
IDENTITY_FIELDS = {"mass": "kg", "inertia": "kg m^2", "arm_length": "m", "rotor_thrust_min": "N",
                   "rotor_thrust_max": "N"}

_TOP_KEYS = {"format", "controller", "vehicle", "gains", "tuning"}
_RTOL = 1e-6


def controller_class(name: str) -> type:
    """The controller class of a name in :data:`CONTROLLERS`, or :class:`InvalidInput` naming it.

    Parameters
    ----------
    name : str
        A controller name.
    """
    try:
        return CONTROLLERS[name]
    except (KeyError, TypeError):
        raise InvalidInput(f"controller: expected one of {', '.join(CONTROLLERS)}, got {name!r}") from None


def controller_name(controller: QuadController) -> str:
    """The :data:`CONTROLLERS` name of a controller instance or class.

    Parameters
    ----------
    controller : QuadController or type
        A controller or its class.
    """
    cls = controller if isinstance(controller, type) else type(controller)
    for name, known in CONTROLLERS.items():
        if cls is known:
            return name
    raise InvalidInput(f"controller: {cls.__name__} has no gains-file name (expected one of {', '.join(CONTROLLERS)})")


def save_gains(path, controller: QuadController, *, vehicle: str | None = None, tuning: dict | None = None) -> Path:
    """Write ``controller``'s gains as a gains TOML file (format in the module docstring).

    Parameters
    ----------
    path : str or Path
    controller : QuadController
        One of :data:`CONTROLLERS`.
    vehicle : str, optional
        Name of the model the gains were tuned for (default: ``controller.model.name``).
    tuning : dict, optional
        Provenance written to ``[tuning]``: str, int, float or bool values.

    Returns
    -------
    Path
        ``path``, written through a temporary file and renamed.
    """
    name = controller_name(controller)
    identity = vehicle_identity(controller.model)
    lines = [f'format = "{GAINS_FORMAT}"', f'controller = "{name}"  # {type(controller).__name__}', "",
             "[vehicle]", f"name = {_toml_value(vehicle or controller.model.name)}"]
    lines += [f"{key} = {_toml_value(value)}  # {IDENTITY_FIELDS[key]}" for key, value in identity.items()]
    lines += ["", "[gains]"]
    for gain in controller.gain_names:
        lines.append(f"{gain} = {_toml_value(getattr(controller, gain))}")
    if tuning:
        lines += ["", "[tuning]"] + [f"{key} = {_toml_value(value)}" for key, value in tuning.items()]
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    tmp.replace(path)
    return path


def vehicle_identity(model: QuadrotorParams) -> dict:
    """The parameters of :data:`IDENTITY_FIELDS` of ``model``, as floats and nested lists.

    Parameters
    ----------
    model : QuadrotorParams
    """
    return {key: np.asarray(getattr(model, key), dtype=float).tolist() for key in IDENTITY_FIELDS}


def load_gains(path, model: QuadrotorParams, *, allow_vehicle_mismatch: bool = False) -> QuadController:
    """Read a gains TOML file into a controller for ``model``.

    Parameters
    ----------
    path : str or Path
    model : QuadrotorParams
        The model the controller believes in (gains missing from the file take its defaults).
    allow_vehicle_mismatch : bool, optional
        Accept gains tuned for another vehicle, or for one the file does not record.

    Returns
    -------
    QuadController
        An instance of the class named by ``controller``.

    Raises
    ------
    FileFormatError
        When the file is missing, not TOML, of another format, or has an unknown key, controller
        or gain, or a gain of the wrong size or sign (the message names the file and the key).
    InvalidInput
        When the gains were tuned for another vehicle, or the file does not say for which, and
        ``allow_vehicle_mismatch`` is False.
    """
    data = _read_toml(path)
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise FileFormatError(path, f"unknown key {unknown[0]!r} (expected {', '.join(sorted(_TOP_KEYS))})")
    if data.get("format") not in (GAINS_FORMAT, _FORMAT_1):
        raise FileFormatError(path, f"format: expected {GAINS_FORMAT!r}, got {data.get('format')!r}")
    controller = _controller(path, data, model)
    if not allow_vehicle_mismatch:
        _check_vehicle(path, data, model)
    return controller


def _controller(path, data, model):
    try:
        cls = controller_class(data.get("controller"))
        gains = data.get("gains", {})
        if not isinstance(gains, dict):
            raise InvalidInput("gains: expected a table")
        for key in gains:
            if key not in cls.gain_names:
                raise InvalidInput(f"gains: unknown gain {key!r} for {cls.__name__} "
                                   f"(expected {', '.join(cls.gain_names)})")
        return cls(model, **gains)
    except InvalidInput as exc:
        raise FileFormatError(path, str(exc)) from None


def _check_vehicle(path, data, model):
    """Refuse gains tuned for another vehicle than ``model`` (or for one the file does not record)."""
    hint = "re-tune for it, or set allow_vehicle_mismatch = true in [controller]"
    recorded = data.get("vehicle")
    if data["format"] == _FORMAT_1 or not isinstance(recorded, dict):
        raise InvalidInput(f"{path}: does not record the vehicle the gains were tuned for ({data['format']}); {hint}")
    unknown = sorted(set(recorded) - set(IDENTITY_FIELDS) - {"name"})
    missing = sorted(set(IDENTITY_FIELDS) - set(recorded))
    if unknown or missing:
        what = f"unknown key {unknown[0]!r}" if unknown else f"missing {missing[0]!r}"
        raise FileFormatError(path, f"[vehicle]: {what}; expected name, {', '.join(IDENTITY_FIELDS)}")
    mine = vehicle_identity(model)
    for key, unit in IDENTITY_FIELDS.items():
        try:
            theirs = np.asarray(recorded[key], dtype=float)
        except (TypeError, ValueError):
            raise FileFormatError(path, f"[vehicle] {key}: expected numbers, got {recorded[key]!r}") from None
        ours = np.asarray(mine[key])
        if theirs.shape != ours.shape or not np.allclose(theirs, ours, rtol=_RTOL, atol=0.0):
            first = lambda v: f"{np.ravel(v)[0]:.4g}" if np.size(v) else "[]"  # noqa: E731
            raise InvalidInput(f"{path}: tuned for {recorded.get('name', 'another vehicle')} ({key} {first(theirs)} {unit}), "
                               f"not for this vehicle, {model.name} ({key} {first(ours)} {unit}); {hint}")


def _read_toml(path):
    from flatpilot.world.files import read_text

    text = read_text(path, "gains file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(path, f"not valid TOML ({exc})", line=getattr(exc, "lineno", None)) from None


def _toml_value(value) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    x = float(value)
    if not math.isfinite(x):
        raise InvalidInput(f"gains file: cannot write the non-finite number {x}")
    return repr(x)
