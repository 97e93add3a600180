"""Quadrotor parameter sets: frozen, validated, every value with its unit and source.

Examples
--------
>>> from flatpilot.vehicles import preset
>>> p = preset("crazyflie")
>>> round(p.mass * p.gravity, 4)        # weight, N
0.2943
>>> round(p.thrust_to_weight, 2)
1.95
>>> p.frame, p.arm_length, p.motor_time_constant       # RotorPy's Crazyflie set
('x', 0.043, 0.072)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flatpilot.errors import FileFormatError, InvalidInput, check_array, check_positive

__all__ = ["QuadrotorParams", "preset", "preset_names", "load_params"]

_FRAMES = ("+", "x")
#: The per-rotor aerodynamic coefficients (they act through the rotor speeds).
_ROTOR_AERO = ("rotor_drag_coefficient", "induced_inflow_coefficient", "translational_lift_coefficient",
               "flapping_coefficient")


@dataclass(frozen=True, eq=False)
class QuadrotorParams:
    """Physical parameters of a 3-D quadrotor.

    Parameters
    ----------
    name : str
        Short identifier.
    mass : float
        Total mass (kg).
    inertia : array_like, shape (3, 3)
        Inertia about the centre of mass in the body frame (kg m^2); symmetric positive-definite.
    arm_length : float
        Distance from the centre of mass to each rotor axis (m).
    torque_coefficient : float
        Rotor drag torque per newton of thrust, ``c_tau_f`` (m): yaw moment ``c (f1 - f2 + f3 - f4)``.
    rotor_thrust_min, rotor_thrust_max : float
        Limits of each rotor's thrust (N), ``0 <= min < max``.
    frame : {"+", "x"}
        ``+``: rotor 1 on body +x, 2 on +y, 3 on -x, 4 on -y (the source documents' numbering),
        ``M = [d (f2 - f4), d (f3 - f1), c (f1 - f2 + f3 - f4)]``. ``x``: rotor 1 front-left
        (+x, +y), 2 front-right (+x, -y), 3 rear-right, 4 rear-left, each at 45 degrees, same spin
        directions (1 and 3 produce +z reaction torque per unit ``c``).
    k_thrust : float or None
        Rotor thrust per squared speed (N/(rad/s)^2), needed for rotor speeds and motor dynamics.
    rotor_speed_min, rotor_speed_max : float or None
        Rotor speed limits (rad/s), when ``k_thrust`` is known.
    motor_time_constant : float or None
        First-order rotor-speed lag (s); used when motor dynamics are switched on.
    drag_coefficients : array_like, shape (3,)
        Linear body-frame aerodynamic drag (N s/m) on the airspeed ``v - v_wind``; zero by default.
    parasitic_drag : array_like, shape (3,)
        Quadratic body-frame parasitic drag ``c_D`` (N/(m/s)^2): ``D = -|v_a| diag(c_D) v_a`` at the
        centre of mass, ``v_a`` the body-frame airspeed.
    rotor_drag_coefficient : float
        In-plane rotor drag ``k_d`` (N/((rad/s)(m/s))): rotor ``i`` at speed ``w_i`` whose hub
        moves through the air at ``u_i`` (body frame) feels ``H_i = -w_i [k_d u_x, k_d u_y, k_z u_z]``
        at its hub, so the drag also makes a moment ``r_i x H_i``.
    induced_inflow_coefficient : float
        ``k_z`` of ``H_i`` along the rotor axis (N/((rad/s)(m/s))).
    translational_lift_coefficient : float
        ``k_h`` (N/(m/s)^2): extra thrust ``k_h (u_x^2 + u_y^2)`` of a rotor in edgewise flow.
    flapping_coefficient : float
        ``k_flap`` (N m/((rad/s)(m/s))): blade-flapping moment ``-k_flap w_i (u_i x e3)`` per rotor.
    gravity : float
        Gravitational acceleration (m/s^2), 9.81 unless the source says otherwise.
    source : str
        Where the numbers come from.
    """

    name: str
    mass: float
    inertia: np.ndarray
    arm_length: float
    torque_coefficient: float
    rotor_thrust_min: float
    rotor_thrust_max: float
    frame: str = "+"
    k_thrust: float | None = None
    rotor_speed_min: float | None = None
    rotor_speed_max: float | None = None
    motor_time_constant: float | None = None
    drag_coefficients: np.ndarray = field(default_factory=lambda: np.zeros(3))
    parasitic_drag: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotor_drag_coefficient: float = 0.0
    induced_inflow_coefficient: float = 0.0
    translational_lift_coefficient: float = 0.0
    flapping_coefficient: float = 0.0
    gravity: float = 9.81
    source: str = ""

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("mass", check_positive("mass", self.mass))
        set_("arm_length", check_positive("arm_length", self.arm_length))
        set_("torque_coefficient", check_positive("torque_coefficient", self.torque_coefficient))
        set_("gravity", check_positive("gravity", self.gravity))
        J = check_array("inertia", self.inertia, shape=(3, 3)).copy()
        if not np.allclose(J, J.T, rtol=0, atol=1e-12 * np.abs(J).max()):
            raise InvalidInput(f"inertia: must be symmetric, got {J.tolist()}")
        if np.linalg.eigvalsh(J).min() <= 0:
            raise InvalidInput(f"inertia: must be positive-definite, eigenvalues {np.linalg.eigvalsh(J).tolist()}")
        J.flags.writeable = False
        set_("inertia", J)
        fmin = check_positive("rotor_thrust_min", self.rotor_thrust_min, allow_zero=True)
        fmax = check_positive("rotor_thrust_max", self.rotor_thrust_max)
        if fmax <= fmin:
            raise InvalidInput(f"rotor_thrust_max: must exceed rotor_thrust_min ({fmax} <= {fmin})")
        set_("rotor_thrust_min", fmin)
        set_("rotor_thrust_max", fmax)
        if self.frame not in _FRAMES:
            raise InvalidInput(f"frame: expected one of {_FRAMES}, got {self.frame!r}")
        for key in ("k_thrust", "rotor_speed_max", "motor_time_constant"):
            if getattr(self, key) is not None:
                set_(key, check_positive(key, getattr(self, key)))
        if self.rotor_speed_min is not None:
            set_("rotor_speed_min", check_positive("rotor_speed_min", self.rotor_speed_min, allow_zero=True))
        if (self.rotor_speed_min is None) != (self.rotor_speed_max is None):
            raise InvalidInput("rotor_speed_min, rotor_speed_max: give both or neither")
        if self.rotor_speed_max is not None and self.rotor_speed_max <= self.rotor_speed_min:
            raise InvalidInput("rotor_speed_max: must exceed rotor_speed_min")
        for key in ("drag_coefficients", "parasitic_drag"):
            drag = check_array(key, getattr(self, key), shape=(3,)).copy()
            if np.any(drag < 0):
                raise InvalidInput(f"{key}: must be non-negative, got {drag.tolist()}")
            drag.flags.writeable = False
            set_(key, drag)
        for key in _ROTOR_AERO:
            set_(key, check_positive(key, getattr(self, key), allow_zero=True))
        if self.has_rotor_aerodynamics and self.k_thrust is None:
            raise InvalidInput("k_thrust: needed for the rotor speeds that rotor drag, inflow, lift and flapping scale with")
        if 4 * fmax <= self.mass * self.gravity:
            raise InvalidInput(
                f"rotor_thrust_max: four rotors ({4 * fmax:.4g} N) cannot lift the weight ({self.mass * self.gravity:.4g} N)"
            )

    # ---- derived quantities -------------------------------------------------------------------
    @property
    def has_rotor_aerodynamics(self) -> bool:
        """Whether any per-rotor aerodynamic coefficient is non-zero."""
        return any(getattr(self, key) > 0 for key in _ROTOR_AERO)

    @property
    def has_aerodynamics(self) -> bool:
        """Whether any aerodynamic effect beyond thrust and yaw torque is modelled (so wind acts)."""
        return (self.has_rotor_aerodynamics or bool(np.any(self.parasitic_drag > 0))
                or bool(np.any(self.drag_coefficients > 0)))

    @property
    def weight(self) -> float:
        """``m g`` (N)."""
        return self.mass * self.gravity

    @property
    def hover_thrust(self) -> float:
        """Per-rotor thrust at hover (N)."""
        return self.weight / 4.0

    @property
    def thrust_to_weight(self) -> float:
        """Maximum total thrust over weight (dimensionless)."""
        return 4.0 * self.rotor_thrust_max / self.weight

    @property
    def rotor_positions(self) -> np.ndarray:
        """Rotor hub positions in the body frame, shape (4, 3) (m)."""
        d = self.arm_length
        if self.frame == "+":
            xy = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=float) * d
        else:
            xy = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float) * d / np.sqrt(2.0)
        return np.column_stack([xy, np.zeros(4)])

    @property
    def rotor_directions(self) -> np.ndarray:
        """Sign of each rotor's reaction yaw torque per unit thrust, shape (4,)."""
        return np.array([1.0, -1.0, 1.0, -1.0])

    @property
    def mixing_matrix(self) -> np.ndarray:
        """``A`` with ``[F, Mx, My, Mz] = A @ [f1, f2, f3, f4]``, shape (4, 4)."""
        r = self.rotor_positions
        A = np.vstack([np.ones(4), r[:, 1], -r[:, 0], self.torque_coefficient * self.rotor_directions])
        A.flags.writeable = False
        return A

    def without_aerodynamics(self) -> "QuadrotorParams":
        """A copy with every drag, inflow, lift and flapping coefficient zero: the rigid body alone."""
        return self.replace(drag_coefficients=np.zeros(3), parasitic_drag=np.zeros(3),
                            **{key: 0.0 for key in _ROTOR_AERO})

    def replace(self, **changes) -> "QuadrotorParams":
        """A copy with some fields changed (validated again), e.g. for mass mismatch studies."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain-Python dictionary (TOML/JSON friendly); ``None`` fields are left out."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    @classmethod
    def from_dict(cls, data: dict, *, where: str = "params") -> "QuadrotorParams":
        """Build from a dictionary; unknown keys raise :class:`InvalidInput` naming the key.

        A ``preset = "NAME"`` entry starts from that preset and overrides the other keys.
        """
        data = dict(data)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known - {"preset"})
        if unknown:
            raise InvalidInput(f"{where}: unknown key {unknown[0]!r}; expected one of {sorted(known | {'preset'})}")
        base = data.pop("preset", None)
        if base is not None:
            return preset(base).replace(**data)
        missing = [f.name for f in dataclasses.fields(cls)
                   if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING and f.name not in data]
        if missing:
            raise InvalidInput(f"{where}: missing key {missing[0]!r}")
        return cls(**data)


def _crazyflie() -> QuadrotorParams:
    k, w_max = 2.3e-8, 2500.0
    return QuadrotorParams(
        name="crazyflie", mass=0.030, inertia=np.diag([1.43e-5, 1.43e-5, 2.89e-5]), arm_length=0.043,
        torque_coefficient=7.8e-10 / k, rotor_thrust_min=0.0, rotor_thrust_max=k * w_max**2,
        frame="x", k_thrust=k, rotor_speed_min=0.0, rotor_speed_max=w_max, motor_time_constant=0.072,
        rotor_drag_coefficient=10.2506e-07, induced_inflow_coefficient=7.553e-07,
        source="RotorPy 3.0 crazyflie_params.py, every value: x frame, arm 0.043 m, k_eta 2.3e-8, "
               "k_m 7.8e-10 (c_tau_f = k_m / k_eta), rotor speeds 0..2500 rad/s, tau_m 0.072 s, rotor "
               "drag k_d 1.02506e-6 and induced inflow k_z 7.553e-7 (Forster 2015 system "
               "identification, as RotorPy cites), no parasitic drag, no translational lift or flapping.",
    )


# Vehicles without a published rotor model take the Hummingbird's (RotorPy's AscTec set) under geometric
# similarity, rotor radius proportional to arm length d: k_thrust ~ d^4 (thrust ~ rho R^4 w^2), rotor drag
# and inflow ~ d^3 (H ~ rho R^3 w u), translational lift and parasitic drag ~ d^2 (areas).
_HB_ARM = 0.17
_HB = dict(k_thrust=5.57e-06, rotor_drag_coefficient=1.19e-04, induced_inflow_coefficient=2.32e-04,
           translational_lift_coefficient=3.39e-3, parasitic_drag=(0.5e-2, 0.5e-2, 1e-2))
_HB_POWERS = dict(k_thrust=4, rotor_drag_coefficient=3, induced_inflow_coefficient=3,
                  translational_lift_coefficient=2, parasitic_drag=2)
_SCALED = ("rotor model (k_thrust, rotor drag k_d, inflow k_z, translational lift k_h, parasitic drag c_D) "
           "scaled from the RotorPy Hummingbird set by geometric similarity with rotor radius ~ arm length: "
           "k_thrust ~ d^4, k_d and k_z ~ d^3, k_h and c_D ~ d^2; rotor speed limits from the thrust limits.")


def _scaled_rotor_model(arm_length, rotor_thrust_max):
    """The Hummingbird's rotor model scaled to ``arm_length`` (see ``_SCALED``), as keyword arguments."""
    out = {}
    for key, value in _HB.items():
        out[key] = np.asarray(value) * (arm_length / _HB_ARM) ** _HB_POWERS[key]
        if out[key].ndim == 0:
            out[key] = float(out[key])
    out["rotor_speed_min"] = 0.0
    out["rotor_speed_max"] = float(np.sqrt(rotor_thrust_max / out["k_thrust"]))
    return out


def _hector() -> QuadrotorParams:
    m, g, d = 1.477, 9.81, 0.263
    f_max = 2.0 * m * g / 4.0
    return QuadrotorParams(
        name="hector", mass=m, inertia=np.diag([0.0115, 0.0115, 0.0218]), arm_length=d,
        torque_coefficient=8e-4, rotor_thrust_min=0.0, rotor_thrust_max=f_max, frame="+",
        **_scaled_rotor_model(d, f_max),
        source="Seed 003 (hector_quadrotor as used in its slides). The hector_quadrotor package files "
               "themselves give Ixx = Iyy = 0.01152 kg m^2 and an arm of 0.275 m. The thrust limit "
               "is an assumed thrust-to-weight ratio of 2 (no source gives the rotor limit). " + _SCALED,
    )


def _lee2010() -> QuadrotorParams:
    m, g, d = 4.34, 9.81, 0.315
    f_max = 2.0 * m * g / 4.0
    return QuadrotorParams(
        name="lee2010", mass=m, inertia=np.diag([0.0820, 0.0845, 0.1377]), arm_length=d,
        torque_coefficient=8.004e-4, rotor_thrust_min=0.0, rotor_thrust_max=f_max, frame="+",
        **_scaled_rotor_model(d, f_max),
        source="Lee, Leok & McClamroch, CDC 2010, numerical example (mass, inertia, arm, c_tau_f; gains "
               "k_x = 16 m, k_v = 5.6 m, k_R = 8.81, k_Omega = 2.54 in flatpilot.control.se3.LEE2010_GAINS). "
               "The paper's simulation has no rotor limits and no aerodynamics; the limit here is an "
               "assumed thrust-to-weight ratio of 2. " + _SCALED,
    )


def _hummingbird() -> QuadrotorParams:
    k, w_min, w_max = 5.57e-06, 0.0, 1500.0
    return QuadrotorParams(
        name="hummingbird", mass=0.500, inertia=np.diag([3.65e-3, 3.68e-3, 7.03e-3]), arm_length=0.17,
        torque_coefficient=1.36e-07 / k, rotor_thrust_min=k * w_min**2, rotor_thrust_max=k * w_max**2,
        frame="x", k_thrust=k, rotor_speed_min=w_min, rotor_speed_max=w_max, motor_time_constant=0.005,
        parasitic_drag=np.array([0.5e-2, 0.5e-2, 1e-2]), rotor_drag_coefficient=1.19e-04,
        induced_inflow_coefficient=2.32e-04, translational_lift_coefficient=3.39e-3,
        source="RotorPy 3.0 hummingbird_params.py (AscTec Hummingbird), every value: k_eta, k_m, rotor "
               "speeds 0..1500 rad/s, tau_m 0.005 s, c_tau_f = k_m / k_eta; parasitic drag c_D = "
               "(0.5e-2, 0.5e-2, 1e-2), rotor drag k_d 1.19e-4, inflow k_z 2.32e-4, translational lift "
               "k_h 3.39e-3, no flapping.",
    )


def _nanoplus() -> QuadrotorParams:
    m, g, d = 0.18, 9.81, 0.086
    f_max = 2.0 * m * g / 4.0
    return QuadrotorParams(
        name="nanoplus", mass=m, inertia=np.array([[2.5e-4, 0, 2.55e-6], [0, 2.32e-4, 0], [2.55e-6, 0, 3.738e-4]]),
        arm_length=d, torque_coefficient=7.8e-10 / 2.3e-8, rotor_thrust_min=0.0,
        rotor_thrust_max=f_max, frame="+", **_scaled_rotor_model(d, f_max),
        source="Coursera Aerial Robotics sys_params.m (mass, arm, inertia with its Ixz term, total "
               "thrust 0..2 m g). The course commands thrust and moments directly and gives no "
               "torque coefficient: the Crazyflie's k_m / k_eta (RotorPy) is assumed for yaw mixing. "
               + _SCALED,
    )


_PRESETS = {"crazyflie": _crazyflie, "hector": _hector, "lee2010": _lee2010,
            "hummingbird": _hummingbird, "nanoplus": _nanoplus}


def preset_names() -> list[str]:
    """Names accepted by :func:`preset`."""
    return sorted(_PRESETS)


def preset(name: str) -> QuadrotorParams:
    """A built-in parameter set by name (see :func:`preset_names`).

    Raises
    ------
    InvalidInput
        For an unknown name (the message lists the known ones).
    """
    try:
        return _PRESETS[name]()
    except (KeyError, TypeError):
        raise InvalidInput(f"vehicle preset: unknown name {name!r}; expected one of {preset_names()}") from None


def load_params(path) -> QuadrotorParams:
    """Read a parameter set from a TOML file (keys as :class:`QuadrotorParams`, optional ``preset``).

    Raises
    ------
    FileFormatError
        When the file is not valid TOML.
    InvalidInput
        For unknown keys or invalid values (the message names the file and key).
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise InvalidInput(f"{path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(path, f"invalid TOML ({exc})", getattr(exc, "lineno", None)) from None
    return QuadrotorParams.from_dict(data, where=str(path))
