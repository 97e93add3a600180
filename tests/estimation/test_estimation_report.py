"""The report of a flight on estimates: its files, and summary numbers that agree with an
independent recomputation from the flown data (flight.csv / flight.npz and estimation.npz), and
uncertainty outlines in the viewer scene that are the covariance's 3-sigma contours."""

import json
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flatpilot.errors import InvalidInput
from flatpilot.scenario.report import scene_of
from flatpilot.viz.estimation import magnification, nees_bounds, uncertainty_outlines
from flatpilot.viz.scene import validate_scene


def _summary(folder):
    return json.loads((folder / "summary.json").read_text())


def _viewer_scene(folder):
    text = (folder / "index.html").read_text(encoding="utf-8")
    body = re.search(r'<script id="flatpilot-scene" type="application/json">(.*?)</script>', text, re.S).group(1)
    return json.loads(body)


def _nees(errors, covariances):
    return np.einsum("ki,ki->k", errors, np.linalg.solve(covariances, errors[..., None])[..., 0])


def _check_summary_nees(summary, data):
    lo, hi = nees_bounds(int(data["dof"]))
    assert summary["estimation"]["nees_bounds"] == pytest.approx([lo, hi])
    inside = np.mean((data["nees"] >= lo) & (data["nees"] <= hi))
    assert summary["estimation"]["nees_inside"] == pytest.approx(inside)
    assert summary["nees_mean"] == pytest.approx(np.mean(_nees(data["error"], data["covariance"])), rel=1e-6)


def test_quadrotor_report_numbers_agree_with_the_flown_data(rubble_ekf):
    report, folder = rubble_ekf
    for name in ("estimation.png", "estimation.npz", "flight.npz", "index.html"):
        assert (folder / name).stat().st_size > 0
    summary = _summary(folder)
    flown = np.genfromtxt(folder / "flight.csv", delimiter=",", names=True)
    data = np.load(folder / "estimation.npz")
    p = np.column_stack([flown["x"], flown["y"], flown["z"]])
    p_ref = np.column_stack([flown["x_ref"], flown["y_ref"], flown["z_ref"]])
    np.testing.assert_allclose(data["t"], flown["t"], atol=1e-8)
    p_hat = data["estimate"][:, 0:3]
    assert summary["estimation_rmse"] == pytest.approx(np.sqrt(np.mean(np.sum((p - p_hat) ** 2, axis=1))), rel=1e-6)
    assert summary["tracking_rmse"] == pytest.approx(np.sqrt(np.mean(np.sum((p - p_ref) ** 2, axis=1))), rel=1e-6)
    # the recorded error state is truth minus estimate: position, velocity, attitude (body frame)
    truth, est, err = data["truth"], data["estimate"], data["error"]
    np.testing.assert_allclose(err[:, 0:6], truth[:, 0:6] - est[:, 0:6], atol=1e-12)
    dtheta = (Rotation.from_quat(est[:, 6:10]).inv() * Rotation.from_quat(truth[:, 6:10])).as_rotvec()
    np.testing.assert_allclose(err[:, 6:9], dtheta, atol=1e-9)
    _check_summary_nees(summary, data)
    np.testing.assert_allclose(data["nees"], _nees(err, data["covariance"]), rtol=1e-6)


