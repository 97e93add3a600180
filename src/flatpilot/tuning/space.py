"""The search space of a gain tuning: which gains move, their bounds, and the log-scale map.

Gains are positive and span decades (an attitude gain of hundreds beside a position gain of a
few), so the swarm searches ``z = ln(gain)``: one unit of ``z`` is the same relative change for
every gain. The decision vector lists the tuned gains in the controller's ``gain_names`` order: a scalar gain
is one entry; a per-axis gain is two, ``kp_position[xy]`` (x and y tied, as a symmetric
airframe wants, and as keeps the tuning from fitting one trajectory's axis) and
``kp_position[z]``, or three (``[0]``, ``[1]``, ``[2]``) with ``tie_xy=False``. Gains not tuned
keep the template's values.

Default bounds are ``[g / spread, g * spread]`` around each template gain ``g``.

Examples
--------
>>> import numpy as np
>>> from flatpilot.control import SE3Controller
>>> from flatpilot.vehicles import preset
>>> space = GainSpace.around(SE3Controller(preset("crazyflie")), names=["k_x", "k_v"], spread=2.0)
>>> space.labels
('k_x', 'k_v')
>>> gains = space.to_gains(space.to_position(space.template.gains_vector())[None, :])
>>> bool(np.allclose(gains[0], space.template.gains_vector()))
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.control import QuadController
from flatpilot.errors import InvalidInput, check_array, check_positive

__all__ = ["GainSpace"]


@dataclass(frozen=True, eq=False)
class GainSpace:
    """Tuned gains of a controller and their bounds (gain units).

    Parameters
    ----------
    template : QuadController
        Supplies the class, the model and the values of the gains not tuned.
    names : tuple of str
        Tuned gains, a subset of ``template.gain_names`` (kept in that order).
    lower, upper : numpy.ndarray, shape (D,)
        Bounds of every decision variable (gain units, ``0 < lower < upper``).
    tie_xy : bool
        One variable for the x and y components of each per-axis gain.
    """

    template: QuadController
    names: tuple
    lower: np.ndarray
    upper: np.ndarray
    tie_xy: bool = True

    @classmethod
    def around(cls, template: QuadController, names=None, bounds=None, spread: float = 4.0,
               tie_xy: bool = True) -> "GainSpace":
        """Build a space around ``template``'s gains.

        Parameters
        ----------
        template : QuadController
        names : sequence of str, optional
            Gains to tune (default: all of ``template.gain_names`` but those switched off, a
        ``zero_allowed`` gain at 0, unless ``bounds`` names them).
        bounds : dict, optional
            ``{name: (low, high)}`` in gain units, each a number or one per component; overrides
            the default ``[g / spread, g * spread]`` of that gain.
        spread : float
            Factor of the default bounds, > 1.
        tie_xy : bool
            Tie the x and y components of per-axis gains (their bounds are taken from x).

        Raises
        ------
        InvalidInput
            Unknown gain name, empty selection, non-positive or inverted bounds, ``spread <= 1``.
        """
        if not isinstance(template, QuadController):
            raise InvalidInput(f"controller: expected a QuadController, got {type(template).__name__}")
        chosen = _chosen_names(template, names, bounds)
        spread = check_positive("spread", spread)
        if spread <= 1.0:
            raise InvalidInput(f"spread: must be greater than 1, got {spread!r}")
        sizes = template.gain_sizes()
        lows, highs = [], []
        for name in chosen:
            g = np.ravel(np.asarray(getattr(template, name), dtype=float))
            low, high = (bounds or {}).get(name, (g / spread, g * spread))
            keep = _kept_components(sizes[name], tie_xy)
            lows.append(_bound(f"bounds[{name!r}] low", low, sizes[name])[keep])
            highs.append(_bound(f"bounds[{name!r}] high", high, sizes[name])[keep])
        lower, upper = np.concatenate(lows), np.concatenate(highs)
        bad = np.flatnonzero(~(lower < upper))
        if bad.size:
            label = _labels(chosen, sizes, tie_xy)[bad[0]]
            raise InvalidInput(f"bounds: {label} has low {float(lower[bad[0]])!r} >= high {float(upper[bad[0]])!r}")
        return cls(template, chosen, lower, upper, bool(tie_xy))

    @property
    def labels(self) -> tuple:
        """Name of each decision variable, e.g. ``kp_position[xy]``; length D."""
        return _labels(self.names, self.template.gain_sizes(), self.tie_xy)

    @property
    def dimensions(self) -> int:
        """Number of decision variables ``D``."""
        return self.lower.size

    def search_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds in the search coordinates ``z = ln(gain)``, two arrays of shape (D,)."""
        return np.log(self.lower), np.log(self.upper)

    def to_gains(self, positions) -> np.ndarray:
        """Full gain vectors ``(P, G)`` (template layout) of search positions ``(P, D)``."""
        z = check_array("positions", positions, shape=(None, self.dimensions))
        gains = np.tile(self.template.gains_vector(), (z.shape[0], 1))
        columns, variables = self._columns()
        gains[:, columns] = np.exp(z[:, variables])
        return gains

    def to_position(self, gains) -> np.ndarray:
        """Search position ``(D,)`` of a full gain vector ``(G,)``, clipped into the bounds."""
        g = check_array("gains", gains, shape=(self.template.gains_vector().size,))
        lo, hi = self.search_bounds()
        columns, variables = self._columns()
        first = np.unique(variables, return_index=True)[1]
        return np.clip(np.log(g[columns[first]]), lo, hi)

    def controller(self, gains) -> QuadController:
        """The template with the full gain vector ``gains`` (G,)."""
        return self.template.with_gains_vector(gains)

    def _columns(self):
        """Tuned gain-vector columns and the decision variable that sets each, two int arrays."""
        sizes = self.template.gain_sizes()
        starts = np.cumsum([0] + [sizes[n] for n in self.template.gain_names])
        where = dict(zip(self.template.gain_names, starts))
        columns, variables, var = [], [], 0
        for name in self.names:
            tied = self.tie_xy and sizes[name] == 3
            for i in range(sizes[name]):
                columns.append(where[name] + i)
                variables.append(var + ((0, 0, 1)[i] if tied else i))
            var += len(_kept_components(sizes[name], self.tie_xy))
        return np.array(columns), np.array(variables)


