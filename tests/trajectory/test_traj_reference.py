"""The reference protocol, files, yaw modes and primitives."""

import json

import numpy as np
import pytest

from flatpilot.errors import FileFormatError
from flatpilot.trajectory import (
    Circle,
    Helix,
    Hover,
    Lemniscate,
    Line,
    Trajectory,
    facing_yaw,
    from_crazyflie_csv,
    min_derivative,
    min_snap_trajectory,
    to_crazyflie_csv,
    yaw_through,
)
from flatpilot.vehicles.layout import FLAT_DIM, FLAT_FIELDS


@pytest.fixture
def traj():
    W = np.array([[0.0, 0, 1], [1, 0, 1.2], [1, 1, 1.5], [0, 1, 1]])
    return min_snap_trajectory(W, [1.0, 0.8, 1.2], yaw=[0.0, 3.0, -3.0, 0.5])


def test_flat_outputs_layout(traj):
    t = np.linspace(0, traj.duration, 17)
    out = traj.flat_outputs(t)
    assert out.shape == (17, FLAT_DIM)
    for j in range(5):
        np.testing.assert_allclose(out[:, 3 * j:3 * j + 3], traj.position.evaluate(t, j), rtol=1e-13, atol=1e-12)
    for j in range(3):
        np.testing.assert_allclose(out[:, 15 + j], traj.yaw.evaluate(t, j)[:, 0], rtol=1e-13, atol=1e-12)


