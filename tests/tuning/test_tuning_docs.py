"""The examples in the tuning modules' docstrings run, and every public function is documented."""

import doctest
import importlib
import inspect

import pytest

MODULES = ["flatpilot.tuning.pso", "flatpilot.tuning.flights", "flatpilot.tuning.costs", "flatpilot.tuning.space",
           "flatpilot.tuning.evaluate", "flatpilot.tuning.executors", "flatpilot.tuning.gains",
           "flatpilot.tuning.tune", "flatpilot.viz.tuning", "flatpilot.cli.tune"]


@pytest.mark.parametrize("name", MODULES)
def test_doctests_pass(name):
    module = importlib.import_module(name)
    failures, tried = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert tried > 0 and failures == 0


@pytest.mark.parametrize("name", MODULES)
def test_public_names_have_docstrings(name):
    module = importlib.import_module(name)
    for public in module.__all__:
        obj = getattr(module, public)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), f"{name}.{public} has no docstring"