def _chosen_names(template, names, bounds):
    """The tuned gains in ``gain_names`` order; by default every gain that is not switched off (0)."""
    known = template.gain_names
    off = {n for n in template.zero_allowed if not np.any(np.asarray(getattr(template, n)) > 0)}
    chosen = tuple(n for n in known if n not in off or n in (bounds or {})) if names is None else tuple(names)
    if not chosen:
        raise InvalidInput("gains: no gain selected for tuning")
    for name in list(chosen) + list(bounds or {}):
        if name not in known:
            raise InvalidInput(f"gains: unknown gain {name!r} for {type(template).__name__} "
                               f"(expected {', '.join(known)})")
    for name in chosen:
        if name in off and name not in (bounds or {}):
            raise InvalidInput(f"gains: {name} is 0 (off) in {type(template).__name__}; tune it with bounds for it")
    return tuple(n for n in known if n in chosen)


def _bound(name, value, size):
    b = check_array(name, value)
    if b.ndim == 0:
        b = np.full(size, float(b))
    if b.shape != (size,):
        raise InvalidInput(f"{name}: expected a number or {size} numbers, got shape {b.shape}")
    if np.any(b <= 0):
        raise InvalidInput(f"{name}: gains are positive; bounds must be > 0, got {b.tolist()}")
    return b


def _kept_components(size, tie_xy):
    """Components of a gain that are decision variables (x stands for y when tied)."""
    return [0, 2] if tie_xy and size == 3 else list(range(size))


def _labels(names, sizes, tie_xy):
    out = []
    for n in names:
        if sizes[n] == 1:
            out.append(n)
        elif tie_xy and sizes[n] == 3:
            out += [f"{n}[xy]", f"{n}[z]"]
        else:
            out += [f"{n}[{i}]" for i in range(sizes[n])]
    return tuple(out)
