"""The world pictures: non-blank PNGs with the obstacle and trajectory colours, a moving animation."""

import shutil

import numpy as np
import pytest
from PIL import Image, ImageChops

from flatpilot.errors import InvalidInput, MissingDependency
from flatpilot.viz import world_plot
from flatpilot.viz.world_plot import animate_scene, plot_scene, plot_tracking


def _load(path):
    """The picture at ``path`` as an RGB image, file closed."""
    with Image.open(path) as image:
        return image.convert("RGB")


def _near(image, hex_color, tol=40):
    """Number of pixels within ``tol`` (per channel) of a colour."""
    rgb = np.asarray(image.convert("RGB")).astype(int)
    target = np.array([int(hex_color[i:i + 2], 16) for i in (1, 3, 5)])
    return int(np.count_nonzero(np.all(np.abs(rgb - target) <= tol, axis=-1)))


def _obstacle_pixels(image):
    """Pixels that are a shade of the obstacle colour (a multiple 0.4..1.1 of it, channel by channel)."""
    rgb = np.asarray(image.convert("RGB")).astype(float)
    base = world_plot.OBSTACLE_RGB * 255
    k = rgb @ base / (base @ base)
    close = np.linalg.norm(rgb - k[..., None] * base, axis=-1) < 8
    return int(np.count_nonzero(close & (k > 0.4) & (k < 1.1)))


