"""The viewer in a real headless Chromium: no script error, the scene drawn, the controls move the vehicle.

Chromium (Debian's ``chromium`` package) is driven over the DevTools protocol on a pipe
(``viz_browser.py``). Without it the tests skip, except under CI (``CI=1``, as ``.ci/run`` sets
it), where they fail.
"""

import os

import numpy as np
import pytest
from PIL import ImageChops
from scipy.spatial.transform import Rotation
from viz_browser import Chromium, find_chromium

from flatpilot.viz.viewer import write_viewer

WIDTH, HEIGHT = 1280, 800


@pytest.fixture(scope="module")
def browser():
    executable = find_chromium()
    if executable is None:
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail("headless Chromium is required under CI (apt-get install -y chromium)")
        pytest.skip("headless Chromium is not installed (Debian: apt-get install chromium)")
    with Chromium(executable, width=WIDTH, height=HEIGHT) as chromium:
        yield chromium


@pytest.fixture
def page(browser, big_scene, tmp_path):
    browser.open(write_viewer(big_scene, tmp_path))
    assert browser.evaluate("window.flatpilotViewer && window.flatpilotViewer.ready") is True
    return browser


def _settle(browser):
    """Wait for two animation frames, so what the page scheduled is drawn, and collect its messages."""
    browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))")


def _assert_no_script_error(browser):
    _settle(browser)
    assert browser.errors == []
    assert browser.evaluate("document.getElementById('fp-error').hidden") is True


def _obstacle_pixels(image, base):
    rgb = np.asarray(image).astype(float)
    base = np.asarray(base, dtype=float)
    k = rgb @ base / (base @ base)
    close = np.linalg.norm(rgb - k[..., None] * base, axis=-1) < 6
    return int(np.count_nonzero(close & (k > 0.45) & (k < 1.05)))


def _rect(browser, element_id):
    return browser.evaluate(f"(() => {{ const r = document.getElementById('{element_id}').getBoundingClientRect();"
                            " return [r.left, r.top, r.width, r.height]; })()")


