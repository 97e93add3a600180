"""Campaign files: which scenario, how many runs, what varies and how.

A campaign is a TOML file with one ``[sweep]`` table (``flatpilot sweep FILE``)::

    [sweep]
    scenario = "rubble"          # a built-in scenario or a scenario file (relative to this file)
    runs = 1000
    seed = 7
    keep_worst = 5               # runs whose full flights are kept for the report's viewer

    [sweep.vary]                 # any of VARIABLES; see flatpilot.campaigns.distributions
    wind_speed = { uniform = [0.0, 4.0] }
    wind_heading = { uniform = [0.0, 6.283185] }
    mass_scale = { normal = [1.0, 0.05] }

Naming a scenario instead (``flatpilot sweep rubble``) varies :data:`DEFAULT_VARY`. Every run
is a pure function of ``(seed, run index)``: variable ``k`` of :data:`VARIABLES` takes the
uniform draw ``index % 1024`` of a generator seeded by
``numpy.random.SeedSequence([seed, k, index // 1024])`` through its distribution's inverse CDF
(so varying one more quantity does not change the draws of the others, and a block of runs is
drawn at once), and a run replays alone (``flatpilot fly --replay``), on any executor.

Examples
--------
>>> spec = parse_campaign('[sweep]\\nscenario = "rubble"\\nruns = 10\\n[sweep.vary]\\nmass_scale = 1.1', "c.toml")
>>> spec.runs, spec.scenario, spec.vary["mass_scale"].describe()
(10, 'rubble', 'constant(1.1)')
>>> run_parameters(spec, 3)["mass_scale"]
1.1
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flatpilot.campaigns.distributions import Distribution, parse_distribution
from flatpilot.errors import FileFormatError, InvalidInput

__all__ = ["VARIABLES", "DEFAULT_VARY", "CampaignSpec", "parse_campaign", "load_campaign", "default_campaign",
           "run_table", "run_parameters"]

#: What a campaign can vary: name -> (unit, meaning, value when not varied).
VARIABLES = {
    "wind_speed": ("m/s", "mean horizontal wind speed", 0.0),
    "wind_heading": ("rad", "direction the wind blows toward, from world x", 0.0),
    "gust_std": ("m/s", "gust standard deviation per axis (Gauss-Markov, 1 s)", 0.0),
    "mass_scale": ("-", "plant mass over the controller's model", 1.0),
    "inertia_scale": ("-", "plant inertia over the controller's model", 1.0),
    "position_noise": ("m", "position sensor noise standard deviation", 0.0),
    "velocity_noise": ("m/s", "velocity sensor noise standard deviation", 0.0),
    "attitude_noise": ("rad", "attitude sensor noise standard deviation", 0.0),
    "rate_noise": ("rad/s", "body-rate sensor noise standard deviation", 0.0),
    "start_offset": ("m", "initial position error, each axis (the plan is unchanged)", 0.0),
    "gain_scale": ("-", "factor on every controller gain", 1.0),
}

_NON_NEGATIVE = ("wind_speed", "gust_std", "position_noise", "velocity_noise", "attitude_noise", "rate_noise")
_POSITIVE = ("mass_scale", "inertia_scale", "gain_scale")

#: What ``flatpilot sweep SCENARIO`` varies without a campaign file.
DEFAULT_VARY = {
    "wind_speed": Distribution("uniform", (0.0, 3.0)),
    "wind_heading": Distribution("uniform", (0.0, 2 * np.pi)),
    "gust_std": Distribution("uniform", (0.0, 0.5)),
    "mass_scale": Distribution("normal", (1.0, 0.05)),
    "inertia_scale": Distribution("normal", (1.0, 0.1)),
    "position_noise": Distribution("uniform", (0.0, 0.005)),
    "start_offset": Distribution("normal", (0.0, 0.02)),
}


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign.

    Parameters
    ----------
    scenario : str
        Built-in scenario name or scenario file path.
    runs : int
        Number of runs, positive.
    seed : int
        Campaign seed, non-negative.
    vary : dict of str to Distribution
        Varied variables (names from :data:`VARIABLES`).
    keep_worst : int
        Runs whose full flights the report keeps.
    source : str
        Where the campaign came from, for messages.
    """

    scenario: str
    runs: int = 100
    seed: int = 0
    vary: dict = field(default_factory=dict)
    keep_worst: int = 5
    source: str = "<campaign>"

    def replace(self, **changes) -> "CampaignSpec":
        """A copy with some fields changed (``runs``, ``seed`` from the command line)."""
        data = {**self.__dict__, **changes}
        return CampaignSpec(**data)

    def to_dict(self) -> dict:
        """JSON-friendly form (what the report's ``summary.json`` records to replay runs)."""
        return {"scenario": self.scenario, "runs": self.runs, "seed": self.seed, "keep_worst": self.keep_worst,
                "vary": {k: {d.kind: list(d.params)} for k, d in self.vary.items()}}

    @classmethod
    def from_dict(cls, data: dict, source: str = "<campaign>") -> "CampaignSpec":
        """Inverse of :meth:`to_dict` (validated as a file would be)."""
        return _build(data, source, base=None)


