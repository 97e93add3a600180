"""Every public name of flatpilot.world and flatpilot.planning is documented, and so is each parameter."""

import inspect
import re

import pytest

import flatpilot.planning
import flatpilot.world

PUBLIC = [(mod, name) for mod in (flatpilot.world, flatpilot.planning) for name in mod.__all__]


@pytest.mark.parametrize("mod,name", PUBLIC, ids=[f"{m.__name__}.{n}" for m, n in PUBLIC])
def test_public_names_document_their_parameters(mod, name):
    obj = getattr(mod, name)
    doc = inspect.getdoc(obj)
    assert doc, f"{name} has no docstring"
    if inspect.isfunction(obj) and inspect.signature(obj).parameters:
        assert "Parameters\n----------" in doc, f"{name} has no Parameters section"
        documented = set(re.findall(r"^(\w+)(?:, (\w+))?(?:, (\w+))? :", doc, flags=re.M))
        names = {n for group in documented for n in group if n}
        for param in inspect.signature(obj).parameters:
            assert param in names, f"{name}: parameter {param!r} is not documented"
