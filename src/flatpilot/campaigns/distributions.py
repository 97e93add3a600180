"""Distributions of what a campaign varies, as scenario files write them.

A value in a ``[sweep.vary]`` table is either a number (held constant) or a one-key table naming
the distribution and its parameters::

    wind_speed    = { uniform = [0.0, 6.0] }        # low, high
    mass_scale    = { normal = [1.0, 0.05] }         # mean, standard deviation
    gust_std      = { lognormal = [-1.0, 0.5] }      # mean and sigma of log(value)
    wind_heading  = { choice = [0.0, 1.5708] }       # one of the listed values, equally likely
    gain_scale    = 1.1                              # constant

Examples
--------
>>> import numpy as np
>>> d = parse_distribution("sweep.vary", "wind_speed", {"uniform": [0.0, 2.0]})
>>> float(d.sample(np.random.default_rng(0)))
1.2739...
>>> d.describe()
'uniform(0, 2)'
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput

__all__ = ["Distribution", "parse_distribution", "KINDS"]

#: Distribution names and how many parameters each takes (``None``: any number, at least one).
KINDS = {"constant": 1, "uniform": 2, "normal": 2, "lognormal": 2, "choice": None}


@dataclass(frozen=True)
class Distribution:
    """One varied quantity.

    Parameters
    ----------
    kind : {"constant", "uniform", "normal", "lognormal", "choice"}
        The family.
    params : tuple of float
        ``(value,)``, ``(low, high)``, ``(mean, std)``, ``(log_mean, log_std)`` or the choices.
    """

    kind: str
    params: tuple

    def quantile(self, u):
        """The values at uniform draws ``u`` in ``[0, 1)`` (inverse CDF), any shape.

        Parameters
        ----------
        u : array_like
            Uniform draws.
        """
        u = np.asarray(u, dtype=float)
        p = self.params
        if self.kind == "constant":
            return np.full(u.shape, p[0])
        if self.kind == "uniform":
            return p[0] + (p[1] - p[0]) * u
        if self.kind == "choice":
            return np.asarray(p)[np.minimum((u * len(p)).astype(np.int64), len(p) - 1)]
        from scipy.special import ndtri

        z = ndtri(np.clip(u, 1e-300, 1 - 1e-16))
        return p[0] + p[1] * z if self.kind == "normal" else np.exp(p[0] + p[1] * z)

    def sample(self, rng: np.random.Generator) -> float:
        """One draw from ``rng`` (one uniform, through :meth:`quantile`).

        Parameters
        ----------
        rng : numpy.random.Generator
            Where the draw comes from.
        """
        return float(self.quantile(rng.random()))

    @property
    def is_constant(self) -> bool:
        """Whether every draw gives the same value."""
        p = self.params
        if self.kind == "constant":
            return True
        if self.kind == "uniform":
            return p[0] == p[1]
        if self.kind in ("normal", "lognormal"):
            return p[1] == 0
        return len(set(p)) == 1

    def describe(self) -> str:
        """A short text, e.g. ``uniform(0, 2)``."""
        return f"{self.kind}({', '.join(f'{v:g}' for v in self.params)})"


def parse_distribution(where: str, key: str, value) -> Distribution:
    """A :class:`Distribution` from a TOML value, or :class:`InvalidInput` naming ``where.key``.

    Parameters
    ----------
    where : str
        The table (file and table name) for messages.
    key : str
        The varied quantity's name.
    value : float or dict
        A number, or a one-key table ``{kind = [params]}``.
    """
    name = f"{where}.{key}"
    if isinstance(value, bool):
        raise InvalidInput(f"{name}: expected a number or a distribution table, got {value!r}")
    if isinstance(value, (int, float)):
        return Distribution("constant", (_finite(name, value),))
    if not isinstance(value, dict) or len(value) != 1:
        raise InvalidInput(f"{name}: expected a number or a table with one of {sorted(KINDS)}, got {value!r}")
    (kind, params), = value.items()
    if kind not in KINDS:
        raise InvalidInput(f"{name}: unknown distribution {kind!r}; expected one of {sorted(KINDS)}")
    params = params if isinstance(params, list) else [params]
    count = KINDS[kind]
    if (count is not None and len(params) != count) or not params:
        raise InvalidInput(f"{name}: {kind} takes {count or 'at least one'} parameter(s), got {params!r}")
    values = tuple(_finite(name, v) for v in params)
    if kind == "uniform" and values[1] < values[0]:
        raise InvalidInput(f"{name}: uniform needs low <= high, got {list(values)}")
    if kind in ("normal", "lognormal") and values[1] < 0:
        raise InvalidInput(f"{name}: {kind} needs a non-negative spread, got {values[1]}")
    return Distribution(kind, values)


def _finite(name, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise InvalidInput(f"{name}: expected finite numbers, got {v!r}")
    return float(v)