def test_ground_report_numbers_agree_with_the_flown_data(warehouse_ekf):
    report, folder = warehouse_ekf
    for name in ("estimation.png", "ellipses.png", "estimation.npz", "flight.csv", "index.html"):
        assert (folder / name).stat().st_size > 0
    summary = _summary(folder)
    flown = np.genfromtxt(folder / "flight.csv", delimiter=",", names=True)
    data = np.load(folder / "estimation.npz")
    truth, est = data["truth"], data["estimate"]
    # the estimator saw the flown poses: the recorded truth is the flight, sample for sample
    np.testing.assert_allclose(truth[:, :2], np.column_stack([flown["x"], flown["y"]])[:len(truth)], atol=1e-9)
    assert summary["estimation_rmse"] == pytest.approx(np.sqrt(np.mean(np.sum((truth[:, :2] - est[:, :2]) ** 2, 1))))
    moving = flown["parking"] == 0
    err_ref = np.column_stack([flown["x"] - flown["x_ref"], flown["y"] - flown["y_ref"]])[moving]
    assert summary["tracking_rmse"] == pytest.approx(np.sqrt(np.mean(np.sum(err_ref ** 2, axis=1))), rel=1e-6)
    heading = (truth[:, 2] - est[:, 2] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(data["error"], np.column_stack([truth[:, :2] - est[:, :2], heading]), atol=1e-12)
    _check_summary_nees(summary, data)
    assert summary["metrics"]["estimation_rmse"] == summary["estimation_rmse"]


@pytest.mark.parametrize("which", ["warehouse", "rubble"])
def test_viewer_outlines_are_the_3_sigma_contours_of_the_covariance(which, warehouse_ekf, rubble_ekf):
    """Every outline point x of the scene satisfies (x - c)^T P^-1 (x - c) = (3 scale)^2 for the
    covariance P of one recorded sample (a 2-D ellipse on the ground, an ellipsoid section in 3-D),
    and the estimate drawn is the recorded one."""
    report, folder = warehouse_ekf if which == "warehouse" else rubble_ekf
    scene = _viewer_scene(folder)
    robot = scene["robots"][0]
    data = np.load(folder / "estimation.npz")
    d = 2 if which == "warehouse" else 3
    centres, P = data["estimate"][:, :d], data["covariance"][:, :d, :d]
    scale = robot.get("ellipse_scale", 1.0)
    extent = np.linalg.norm(np.diff(np.reshape(scene["bounds"], (3, 2)), axis=1))
    assert scale == magnification(P, extent) and scale > 1          # mm to cm: drawn magnified, and said so
    outlines = [np.array(o) for o in robot["ellipses"]]
    picks = np.linspace(0, len(centres) - 1, 12).astype(int)        # twelve samples over the flight
    assert len(outlines) == len(picks) * (1 if d == 2 else 3)
    for j, outline in enumerate(outlines):
        k = picks[j if d == 2 else j // 3]
        rel = (outline[:, :d] - centres[k]) / scale
        m = np.einsum("ki,ij,kj->k", rel, np.linalg.inv(P[k]), rel)
        np.testing.assert_allclose(m, 9.0, rtol=2e-3)
    est, t = np.array(robot["estimate"]["p"]), np.array(robot["estimate"]["t"])
    idx = np.abs(data["t"][None] - t[:, None]).argmin(axis=1)
    np.testing.assert_allclose(est[:, :d], centres[idx], atol=1e-4)


def test_scene_without_estimation_has_no_outlines_and_bad_outlines_are_refused(warehouse_ekf):
    report, _ = warehouse_ekf
    scene = scene_of(report)
    assert validate_scene(scene)["robots"][0]["estimate"] is not None
    saved, report.estimation = report.estimation, None
    try:
        plain = validate_scene(scene_of(report))["robots"][0]
    finally:
        report.estimation = saved
    assert plain["estimate"] is None and plain["ellipses"] == []
    bad = dict(scene)
    bad["robots"] = [{**scene["robots"][0], "ellipses": [[[0.0, 0.0, 0.0]]]}]
    with pytest.raises(InvalidInput, match=r'scene\["robots"\]\[0\]\["ellipses"\]\[0\]: expected at least 2 points'):
        validate_scene(bad)
    bad["robots"] = [{**scene["robots"][0], "ellipse_scale": -1.0}]
    with pytest.raises(InvalidInput, match="ellipse_scale"):
        validate_scene(bad)


def test_ellipsoid_sections_lie_on_the_contour_for_any_covariance():
    rng = np.random.default_rng(5)
    for _ in range(20):
        A = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-4, 1)
        P = A @ A.T + 1e-12 * np.eye(3)
        c = rng.normal(size=3)
        sections = uncertainty_outlines(c[None], P[None], count=1, scale=1.0)
        assert len(sections) == 3
        for s in sections:
            m = np.einsum("ki,ij,kj->k", s - c, np.linalg.inv(P), s - c)
            np.testing.assert_allclose(m, 9.0, rtol=1e-6)
