"""The ground-robot modules' docstring examples run, and every public name is documented."""

import doctest
import importlib
import inspect

import pytest

MODULES = [
    "flatpilot.vehicles.ground",
    "flatpilot.vehicles.linear",
    "flatpilot.control.linear",
    "flatpilot.control.ground",
    "flatpilot.trajectory.planar_flatness",
    "flatpilot.trajectory.planar_basis",
    "flatpilot.trajectory.timed_path",
    "flatpilot.sim.ground",
    "flatpilot.world.inflation",
    "flatpilot.scenario.ground_mission",
    "flatpilot.scenario.car_mission",
    "flatpilot.viz.ground",
]


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    failures, _ = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert failures == 0


@pytest.mark.parametrize("name", MODULES)
def test_public_names_are_documented(name):
    module = importlib.import_module(name)
    assert module.__doc__
    for public in module.__all__:
        obj = getattr(module, public)
        assert inspect.getdoc(obj), f"{name}.{public} has no docstring"
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if not attr.startswith("_") and callable(member):
                    assert inspect.getdoc(member), f"{name}.{public}.{attr} has no docstring"
