"""The quadrotor controller contract (see ``docs/develop.md``).

A controller maps a state ``(13,)`` and a flat reference ``(18,)`` to a wrench
``[F, Mx, My, Mz]`` and reports the attitude error function ``Psi``: a row of 5 numbers.
Each controller class has a compiled kernel, registered under its ``kind`` in
:mod:`flatpilot.control.dispatch` (the simulator's compiled closed loop is specialized per kind), and a
batched Python entry point :meth:`QuadController.wrench`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.vehicles.layout import CONTROL_OUT_DIM, FLAT_DIM, STATE_DIM
from flatpilot.vehicles.params import QuadrotorParams
from flatpilot.vehicles.quadrotor import pack_plant

__all__ = ["QuadController", "CONTROL_OUT_DIM"]


@dataclass(frozen=True, eq=False)
class QuadController:
    """Base of the quadrotor controllers.

    Subclasses define ``kind`` (the registered name of their compiled kernel,
    :func:`flatpilot.control.dispatch.register_controller`), ``gain_names`` (the order of
    :meth:`gains_vector`), ``gain_length`` (1 for scalar gains, 3 for per-axis gains), ``needs``
    (the highest reference derivative they use: 2 for acceleration, 4 for snap), the gain fields
    themselves, optionally ``zero_allowed`` (gains that may be 0, meaning the term is off, such
    as an integral gain) and :meth:`default_gains` for gains left ``None``.

    Parameters
    ----------
    model : QuadrotorParams
        What the controller believes about the vehicle (mass, inertia, gravity); it may differ from
        the simulated plant to study model mismatch.
    """

    model: QuadrotorParams
    kind: ClassVar[str] = ""
    gain_names: ClassVar[tuple[str, ...]] = ()
    gain_length: ClassVar[int] = 3
    needs: ClassVar[int] = 2
    zero_allowed: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        if not isinstance(self.model, QuadrotorParams):
            raise InvalidInput(f"model: expected QuadrotorParams, got {type(self.model).__name__}")
        self._fill_and_shape_gains()
        for name in self.gain_names:
            g = check_array(name, getattr(self, name))
            self._check_sign(name, g)
            object.__setattr__(self, name, g if g.ndim else float(g))

    def _check_sign(self, name, g) -> None:
        """Refuse gain ``name``'s values ``g`` unless all positive (zero allowed for ``zero_allowed``)."""
        allowed = name in self.zero_allowed
        if np.any(g < 0) if allowed else np.any(g <= 0):
            what = "must be zero (off) or positive" if allowed else "must be positive"
            raise InvalidInput(f"{name}: gains {what}, got {np.asarray(g).tolist()}")

    def gains_vector(self) -> np.ndarray:
        """The gains flattened in ``gain_names`` order, shape (G,)."""
        return np.concatenate([np.ravel(np.asarray(getattr(self, n), dtype=float)) for n in self.gain_names])

    @staticmethod
    def default_gains(model: QuadrotorParams) -> dict:
        """Gains for ``model`` used where a gain field is ``None`` (none by default)."""
        return {}

    def _fill_and_shape_gains(self) -> None:
        """Fill unset gains from :meth:`default_gains`; a scalar fills every axis of a per-axis gain.

        Raises
        ------
        InvalidInput
            Naming the gain, when it is missing, not finite, or of the wrong shape.
        """
        fill = self.default_gains(self.model)
        for name, size in self.gain_sizes().items():
            value = getattr(self, name)
            if value is None:
                value = fill.get(name)
            if value is None:
                raise InvalidInput(f"{name}: gain required")
            g = check_array(name, value)
            if size == 1 and g.ndim != 0:
                raise InvalidInput(f"{name}: expected a scalar gain, got shape {g.shape}")
            if size > 1:
                if g.ndim == 0:
                    g = np.full(size, float(g))
                elif g.shape != (size,):
                    raise InvalidInput(f"{name}: expected a scalar or shape ({size},), got shape {g.shape}")
            object.__setattr__(self, name, float(g) if g.ndim == 0 else g.copy())

    @classmethod
    def gain_sizes(cls) -> dict[str, int]:
        """Length of each gain in :meth:`gains_vector` (1 for a scalar, 3 for a per-axis gain)."""
        return {name: cls.gain_length for name in cls.gain_names}

    def check_reference(self, reference) -> None:
        """Raise :class:`~flatpilot.errors.InvalidInput` when ``reference`` lacks a derivative this controller needs."""
        from flatpilot.control.dispatch import check_reference

        check_reference(self, reference)

    def check_gain_rows(self, rows) -> np.ndarray:
        """Gain vectors laid out as :meth:`gains_vector`, one per row, checked as the constructor checks one.

        Parameters
        ----------
        rows : array_like, shape (N, G)
            Gain vectors (``G`` entries each, :meth:`gain_sizes` per name).

        Returns
        -------
        numpy.ndarray, shape (N, G)
            The rows as a C-contiguous float array.

        Raises
        ------
        InvalidInput
            For a wrong shape, a non-finite entry, or a gain that is not positive (zero allowed
            for the names in ``zero_allowed``), naming the gain and giving the first bad row.
        """
        sizes = self.gain_sizes()
        rows = check_array("gains", rows, shape=(None, sum(sizes.values())))
        i = 0
        for name in self.gain_names:
            for row in rows[:, i:i + sizes[name]]:
                self._check_sign(name, row)
            i += sizes[name]
        return np.ascontiguousarray(rows)

    def with_gains_vector(self, vector) -> "QuadController":
        """A copy with gains taken from a vector laid out as :meth:`gains_vector`."""
        v = check_array("gains", vector, ndim=1)
        sizes = self.gain_sizes()
        total = sum(sizes.values())
        if v.size != total:
            raise InvalidInput(f"gains: expected {total} values ({', '.join(sizes)}), got {v.size}")
        changes, i = {}, 0
        for name in self.gain_names:
            n = sizes[name]
            changes[name] = v[i] if n == 1 else v[i:i + n].copy()
            i += n
        import dataclasses

        return dataclasses.replace(self, **changes)

    def loop_gains(self) -> np.ndarray:
        """Stiffness and damping ``[a, b]`` (1/s^2, 1/s) of each linearized feedback loop, shape (L, 2).

        Each loop is ``e'' = -a e - b e'`` about hover (:mod:`flatpilot.sim.stability` bounds the
        step with them). Per-axis gains in acceleration units, as the position and attitude
        gains of :class:`~flatpilot.control.HoverPD` and :class:`~flatpilot.control.SO3Controller`
        (``kp_position``, ``kd_position``, ``kp_attitude``, ``kd_attitude``); none for a controller
        without them unless it overrides this method.
        """
        names = ("kp_position", "kd_position", "kp_attitude", "kd_attitude")
        if not all(hasattr(self, name) for name in names):
            return np.zeros((0, 2))
        rows = [(getattr(self, f"kp_{loop}"), getattr(self, f"kd_{loop}")) for loop in ("position", "attitude")]
        return np.concatenate([np.stack(np.broadcast_arrays(kp, kd), axis=-1).reshape(-1, 2) for kp, kd in rows])

    def unstable_reason(self):
        """Why these gains make a loop unstable in continuous time, or ``None`` (none known by default).

        ``simulate``'s step check and the scenario checks refuse a controller that gives a reason.
        """
        return None

    def packed_model(self) -> np.ndarray:
        """The controller's model packed for the compiled kernels, shape (PLANT_DIM,)."""
        return pack_plant(self.model)

    def wrench(self, states, refs) -> np.ndarray:
        """Batched control law.

        Parameters
        ----------
        states : array_like, shape (N, 13) or (13,)
        refs : array_like, shape (N, 18) or (18,)
            Flat references (broadcast against ``states``).

        Returns
        -------
        numpy.ndarray, shape (N, 5) or (5,)
            ``[F, Mx, My, Mz, Psi]`` per vehicle (N, N m, dimensionless).
        """
        from flatpilot.control.dispatch import controller_batch, controller_kind, specialized

        x = check_array("states", states)
        single = x.ndim == 1
        x = np.atleast_2d(x)
        if x.shape[1] < STATE_DIM:
            raise InvalidInput(f"states: expected last dimension {STATE_DIM}, got {x.shape}")
        r = check_array("refs", refs)
        if r.shape[-1] != FLAT_DIM:
            raise InvalidInput(f"refs: expected last dimension {FLAT_DIM}, got {r.shape}")
        r = np.ascontiguousarray(np.broadcast_to(r, (x.shape[0], FLAT_DIM)))
        n = x.shape[0]
        gains = np.ascontiguousarray(np.broadcast_to(self.gains_vector(), (n, self.gains_vector().size)))
        models = np.ascontiguousarray(np.broadcast_to(self.packed_model(), (n, self.packed_model().size)))
        out = np.empty((n, CONTROL_OUT_DIM))
        specialized(controller_batch, (controller_kind(self).key,), np.ascontiguousarray(x[:, :STATE_DIM]), r, gains,
                    models, out)
        return out[0] if single else out
