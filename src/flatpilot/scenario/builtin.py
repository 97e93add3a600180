"""The built-in scenarios, shipped as commented TOML files in ``flatpilot/data/scenarios``.

Examples
--------
>>> from flatpilot.scenario import builtin_scenario_names, builtin_scenario
>>> "rubble" in builtin_scenario_names()
True
>>> builtin_scenario("rubble").mission.land
True
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from flatpilot.errors import InvalidInput
from flatpilot.scenario.schema import Scenario, load_scenario, parse_scenario

__all__ = ["builtin_scenario", "builtin_scenario_names", "builtin_scenario_text", "resolve_scenario", "DEFAULT_SCENARIO"]

DEFAULT_SCENARIO = "rubble"


def _folder():
    return resources.files("flatpilot").joinpath("data", "scenarios")


def builtin_scenario_names() -> dict[str, str]:
    """Built-in scenario names mapped to their one-line descriptions."""
    out = {}
    for item in sorted(_folder().iterdir(), key=lambda p: p.name):
        if item.name.endswith(".toml"):
            out[item.name[:-5]] = parse_scenario(item.read_text(), source=item.name).description
    return out


def builtin_scenario_text(name: str) -> str:
    """The TOML text of a built-in scenario.

    Parameters
    ----------
    name : str
        A built-in scenario name.
    """
    item = _folder().joinpath(f"{name}.toml")
    if not item.is_file():
        raise InvalidInput(f"scenario: unknown built-in {name!r}; expected a file or one of {sorted(builtin_scenario_names())}")
    return item.read_text()


def builtin_scenario(name: str) -> Scenario:
    """A built-in scenario by name (see :func:`builtin_scenario_names`).

    Parameters
    ----------
    name : str
        A built-in scenario name.
    """
    return parse_scenario(builtin_scenario_text(name), source=f"{name} (built-in)")


def resolve_scenario(name_or_path) -> Scenario:
    """A scenario from a file path, else a built-in name; ``None`` means the default (``rubble``).

    Parameters
    ----------
    name_or_path : str, Path or None
        A scenario TOML file, a built-in name, or ``None``.
    """
    if name_or_path is None:
        return builtin_scenario(DEFAULT_SCENARIO)
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.exists():
            raise InvalidInput(f"scenario: no such file {str(path)!r}")
        return load_scenario(path)
    return builtin_scenario(str(name_or_path))
