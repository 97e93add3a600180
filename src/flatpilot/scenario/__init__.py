"""Scenario files and the built-in scenarios."""

from flatpilot.scenario.builtin import builtin_scenario, builtin_scenario_names, resolve_scenario
from flatpilot.scenario.schema import Scenario, load_scenario, parse_scenario

__all__ = ["Scenario", "builtin_scenario", "builtin_scenario_names", "load_scenario", "parse_scenario", "resolve_scenario"]