def test_the_harness_sees_script_errors(browser, tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text("<script>console.error('bad value'); null.x;</script><p>page</p>", encoding="utf-8")
    browser.open(bad)
    _settle(browser)
    assert any("bad value" in e for e in browser.errors)
    assert any("TypeError" in e for e in browser.errors)


def test_the_scene_is_drawn_without_script_errors(page, big_scene):
    _settle(page)
    shot = page.screenshot()
    assert shot.size == (WIDTH, HEIGHT)
    colours = shot.getcolors(1 << 22)
    assert len(colours) > 1000
    assert max(n for n, _ in colours) < 0.6 * WIDTH * HEIGHT
    base = page.evaluate("window.flatpilotViewer.obstacleColor")
    assert _obstacle_pixels(shot, base) > 0.05 * WIDTH * HEIGHT
    stats = page.evaluate("window.flatpilotViewer.stats()")
    assert stats["faces"] >= 6 * len(big_scene["boxes"]) and stats["renders"] >= 1
    legend = page.evaluate("document.getElementById('fp-legend').innerText")
    for entry in ("obstacles", "search path", "planned", "flown", "pad"):
        assert entry in legend
    assert page.evaluate("document.getElementById('fp-status').textContent") == big_scene["status"]
    _assert_no_script_error(page)


def test_dragging_the_slider_moves_the_vehicle(page):
    before = page.screenshot()
    start = page.evaluate("window.flatpilotViewer.vehiclePosition()")
    hud_before = page.evaluate("document.getElementById('fp-hud').innerText")
    left, top, width, height = _rect(page, "fp-slider")
    y = top + height / 2
    page.drag((left + 2, y), (left + 0.75 * width, y))
    _settle(page)
    t0, t1 = page.evaluate("window.flatpilotViewer.timeRange")
    t = page.evaluate("window.flatpilotViewer.time()")
    assert t0 + 0.6 * (t1 - t0) < t < t0 + 0.9 * (t1 - t0)
    assert float(page.evaluate("document.getElementById('fp-slider').value")) == pytest.approx(t)
    end = page.evaluate("window.flatpilotViewer.vehiclePosition()")
    assert np.linalg.norm(np.subtract(end, start)) > 5.0
    assert page.evaluate("document.getElementById('fp-hud').innerText") != hud_before
    assert f"{t:.2f} / {t1:.2f} s" == page.evaluate("document.getElementById('fp-time').textContent")
    changed = np.asarray(ImageChops.difference(before, page.screenshot())).any(axis=-1)
    assert changed[: int(0.9 * HEIGHT)].sum() > 500
    _assert_no_script_error(page)


def test_set_time_hook_matches_the_flown_samples(page, big_scene):
    flown = big_scene["robots"][0]["flown"]
    for k in (0, 1234, len(flown["t"]) - 1):
        assert page.evaluate(f"window.flatpilotViewer.setTime({float(flown['t'][k])!r})") == pytest.approx(flown["t"][k])
        np.testing.assert_allclose(page.evaluate("window.flatpilotViewer.vehiclePosition()"), flown["p"][k], atol=1e-3)
        R = Rotation.from_quat(flown["q"][k]).as_matrix()
        np.testing.assert_allclose(page.evaluate("window.flatpilotViewer.vehicleRotation()"), R, atol=1e-4)
    _assert_no_script_error(page)


def test_play_button_advances_time_and_pauses(page):
    left, top, width, height = _rect(page, "fp-play")
    centre = (left + width / 2, top + height / 2)
    page.drag(centre, centre, steps=1)
    assert page.evaluate("window.flatpilotViewer.isPlaying()") is True
    assert page.evaluate("document.getElementById('fp-play').textContent") == "Pause"
    moved = page.evaluate("new Promise(r => { const v = window.flatpilotViewer, t0 = v.time(), until = performance.now() + 5000;"
                          " (function poll() { const t = v.time();"
                          " if (t > t0 || performance.now() > until) { r(t - t0); }"
                          " else { requestAnimationFrame(poll); } })(); })")
    assert moved > 0
    page.drag(centre, centre, steps=1)
    assert page.evaluate("window.flatpilotViewer.isPlaying()") is False
    _assert_no_script_error(page)


def test_dragging_the_canvas_orbits_the_camera(page):
    before_camera = page.evaluate("window.flatpilotViewer.camera()")
    before = page.screenshot()
    page.drag((640, 400), (760, 340))
    _settle(page)
    after_camera = page.evaluate("window.flatpilotViewer.camera()")
    assert after_camera["azimuth"] < before_camera["azimuth"]
    assert after_camera["elevation"] < before_camera["elevation"]
    assert np.asarray(ImageChops.difference(before, page.screenshot())).any(axis=-1).sum() > 10000
    _assert_no_script_error(page)


def test_see_through_button_shows_what_is_behind_obstacles(page):
    before = page.screenshot()
    left, top, width, height = _rect(page, "fp-see-through")
    centre = (left + width / 2, top + height / 2)
    page.drag(centre, centre, steps=1)
    _settle(page)
    assert page.evaluate("document.getElementById('fp-see-through').getAttribute('aria-pressed')") == "true"
    after = page.screenshot()
    base = page.evaluate("window.flatpilotViewer.obstacleColor")
    assert _obstacle_pixels(after, base) < 0.5 * _obstacle_pixels(before, base)
    _assert_no_script_error(page)


def _near(image, hex_color, tol=30):
    rgb = np.asarray(image).astype(int)
    target = np.array([int(hex_color[i:i + 2], 16) for i in (1, 3, 5)])
    return int(np.count_nonzero(np.all(np.abs(rgb - target) <= tol, axis=-1)))


def test_a_long_wall_hides_the_flight_behind_it(browser, tmp_path):
    t = np.linspace(0, 10, 500)
    flown = {"t": t, "p": np.column_stack([1 + 1.8 * t, 7 + 0 * t, 1.5 + 0 * t]), "q": np.tile([0, 0, 0, 1.0], (500, 1))}
    scene = {"bounds": [0, 20, 0, 10, 0, 4], "boxes": [[0, 20, 4.8, 5.2, 0, 3]],
             "robots": [{"name": "behind", "arm_length": 0.2, "frame": "x", "flown": flown}]}
    browser.open(write_viewer(scene, tmp_path))
    browser.evaluate("window.flatpilotViewer.setTime(10); for (const id of ['fp-hud', 'fp-legend'])"
                     " document.getElementById(id).hidden = true;")
    orange = "#e8590c"
    assert _near(browser.screenshot(), orange) < 20
    browser.evaluate("window.flatpilotViewer.setSeeThrough(true)")
    assert _near(browser.screenshot(), orange, tol=60) > 300
    _assert_no_script_error(browser)


@pytest.mark.parametrize("scene", [
    {"bounds": [-1, 1, -1, 1, 0, 1]},
    {"bounds": [0, 5, 0, 5, 0, 2], "markers": [{"name": "goal", "position": [4, 4, 0], "radius": 0.3}],
     "robots": [{"name": "waiting", "arm_length": 0.1, "frame": "+", "path": [[1, 1, 1], [4, 4, 1]]}]},
    {"bounds": [0, 5, 0, 5, 0, 2],
     "robots": [{"name": "a", "arm_length": 0.1, "frame": "+", "planned": {"t": [0, 1], "p": [[1, 1, 1], [2, 2, 1]]}},
                {"name": "b", "arm_length": 0.1, "frame": "x", "flown": {"t": [0], "p": [[3, 3, 1]], "q": [[0, 0, 0, 1]]}}]},
    {"bounds": [0, 10, 0, 6, 0, 1], "boxes": [[4, 5, 0, 2, 0, 0.4]],
     "robots": [{"name": "unicycle", "arm_length": 0.25, "frame": "ground",
                 "flown": {"t": [0, 1], "p": [[1, 3, 0.1], [3, 3, 0.1]], "q": [[0, 0, 0, 1], [0, 0, 0.3, 0.95]]}}]},
], ids=["empty world", "path only", "two robots, short series", "ground robot"])
def test_sparse_scenes_render_without_errors(browser, scene, tmp_path):
    browser.open(write_viewer(scene, tmp_path))
    assert browser.evaluate("window.flatpilotViewer.ready") is True
    browser.evaluate("window.flatpilotViewer.setTime(0.5)")
    assert len(browser.screenshot().getcolors(1 << 22)) > 50
    _assert_no_script_error(browser)


def test_a_missing_chromium_fails_under_ci_and_skips_elsewhere(tmp_path):
    """Run this file's first browser test with no Chromium on the PATH, with and without CI=1."""
    import subprocess
    import sys

    python_only = tmp_path / "bin"
    python_only.mkdir()
    (python_only / "python").symlink_to(sys.executable)
    test = f"{__file__}::test_the_harness_sees_script_errors"
    outcomes = {}
    for ci in ("1", ""):
        env = {**os.environ, "PATH": str(python_only), "CI": ci}
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", test],
                              capture_output=True, text=True, env=env, timeout=300)
        outcomes[ci] = (proc.returncode, proc.stdout)
    assert outcomes["1"][0] == 1 and "required under CI" in outcomes["1"][1]
    assert outcomes[""][0] == 0 and "skipped" in outcomes[""][1]