def _check_count(where, key, value, minimum):
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InvalidInput(f"{where}: [sweep] {key} must be an integer >= {minimum}, got {value!r}")
    return value


def _build(table: dict, where: str, base: Path | None) -> CampaignSpec:
    known = {"scenario", "runs", "seed", "keep_worst", "vary"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise InvalidInput(f"{where}: [sweep] unknown key {unknown[0]!r}; expected one of: {', '.join(sorted(known))}")
    scenario = table.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise InvalidInput(f"{where}: [sweep] scenario must name a built-in scenario or a scenario file")
    if base is not None and (scenario.endswith(".toml") or "/" in scenario) and not Path(scenario).is_absolute():
        scenario = str(base / scenario)
    vary_table = table.get("vary", {})
    if not isinstance(vary_table, dict):
        raise InvalidInput(f"{where}: [sweep.vary] must be a table")
    vary = {}
    for key, value in vary_table.items():
        if key not in VARIABLES:
            raise InvalidInput(f"{where}: [sweep.vary] unknown parameter {key!r}; expected one of: {', '.join(VARIABLES)}")
        vary[key] = _check_range(where, key, parse_distribution(f"{where}: [sweep.vary]", key, value))
    return CampaignSpec(scenario=scenario, runs=_check_count(where, "runs", table.get("runs", 100), 1),
                        seed=_check_count(where, "seed", table.get("seed", 0), 0), vary=vary,
                        keep_worst=_check_count(where, "keep_worst", table.get("keep_worst", 5), 0), source=where)


def _check_range(where, key, dist: Distribution) -> Distribution:
    """Refuse a distribution that can draw a value the variable cannot take."""
    lo = {"uniform": dist.params[0], "constant": dist.params[0], "choice": min(dist.params)}.get(dist.kind)
    if key in _NON_NEGATIVE + _POSITIVE:
        if dist.kind == "normal" and dist.params[1] > 0:
            if key in _POSITIVE and dist.params[0] - 6 * dist.params[1] > 0:
                return dist
            raise InvalidInput(f"{where}: [sweep.vary] {key}: a normal distribution can draw values <= 0; "
                               "use uniform or lognormal")
        if lo is not None and (lo < 0 or (key in _POSITIVE and lo <= 0)):
            raise InvalidInput(f"{where}: [sweep.vary] {key} must be {'positive' if key in _POSITIVE else 'non-negative'}, "
                               f"got {dist.describe()}")
    return dist


def parse_campaign(text: str, source: str = "<campaign>", base_dir=None) -> CampaignSpec:
    """A :class:`CampaignSpec` from TOML text.

    Parameters
    ----------
    text : str
        The file's contents.
    source : str, optional
        Its name, for messages.
    base_dir : path-like, optional
        Folder that a relative scenario path is relative to.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(source, f"invalid TOML ({exc})") from None
    unknown = sorted(set(data) - {"sweep"})
    if unknown or "sweep" not in data or not isinstance(data["sweep"], dict):
        raise InvalidInput(f"{source}: a campaign file has one table, [sweep]"
                           + (f"; unknown table {unknown[0]!r}" if unknown else ""))
    return _build(data["sweep"], source, None if base_dir is None else Path(base_dir))


def load_campaign(path) -> CampaignSpec:
    """Read a campaign file; :class:`FileFormatError` names it when it is missing or unreadable."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileFormatError(str(p), "no such file") from None
    except IsADirectoryError:
        raise FileFormatError(str(p), "is a directory, not a campaign file") from None
    except UnicodeDecodeError:
        raise FileFormatError(str(p), "not UTF-8 text") from None
    except OSError as exc:
        raise FileFormatError(str(p), f"cannot read ({exc.strerror})") from None
    return parse_campaign(text, str(p), base_dir=p.parent)


def default_campaign(scenario: str, runs: int = 100, seed: int = 0) -> CampaignSpec:
    """The campaign ``flatpilot sweep SCENARIO`` runs: :data:`DEFAULT_VARY` on ``scenario``.

    Parameters
    ----------
    scenario : str
        Built-in name or scenario file.
    runs : int, optional
        Number of runs.
    seed : int, optional
        Campaign seed.
    """
    return _build({"scenario": scenario, "runs": runs, "seed": seed}, "sweep", None).replace(vary=dict(DEFAULT_VARY))


_BLOCK = 1024


def _uniforms(seed: int, stream: int, indices: np.ndarray) -> np.ndarray:
    """Uniform draw of each run index in ``stream``: block ``index // 1024``, entry ``index % 1024``."""
    blocks, row = np.unique(indices // _BLOCK, return_inverse=True)
    table = np.stack([np.random.default_rng(np.random.SeedSequence([seed, stream, int(b)])).random(_BLOCK)
                      for b in blocks]) if blocks.size else np.zeros((0, _BLOCK))
    return table[row, indices % _BLOCK]


def run_table(spec: CampaignSpec, indices) -> dict:
    """The variables of many runs at once: name -> array (n,) (``start_direction`` (n, 3)).

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.
    indices : array_like of int, shape (n,)
        Run indices, each in ``[0, spec.runs)``.

    Returns
    -------
    dict
        Every name of :data:`VARIABLES` (the default where not varied), ``start_direction``
        (unit vectors for ``start_offset``) and ``disturbance_seed`` (gusts and sensor noise).
    """
    idx = np.asarray(indices, dtype=np.int64).ravel()
    if idx.size and (idx.min() < 0 or idx.max() >= spec.runs):
        raise InvalidInput(f"run: expected 0 <= run < {spec.runs}, got {int(idx.min())}..{int(idx.max())}")
    out = {}
    for k, (name, (_, _, default)) in enumerate(VARIABLES.items()):
        out[name] = spec.vary[name].quantile(_uniforms(spec.seed, k, idx)) if name in spec.vary else np.full(idx.size, default)
    from scipy.special import ndtri

    n = len(VARIABLES)
    direction = np.column_stack([ndtri(np.clip(_uniforms(spec.seed, n + j, idx), 1e-300, 1 - 1e-16)) for j in range(3)])
    out["start_direction"] = direction / np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)
    out["disturbance_seed"] = (_uniforms(spec.seed, n + 3, idx) * (2**31 - 1)).astype(np.int64)
    return out


def run_parameters(spec: CampaignSpec, index: int) -> dict:
    """The variables of run ``index`` (one row of :func:`run_table`).

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.
    index : int
        Run index, ``0 <= index < spec.runs``.
    """
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
        raise InvalidInput(f"run: expected an integer, got {index!r}")
    table = run_table(spec, [int(index)])
    return {k: (v[0].copy() if k == "start_direction" else v[0].item()) for k, v in table.items()}