def test_end_states_are_held(traj):
    before, after = traj.flat_outputs(np.array([-1.0, traj.duration + 2.0]))
    np.testing.assert_allclose(before[:3], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(after[:3], [0, 1, 1], atol=1e-12)
    assert np.all(before[3:15] == 0) and np.all(after[3:15] == 0)
    assert before[16] == 0 and after[17] == 0


def test_update_dictionary_matches_flat_outputs(traj):
    d = traj.update(1.3)
    row = traj.flat_outputs(np.array([1.3]))[0]
    assert set(d) == set(FLAT_FIELDS) == {"x", "x_dot", "x_ddot", "x_dddot", "x_ddddot", "yaw", "yaw_dot", "yaw_ddot"}
    np.testing.assert_array_equal(d["x_dddot"], row[9:12])
    assert d["yaw_ddot"] == row[17]


def test_yaw_is_unwrapped_across_the_seam(traj):
    yaw = traj.flat_outputs(np.linspace(0, traj.duration, 400))[:, 15]
    assert np.abs(np.diff(yaw)).max() < 0.1                 # 3.0 -> -3.0 goes the short way
    assert traj.yaw_outputs(traj.position.breakpoints[2:3])[0, 0] == pytest.approx(2 * np.pi - 3.0)
    assert yaw[-1] == pytest.approx(0.5, abs=1e-9)          # then 0.5 is nearer than 0.5 + 2 pi


def test_json_round_trip_is_exact(traj, tmp_path):
    path = tmp_path / "traj.json"
    traj.save(path)
    back = Trajectory.load(path)
    t = np.linspace(-0.5, traj.duration + 0.5, 50)
    np.testing.assert_array_equal(back.flat_outputs(t), traj.flat_outputs(t))
    assert back.cost == traj.cost
    path.write_text("{not json")
    with pytest.raises(FileFormatError):
        Trajectory.load(path)
    path.write_text(json.dumps({"format": "something else"}))
    with pytest.raises(FileFormatError, match="format"):
        Trajectory.load(path)


def test_crazyflie_csv_round_trip(traj, tmp_path):
    text = to_crazyflie_csv(traj, tmp_path / "traj.csv")
    rows = np.loadtxt(tmp_path / "traj.csv", delimiter=",", skiprows=1)
    assert rows.shape == (3, 33)
    np.testing.assert_allclose(rows[:, 0], traj.durations)
    # local-time monomials: x(t_i + tau) = sum_k a_k tau^k
    t_mid = traj.position.breakpoints[1] + 0.3
    a = rows[1, 1:9]
    assert np.polyval(a[::-1], 0.3) == pytest.approx(traj.evaluate([t_mid])[0, 0], abs=1e-12)
    back = from_crazyflie_csv(text)
    t = np.linspace(0, traj.duration, 77)
    np.testing.assert_allclose(back.flat_outputs(t), traj.flat_outputs(t), atol=1e-9)


def test_csv_merges_position_and_yaw_breakpoints():
    pos = min_derivative([[0.0, 0, 0], [1, 0, 0], [2, 1, 0]], [1.0, 1.0])
    yaw = yaw_through([0.0, 1.0], [2.0])
    traj = Trajectory(pos, yaw)
    back = from_crazyflie_csv(to_crazyflie_csv(traj))
    t = np.linspace(0, 2, 41)
    np.testing.assert_allclose(back.flat_outputs(t), traj.flat_outputs(t), atol=1e-10)


def test_csv_rejects_high_degree():
    pp = min_derivative([[0.0, 0, 0], [1, 1, 1]], [1.0], order=5)
    with pytest.raises(ValueError, match="degree 9"):
        to_crazyflie_csv(Trajectory(pp))


def test_facing_yaw_points_along_the_velocity_at_the_knots():
    W = np.array([[0.0, 0, 1], [1, 0, 1], [2, 1, 1], [2, 2, 1], [1, 3, 1]])
    pos = min_derivative(W, [1.0, 1.0, 1.0, 1.0])
    yaw = facing_yaw(pos)
    v = pos.evaluate(pos.breakpoints[1:-1], 1)
    np.testing.assert_allclose(np.cos(yaw.evaluate(pos.breakpoints[1:-1])[:, 0]), v[:, 0] / np.hypot(v[:, 0], v[:, 1]), atol=1e-9)
    assert yaw.evaluate([0.0])[0, 0] == pytest.approx(0.0)              # first chord along +x


def _check_derivatives(ref, t, atol):
    h = 1e-5
    f = ref.flat_outputs(t)
    fp, fm = ref.flat_outputs(t + h), ref.flat_outputs(t - h)
    fd = (fp - fm) / (2 * h)
    for j in range(4):
        np.testing.assert_allclose(f[:, 3 * j + 3:3 * j + 6], fd[:, 3 * j:3 * j + 3], atol=atol * (1 + np.abs(f[:, 3 * j + 3:3 * j + 6]).max()))
    np.testing.assert_allclose(f[:, 16:18], fd[:, 15:17], atol=atol * (1 + np.abs(f[:, 16:18]).max()))


@pytest.mark.parametrize("ref", [
    Hover([1.0, 2.0, 3.0], yaw=0.3),
    Line([0, 0, 1], [2, -1, 2], 3.0),
    Circle([0, 0, 1], 1.5, 4.0, yaw="facing"),
    Circle([1, 0, 1], 0.5, -2.0, phase=0.3),
    Helix(),
    Lemniscate([0, 0, 1], 2.0, 6.0),
], ids=["hover", "line", "circle-facing", "circle-cw", "helix", "lemniscate"])
def test_primitives_derivatives_through_snap(ref):
    _check_derivatives(ref, np.linspace(0.1, 2.9, 15), 1e-6)


def test_primitive_closed_forms():
    t = np.linspace(0, 2, 9)
    np.testing.assert_allclose(Helix().flat_outputs(t)[:, :3],
                               np.column_stack([0.4 * t, 0.4 * np.sin(np.pi * t), 0.6 * np.cos(np.pi * t)]), atol=1e-15)
    line = Line([0, 0, 0], [1, 2, 3], 2.0).flat_outputs(np.array([0.0, 1.0, 2.0, 5.0]))
    np.testing.assert_allclose(line[:, :3], [[0, 0, 0], [0.5, 1, 1.5], [1, 2, 3], [1, 2, 3]], atol=1e-15)
    assert np.all(line[[0, 2, 3], 3:12] == pytest.approx(0.0, abs=1e-12))      # rest to rest through jerk
    c = Circle([0, 0, 1], 2.0, 8.0, yaw="facing").flat_outputs(np.array([2.0]))[0]
    np.testing.assert_allclose(c[:3], [0, 2, 1], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(c[3:6]), 2 * np.pi * 2 / 8)
    assert c[15] == pytest.approx(np.pi)                     # facing -x at the top of the circle
    lem = Lemniscate([0, 0, 0], 1.0, 4.0).flat_outputs(np.array([0.0, 1.0]))
    np.testing.assert_allclose(lem[:, :3], [[0, 0, 0], [1, 0, 0]], atol=1e-12)
    assert Hover([0, 0, 1]).duration == np.inf


def test_ppoly_and_constant_yaw_round_trip(tmp_path):
    pp = min_derivative([[0.0, 1, 2], [1, 0, 2], [3, 2, 1]], [0.5, 1.5])
    t = np.linspace(0, 2, 29)
    ppoly = pp.to_ppoly()
    for j in range(4):
        np.testing.assert_allclose(ppoly(t, j), pp.evaluate(t, j), atol=1e-9 * 10**j)
    traj = Trajectory(pp, yaw=0.7)
    traj.save(tmp_path / "c.json")
    back = Trajectory.load(tmp_path / "c.json")
    assert back.yaw == 0.7
    np.testing.assert_array_equal(back.flat_outputs(t), traj.flat_outputs(t))
    assert np.all(traj.flat_outputs(t)[:, 15] == 0.7) and np.all(traj.flat_outputs(t)[:, 16:] == 0)


def test_fourth_waypoint_column_is_yaw():
    W = np.array([[0.0, 0, 1, 0.0], [1, 0, 1, 3.0], [1, 1, 1, -3.0]])
    a = min_snap_trajectory(W, [1.0, 1.0])
    b = min_snap_trajectory(W[:, :3], [1.0, 1.0], yaw=W[:, 3])
    t = np.linspace(-0.5, 2.5, 31)
    np.testing.assert_array_equal(a.flat_outputs(t), b.flat_outputs(t))
    np.testing.assert_array_equal(a.breakpoints, [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="yaw"):
        min_snap_trajectory(W, [1.0, 1.0], yaw=0.5)


def test_reference_protocol_derivatives_attribute():
    W = np.array([[0.0, 0, 1], [1, 0, 1.2], [1, 1, 1.5], [0, 1, 1]])
    T = [1.0, 0.8, 1.2]
    assert min_snap_trajectory(W, T).derivatives == 4
    assert min_snap_trajectory(W, T, order=3).derivatives == 4          # C^4
    assert min_snap_trajectory(W, T, order=2).derivatives == 2          # cubic: jerk jumps
    assert min_snap_trajectory(W, T, order=1).derivatives == 0          # polyline
    # fixing derivative j at a knot gives up the continuity of derivative 2n - 1 - j there
    assert min_snap_trajectory(W, T, fixed={(1, 1): [1.0, 0.0, 0.0]}).position.continuity() == 5
    assert min_snap_trajectory(W, T, fixed={(1, 3): [1.0, 0.0, 0.0]}).derivatives == 3
    assert Helix().derivatives == 4 and Hover([0, 0, 1]).derivatives == 4