def test_plot_scene_writes_a_png_with_obstacles_and_both_trajectories(scene, tmp_path):
    out = plot_scene(scene, tmp_path / "world.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = _load(out)
    assert min(image.size) > 300
    assert len(image.convert("RGB").getcolors(1 << 20)) > 200
    assert _obstacle_pixels(image) > 5000
    assert _near(image, world_plot.ROBOT_COLORS[0][1]) > 200  # flown, orange
    assert _near(image, world_plot.ROBOT_COLORS[0][0]) > 100  # planned, blue


def test_plot_scene_without_path_returns_the_figure(scene):
    fig = plot_scene(scene)
    assert fig.axes and fig.axes[0].name == "3d"


def test_world_without_robots_or_obstacles_still_draws(tmp_path):
    out = plot_scene({"bounds": [-1, 1, -1, 1, 0, 1]}, tmp_path / "empty.png")
    assert _load(out).size[0] > 100
    assert plot_tracking({"bounds": [-1, 1, -1, 1, 0, 1]}, tmp_path / "empty_views.png").exists()


def test_plot_tracking_has_top_and_side_views(scene, tmp_path):
    fig = plot_tracking(scene)
    assert [ax.get_title() for ax in fig.axes] == ["top view (x-y)", "side view (x-z)"]
    image = _load(plot_tracking(scene, tmp_path / "views.png"))
    assert _near(image, world_plot.ROBOT_COLORS[0][1]) > 200


def test_animation_moves_the_vehicle(scene, tmp_path):
    out = animate_scene(scene, tmp_path / "flight.gif", fps=10, max_frames=12)
    with Image.open(out) as gif:
        assert gif.n_frames == 12 and gif.info["duration"] == 100
        first = gif.convert("RGB")
        gif.seek(11)
        last = gif.convert("RGB")
    diff = np.asarray(ImageChops.difference(first, last)).any(axis=-1)
    assert diff.sum() > 500
    assert _near(last, world_plot.ROBOT_COLORS[0][1]) > _near(first, world_plot.ROBOT_COLORS[0][1])  # trail grows


def test_ground_robot_animation(tmp_path):
    t = np.linspace(0, 4, 200)
    yaw = 0.3 * t
    scene = {"bounds": [0, 10, 0, 6, 0, 1], "boxes": [[4, 5, 0, 2, 0, 0.4]],
             "robots": [{"name": "unicycle", "arm_length": 0.25, "frame": "ground",
                         "flown": {"t": t, "p": np.column_stack([1 + 2 * t, 3 + 0 * t, 0.1 + 0 * t]),
                                   "q": np.column_stack([0 * t, 0 * t, np.sin(yaw / 2), np.cos(yaw / 2)])}}]}
    with Image.open(animate_scene(scene, tmp_path / "ground.gif", max_frames=5)) as gif:
        assert gif.n_frames == 5


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not on PATH")
def test_mp4_animation(scene, tmp_path):
    out = animate_scene(scene, tmp_path / "flight.mp4", max_frames=8)
    data = out.read_bytes()
    assert len(data) > 10_000 and data[4:8] == b"ftyp"


def test_animation_formats(scene, tmp_path, monkeypatch):
    with pytest.raises(InvalidInput, match="gif or .mp4"):
        animate_scene(scene, tmp_path / "flight.avi")
    with pytest.raises(InvalidInput, match="max_frames"):
        animate_scene(scene, tmp_path / "flight.gif", max_frames=0)
    monkeypatch.setattr(world_plot.shutil, "which", lambda name: None)
    with pytest.raises(MissingDependency, match="ffmpeg"):
        animate_scene(scene, tmp_path / "flight.mp4")
    assert list(tmp_path.iterdir()) == []


def test_pose_interpolates_position_and_attitude(scene):
    from flatpilot.viz.scene import validate_scene

    robot = validate_scene(scene)["robots"][0]
    t, p = robot["flown"]["t"], robot["flown"]["p"]
    mid = 0.5 * (t[10] + t[11])
    position, R = world_plot._pose_at(robot, mid)
    np.testing.assert_allclose(position, 0.5 * (p[10] + p[11]))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(world_plot._pose_at(robot, t[-1] + 5)[0], p[-1])
    arms, rotors, colors = world_plot._vehicle_geometry(robot, position, R, 1.0)
    np.testing.assert_allclose(np.linalg.norm(arms[:, 1] - arms[:, 0], axis=1), robot["arm_length"])
    assert np.all(arms[:2, 1] @ R[:, 0] > arms[:2, 0] @ R[:, 0])  # front rotors first (x frame: two)
    assert rotors.shape == (4, 20, 3) and colors[0] == colors[1] != colors[2] == colors[3]


def test_ground_robot_points_along_its_heading():
    yaw = 0.7
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    robot = {"frame": "ground", "arm_length": 0.3}
    segments, (chassis, arrow), _ = world_plot._vehicle_geometry(robot, np.array([1.0, 2.0, 0.0]), R, 2.0)
    assert len(segments) == 0
    np.testing.assert_allclose(chassis.mean(axis=0), [1.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(arrow[0], [1 + 0.81 * np.cos(yaw), 2 + 0.81 * np.sin(yaw), 0.0])


@pytest.mark.parametrize("t", [0.0, 1.3, 1e9])
def test_blitted_frame_equals_a_full_redraw(scene, t):
    """A frame drawn over the saved background equals the whole figure drawn again, pixel for pixel."""
    fast = world_plot._AnimationFrames(world_plot.validate_scene(scene), dpi=60, blit=True)
    full = world_plot._AnimationFrames(world_plot.validate_scene(scene), dpi=60, blit=False)
    fast.render(0.7)  # an earlier frame must leave nothing behind
    a, b = fast.render(t), full.render(t)
    assert a.shape == b.shape
    assert np.count_nonzero(np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > 2) < 1e-3 * a[..., 0].size
    moved = np.count_nonzero(np.abs(a.astype(int) - fast.render(0.0).astype(int)).max(axis=-1) > 2)
    assert moved == 0 if t == 0.0 else moved > 50  # and the frames do differ as the vehicle moves


def _overflow(fig):
    """How far (in) the drawn artists of ``fig`` reach beyond its edges: (left, bottom, right, top)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    tight = fig.get_tightbbox(canvas.get_renderer())
    width, height = fig.get_size_inches()
    return -tight.x0, -tight.y0, tight.x1 - width, tight.y1 - height


_SHAPES = {  # bounds of worlds of every proportion, and a title long enough to wrap
    "square": ([0, 10, 0, 10, 0, 4], "rubble"),
    "long and flat": ([0, 60, 0, 8, 0, 2], "corridor"),
    "tall": ([0, 4, 0, 4, 0, 30], "shaft"),
    "small": ([-0.5, 0.5, -0.5, 0.5, 0, 0.3], "desk"),
    "long title": ([0, 30, 0, 20, 0, 8], "a title " * 30),
}


def _scaled_scene(scene, shape):
    """``scene``'s flight stretched into the bounds of ``_SHAPES[shape]``, under its title."""
    bounds, title = _SHAPES[shape]
    b = np.asarray(bounds, float)
    unit = lambda p: b[0::2] + np.asarray(p) / [30, 20, 8] * (b[1::2] - b[0::2])  # noqa: E731
    robot = scene["robots"][0]
    robot = dict(robot, path=unit(robot["path"]), planned=dict(robot["planned"], p=unit(robot["planned"]["p"])),
                 flown=dict(robot["flown"], p=unit(robot["flown"]["p"])))
    return dict(scene, bounds=bounds, title=title, boxes=[], polytopes=[], markers=[], robots=[robot])


@pytest.mark.parametrize("shape", list(_SHAPES))
def test_fixed_layout_of_the_views_keeps_every_label_inside(scene, shape):
    """The views are laid out with fixed margins (no layout engine): for worlds of any proportion
    and wrapped titles, no tick label, axis label or title is cut off."""
    assert max(_overflow(plot_tracking(_scaled_scene(scene, shape)))) <= 0.01


@pytest.mark.parametrize("shape", ["square", "tall", "long title"])
def test_world_picture_is_the_tight_bounding_box(scene, shape, tmp_path):
    """The 3-D picture, drawn once and cropped, equals matplotlib's own tight bounding box (which
    draws twice), also when the drawing reaches beyond the canvas (a tall world)."""
    s = _scaled_scene(scene, shape)
    ours = np.asarray(_load(plot_scene(s, tmp_path / "ours.png"))).astype(int)
    plot_scene(s).savefig(tmp_path / "tight.png", bbox_inches="tight", pad_inches=0.2)
    tight = np.asarray(_load(tmp_path / "tight.png")).astype(int)
    assert np.all(np.abs(np.subtract(ours.shape, tight.shape)) <= 2)
    h, w = (min(ours.shape[0], tight.shape[0]) - 2) // 4 * 4, (min(ours.shape[1], tight.shape[1]) - 2) // 4 * 4
    blur = lambda im: im[:h, :w].reshape(h // 4, 4, w // 4, 4, 3).mean(axis=(1, 3))  # noqa: E731
    differ = min(  # matplotlib draws the tight box shifted by a fraction of a pixel: compare 4 x 4 blocks
        np.mean(np.abs(blur(ours[dy:, dx:]) - blur(tight[1:, 1:])).max(axis=-1) > 40) for dy in range(3) for dx in range(3))
    assert differ < 0.01


def test_cropped_png_keeps_the_drawing_and_the_margin(tmp_path):
    """A picture saved cropped is its drawn part plus the margin on every side, pixel for pixel."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(4.0, 3.0), dpi=100)
    fig.patches.append(Rectangle((1.0, 0.5), 1.5, 1.0, transform=fig.dpi_scale_trans, facecolor="#1c7ed6",
                                 edgecolor="none", antialiased=False))
    image = np.asarray(_load(world_plot._finish(fig, tmp_path / "box.png", crop_inches=0.2))).astype(int)
    assert image.shape[:2] == (100 + 2 * 20, 150 + 2 * 20)
    inside = np.all(np.abs(image - [0x1C, 0x7E, 0xD6]) <= 2, axis=-1)
    assert inside[20:120, 20:170].all() and inside.sum() == 100 * 150
