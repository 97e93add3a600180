"""Documentation that runs: every module's doctests, the README's Python example, docstrings present
and naming every parameter."""

import doctest
import enum
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import flatpilot

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(m.name for m in pkgutil.walk_packages(flatpilot.__path__, "flatpilot."))


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


@pytest.mark.parametrize("name", MODULES)
def test_public_names_have_docstrings(name):
    module = importlib.import_module(name)
    assert module.__doc__, f"{name} has no module docstring"
    for attr in getattr(module, "__all__", []):
        obj = getattr(module, attr)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), f"{name}.{attr} has no docstring"


# Packages whose parameter documentation is not checked yet (being rewritten); shrink to empty.
PARAMETER_CHECK_EXCLUDED_PACKAGES = ("flatpilot.sim.", "flatpilot.control.", "flatpilot.vehicles.", "flatpilot.estimation.")

# Public callables still missing parameters in their docstrings; shrink to empty (a name that is
# fixed must leave this list: the test below fails on stale entries).
PARAMETERS_NOT_YET_DOCUMENTED = {
    "flatpilot.scenario.ground.warehouse_map",
    "flatpilot.scenario.ground.build_map",
    "flatpilot.scenario.ground.fly_ground",
    "flatpilot.scenario.pipeline.FlightReport",
    "flatpilot.scenario.pipeline.plan",
    "flatpilot.scenario.schema.EstimationSpec",
    "flatpilot.scenario.schema.Scenario",
    "flatpilot.scenario.schema.WorldSpec",
    "flatpilot.scenario.schema.VehicleSpec",
    "flatpilot.scenario.schema.MissionSpec",
    "flatpilot.scenario.schema.PlannerSpec",
    "flatpilot.scenario.schema.TrajectorySpec",
    "flatpilot.scenario.schema.ControllerSpec",
    "flatpilot.scenario.schema.DisturbanceSpec",
    "flatpilot.scenario.schema.SimulationSpec",
    "flatpilot.scenario.schema.parse_scenario",
    "flatpilot.scenario.schema.load_scenario",
}

_SECTION = re.compile(r"^(Parameters|Other Parameters|Attributes)\n-{3,}\n(.*?)(?=^\S[^\n]*\n-{3,}\n|\Z)", re.M | re.S)


def _documented_names(doc) -> set:
    """Names a numpy-style docstring describes: the unindented entry lines (``name : type``,
    ``a, b : type`` or a bare ``name``) of its Parameters, Other Parameters and Attributes sections."""
    names = set()
    for section in _SECTION.finditer(doc or ""):
        for line in section.group(2).splitlines():
            if line and not line[0].isspace():
                names |= {n.strip().lstrip("*") for n in line.split(" :")[0].split(",")}
    return names


def _undocumented_parameters(obj) -> list:
    try:
        names = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls")]
    except (TypeError, ValueError):
        return []
    documented = _documented_names(inspect.getdoc(obj))
    return [p for p in names if p not in documented]


def _public_callables(module):
    for attr in getattr(module, "__all__", []):
        obj = getattr(module, attr)
        if getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj) or (inspect.isclass(obj) and not issubclass(obj, (enum.Enum, BaseException))):
            yield f"{module.__name__}.{attr}", obj


PARAMETER_MODULES = [m for m in MODULES if not m.startswith(PARAMETER_CHECK_EXCLUDED_PACKAGES)]


@pytest.mark.parametrize("name", PARAMETER_MODULES)
def test_docstrings_name_every_parameter(name):
    module = importlib.import_module(name)
    for qualname, obj in _public_callables(module):
        missing = _undocumented_parameters(obj)
        if qualname in PARAMETERS_NOT_YET_DOCUMENTED:
            assert missing, f"{qualname} now documents every parameter: remove it from PARAMETERS_NOT_YET_DOCUMENTED"
        else:
            assert not missing, f"{qualname}: docstring does not name parameter(s) {missing}"


def test_the_parameter_check_reads_numpy_entries():
    def f(a, b, *, c=1, **extra):
        """Do.

        Parameters
        ----------
        a, b : float
        c
            An integer, mentions d : int only in its description.

        Returns
        -------
        d : int
        """
    assert _undocumented_parameters(f) == ["extra"]
    assert _documented_names("Returns\n-------\nx : int\n") == set()


def test_readme_python_example_runs():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})


def test_readme_starts_with_the_two_commands():
    text = (ROOT / "README.md").read_text()
    first_block = re.search(r"```bash\n(.*?)```", text, flags=re.S).group(1)
    commands = [line for line in first_block.splitlines() if line and not line.startswith("#")]
    assert commands[0].endswith("flatpilot fly") and "pytest" in commands[1]
