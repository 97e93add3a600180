"""The house drawn from the imports matches the layer table of ``docs/develop.md``.

Every ``import flatpilot.X`` in ``src/flatpilot`` is read with :mod:`ast`; a package may import the
packages its table row names and, transitively, what those may import. Imports inside functions
may also reach ``viz`` (plots are drawn lazily).
"""

import ast
import pathlib
import re

import flatpilot

SOURCE = pathlib.Path(flatpilot.__file__).parent
DEVELOP = SOURCE.parents[1] / "docs" / "develop.md"
#: Every row may use these.
EVERYWHERE = {"errors", "output", "kernels"}
#: Imports inside functions that every row may make: plots are drawn lazily.
LAZY = {"viz"}


def _table():
    rows = {}
    for line in DEVELOP.read_text().splitlines():
        m = re.match(r"\| `flatpilot\.(\w+)` \|.*\| ([^|]*) \|$", line)
        if m:
            rows[m.group(1)] = set(re.findall(r"\b(\w+)\b", m.group(2)))
    return rows


def _allowed(table):
    """Transitive closure of each row's list, restricted to flatpilot packages."""
    names = set(table) | {"cli"}
    direct = {k: {d for d in v if d in names} for k, v in table.items()}
    closure = {}
    for pkg in direct:
        seen, todo = set(), list(direct[pkg])
        while todo:
            d = todo.pop()
            if d not in seen:
                seen.add(d)
                todo.extend(direct.get(d, ()))
        closure[pkg] = seen
    return closure


def _imports():
    """``{(package, dependency, inside_function, file)}`` for every cross-package import."""
    found = set()
    for path in SOURCE.rglob("*.py"):
        rel = path.relative_to(SOURCE).parts
        pkg = rel[0] if len(rel) > 1 else rel[0][:-3]

        def visit(node, inside):
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.Import, ast.ImportFrom)):
                    names = [a.name for a in child.names] if isinstance(child, ast.Import) else [child.module or ""]
                    for name in names:
                        parts = name.split(".")
                        if parts[0] == "flatpilot" and len(parts) > 1 and parts[1] != pkg:
                            found.add((pkg, parts[1], inside, str(path.relative_to(SOURCE))))
                visit(child, inside or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)))

        visit(ast.parse(path.read_text()), False)
    return found


def test_every_package_has_a_row():
    table = _table()
    packages = {p.name for p in SOURCE.iterdir() if (p / "__init__.py").exists()} | {
        p.stem for p in SOURCE.glob("*.py") if p.stem != "__init__"}
    assert packages - {"cli"} <= set(table), f"packages missing from docs/develop.md: {packages - set(table)}"


def _violations(imports, table):
    """The imports of ``imports`` (as :func:`_imports` gives them) that the layer ``table`` forbids."""
    everything = {k for k, v in table.items() if "everything" in v}
    allowed = _allowed(table)
    wrong = []
    for pkg, dep, inside, where in sorted(imports):
        if pkg == "cli" or pkg in everything or dep in EVERYWHERE:
            continue
        ok = dep in allowed.get(pkg, set()) or (inside and dep in LAZY)
        if not ok:
            wrong.append(f"{where}: {pkg} imports {dep}{' (inside a function)' if inside else ''}")
    return wrong


def test_no_package_imports_a_layer_it_may_not():
    wrong = _violations(_imports(), _table())
    assert not wrong, "\n".join(wrong)


def test_nothing_imports_the_command_line():
    assert not [w for pkg, dep, _, w in _imports() if dep == "cli" and pkg != "cli"]


def test_the_check_sees_a_violation():
    """The checker is not vacuous: an upward import (``sim`` importing ``scenario``, ``trajectory``
    importing ``optimal``) is reported, at module level and inside a function, while the real
    imports it reads include allowed ones (``scenario`` importing ``sim``)."""
    table = _table()
    upward = {("sim", "scenario", False, "sim/x.py"), ("trajectory", "optimal", True, "trajectory/y.py")}
    assert _violations(upward, table) == ["sim/x.py: sim imports scenario",
                                          "trajectory/y.py: trajectory imports optimal (inside a function)"]
    assert not _violations({("sim", "viz", True, "sim/z.py")}, table)     # plots drawn lazily
    assert ("scenario", "sim", False) in {(p, d, i) for p, d, i, _ in _imports()}
