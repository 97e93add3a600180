"""The public API is documented: every exported callable has a docstring naming its parameters."""

import inspect

import numpy as np

import pytest

import flatpilot.trajectory as traj


def _public():
    for name in traj.__all__:
        obj = getattr(traj, name)
        if callable(obj):
            yield name, obj


@pytest.mark.parametrize("name,obj", list(_public()), ids=[n for n, _ in _public()])
def test_exported_callables_document_their_parameters(name, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{name} has no docstring"
    target = obj.__init__ if inspect.isclass(obj) else obj
    params = [p for p in inspect.signature(target).parameters if p not in ("self", "cls")]
    for p in params:
        assert p in doc, f"{name}: parameter {p!r} is not documented"


def test_times_need_not_start_at_zero():
    t = traj.min_snap_trajectory([[0, 0, 1], [1, 0, 1], [1, 1, 1]], times=[5.0, 6.0, 7.5], yaw="facing")
    assert t.t0 == 5.0 and t.duration == 2.5
    before, start = t.flat_outputs([0.0, 5.0])
    np.testing.assert_array_equal(before[:12], start[:12])      # snap may jump: held means derivatives 0
    assert before[15] == start[15]
    assert t.update(6.0)["x"].round(12).tolist() == [1.0, 0.0, 1.0]