def test_a_load_on_its_cable_is_drawn_and_follows_the_slider(browser, tmp_path):
    """A scene with a load: no script error, the legend names load and cable, the hook reads the
    load's flown samples, and the load's colour appears where the load is drawn."""
    from flatpilot.viz.scene import build_scene, robot

    t = np.linspace(0.0, 4.0, 201)
    quad = np.column_stack([np.linspace(1, 5, t.size), np.full(t.size, 2.0), np.full(t.size, 2.0)])
    load = quad - [0.3 * np.sin(t[-1] / 4), 0.0, 0.9]
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))
    scene = build_scene("load", [0, 6, 0, 4, 0, 3], boxes=[[3.0, 3.2, 0.0, 4.0, 0.0, 0.6]],
                        robots=[robot("hummingbird", 0.17, "x", flown=(t, quad, quat), load=(t, load), load_radius=0.15)])
    browser.open(write_viewer(scene, tmp_path))
    assert browser.evaluate("window.flatpilotViewer && window.flatpilotViewer.ready") is True
    legend = browser.evaluate("document.getElementById('fp-legend').innerText")
    assert "load (flown)" in legend and "cable" in legend
    for k in (0, 100, 200):
        browser.evaluate(f"window.flatpilotViewer.setTime({float(t[k])!r})")
        np.testing.assert_allclose(browser.evaluate("window.flatpilotViewer.loadPosition()"), load[k], atol=1e-3)
    rgb = np.asarray(browser.screenshot().convert("RGB")).astype(int)
    assert np.count_nonzero(np.abs(rgb - [245, 159, 0]).sum(axis=-1) < 40) > 50      # the load's orange
    _assert_no_script_error(browser)


def test_a_filters_estimate_and_uncertainty_outlines_are_drawn(browser, tmp_path):
    """The robot keys estimate / ellipses / ellipse_scale: outlines in their colour, the legend says
    how much they are magnified, no script error; without them none of that colour."""
    from flatpilot.viz.scene import robot, robot_estimate

    t = np.linspace(0, 4, 50)
    p = np.column_stack([1 + 2 * t, 5 + 0 * t, 1 + 0 * t])
    base = robot("quad", 0.2, "x", flown=(t, p, np.tile([0, 0, 0, 1.0], (50, 1))))
    ring = np.linspace(0, 2 * np.pi, 49)
    outlines = [c + 0.8 * np.column_stack([np.cos(ring), np.sin(ring), 0 * ring]) for c in p[::10]]
    pink = "#d6336c"
    shots = []
    for r in (base, robot_estimate(base, t, p + [0, 0.3, 0], outlines, scale=20.0)):
        browser.open(write_viewer({"bounds": [0, 10, 0, 10, 0, 3], "robots": [r]}, tmp_path))
        browser.evaluate("window.flatpilotViewer.setTime(4)")
        _assert_no_script_error(browser)
        shots.append(_near(browser.screenshot(), pink, tol=40))
    assert shots[1] > max(300, 10 * shots[0]), shots
    legend = browser.evaluate("document.getElementById('fp-legend').textContent")
    assert "estimate" in legend and "3-sigma uncertainty (drawn \u00d720)" in legend
