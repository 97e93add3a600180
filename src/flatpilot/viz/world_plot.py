"""Pictures of a scene with matplotlib: the 3-D world, top and side views, and an animation.

Every function takes a scene (see :mod:`flatpilot.viz.scene`) and draws the obstacles, each
robot's search path (grey, dashed), planned trajectory (blue, dashed) and flown trajectory
(orange), and the markers, in the same colours as the interactive viewer. matplotlib is imported
inside the functions, with figures made directly (no pyplot, no global state), so these run
headless and in threads.

Examples
--------
>>> import tempfile, pathlib
>>> from flatpilot.viz.world_plot import plot_scene
>>> scene = {"bounds": [0, 4, 0, 2, 0, 2], "boxes": [[1, 2, 0.5, 1.5, 0, 1]]}
>>> with tempfile.TemporaryDirectory() as folder:
...     print(plot_scene(scene, pathlib.Path(folder) / "world.png").stat().st_size > 10_000)
True
"""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import numpy as np

from flatpilot.errors import InvalidInput, MissingDependency, check_positive
from flatpilot.geometry import quat_to_rotmat
from flatpilot.viz.scene import scene_time_range, validate_scene

__all__ = ["plot_scene", "plot_tracking", "animate_scene"]

OBSTACLE_RGB = np.array([124, 138, 156]) / 255
LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
ROBOT_COLORS = [("#1c7ed6", "#e8590c"), ("#7048e8", "#2b8a3e"), ("#0c8599", "#c2255c"), ("#5f3dc4", "#e67700")]
PATH_COLOR = "#6c757d"
LOAD_COLOR = "#f59f00"
MARKER_COLORS = ["#2f9e44", "#f08c00", "#1098ad", "#ae3ec9", "#d6336c"]

_BOX_FACES = (  # corner indices (bit 0: x max, bit 1: y max, bit 2: z max) and outward normal
    ((0, 2, 6, 4), (-1, 0, 0)), ((1, 5, 7, 3), (1, 0, 0)), ((0, 4, 5, 1), (0, -1, 0)),
    ((2, 3, 7, 6), (0, 1, 0)), ((0, 1, 3, 2), (0, 0, -1)), ((4, 6, 7, 5), (0, 0, 1)),
)


#: Largest team whose every robot gets legend entries (a swarm's legend would hide the plot).
LEGEND_ROBOTS = 6

def plot_scene(scene, path=None, *, figsize=(9.0, 6.5), dpi=110, elevation=30.0, azimuth=-70.0):
    """A 3-D picture of the world with every robot's path, planned and flown trajectories.

    Parameters
    ----------
    scene : Mapping
        A scene (see :mod:`flatpilot.viz.scene`).
    path : str or os.PathLike, optional
        Where to save the picture (format from the suffix, e.g. ``.png``).
    figsize : tuple of float, optional
        Figure size (in).
    dpi : float, optional
        Resolution of the saved picture (dots per inch).
    elevation, azimuth : float, optional
        Camera angles (degrees, matplotlib's ``view_init`` convention).

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
        The file written when ``path`` is given, else the figure.
    """
    scene = validate_scene(scene)
    fig, ax = _world_axes(scene, figsize, dpi, elevation, azimuth)
    handles = _draw_robots_3d(ax, scene, faded=False)
    handles += _draw_markers_3d(ax, scene)
    if handles and len(scene["robots"]) <= LEGEND_ROBOTS:
        ax.legend(handles=_obstacle_handle(scene) + handles, loc="upper left", fontsize=8, framealpha=0.9)
    return _finish(fig, path, crop_inches=0.2)


def plot_tracking(scene, path=None, *, figsize=None, dpi=110):
    """Top (x-y) and side (x-z) views of the world with the paths and trajectories.

    Parameters
    ----------
    scene : Mapping
        A scene (see :mod:`flatpilot.viz.scene`).
    path : str or os.PathLike, optional
        Where to save the picture.
    figsize : tuple of float, optional
        Figure size (in); by default 8 in wide and as tall as the world's proportions need.
    dpi : float, optional
        Resolution (dots per inch).

    Returns
    -------
    pathlib.Path or matplotlib.figure.Figure
        The file written when ``path`` is given, else the figure.
    """
    from matplotlib.figure import Figure

    scene = validate_scene(scene)
    b = scene["bounds"]
    heights = [b[3] - b[2], max(b[5] - b[4], 0.25 * (b[3] - b[2]))]
    if figsize is None:
        figsize = (8.0, float(np.clip(8.0 * 0.8 * sum(heights) / (b[1] - b[0]) + 1.6, 4.0, 11.0)))
    title = _title(scene)
    fig = Figure(figsize=figsize, dpi=dpi)
    top, side = fig.subplots(2, 1, gridspec_kw=_stacked_margins(figsize, title.count("\n") + 1, heights))
    for ax, axes, name in ((top, (0, 1), "top view"), (side, (0, 2), "side view")):
        _draw_plane_view(ax, scene, axes)
        ax.set_title(f"{name} ({'xyz'[axes[0]]}-{'xyz'[axes[1]]})", fontsize=10)
    if scene["robots"] and len(scene["robots"]) <= LEGEND_ROBOTS and top.get_legend_handles_labels()[0]:
        top.legend(loc="upper left", fontsize=8, framealpha=0.9)
    fig.suptitle(title, fontsize=11, y=1 - _TITLE_TOP / figsize[1], va="top")
    return _finish(fig, path)


_TITLE_TOP = 0.1  # in, from the figure's top edge to its title


def _stacked_margins(figsize, title_lines, heights):
    """Grid-spec margins (figure fractions) for two axes stacked under a title: fixed sizes in inches
    that fit the tick labels, axis labels and titles (cheaper than a computed layout)."""
    width, height = figsize
    top = _TITLE_TOP + 0.2 * title_lines + 0.35  # in: the suptitle's lines and the top axes' title
    bottom, gap = 0.5, 0.75  # in: x label under the lower axes; x label and title between the axes
    axes = max(height - top - bottom - gap, 0.5)
    return {"left": 0.8 / width, "right": 1 - 0.25 / width, "bottom": bottom / height, "top": 1 - top / height,
            "hspace": gap / (axes / 2), "height_ratios": heights}


def animate_scene(scene, path, *, fps=15, max_frames=60, dpi=80):
    """An animation of the flight over the 3-D world: GIF (Pillow) or MP4 (ffmpeg).

    The world is rendered once; each frame restores that picture and draws only the flown
    trail, the vehicle (arms and rotors oriented by the flown attitude, enlarged like the
    viewer's) and the clock over it (blitting), so a frame costs little. The frames span the whole flight evenly in time; a GIF uses one palette for all
    frames (no flicker, small file).

    Parameters
    ----------
    scene : Mapping
        A scene (see :mod:`flatpilot.viz.scene`).
    path : str or os.PathLike
        The file to write; ``.gif`` or ``.mp4``.
    fps : float, optional
        Frames per second of the animation (default 15).
    max_frames : int, optional
        Number of frames (default 60), at least 1.
    dpi : float, optional
        Resolution (dots per inch) of a 6.4 in x 4.8 in frame (default 80: 512 x 384 pixels).

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    InvalidInput
        On a malformed scene, another suffix, ``fps <= 0`` or ``max_frames < 1``.
    MissingDependency
        For ``.mp4`` when ``ffmpeg`` is not on ``PATH``.
    """
    scene = validate_scene(scene)
    path = Path(path)
    fps = check_positive("fps", fps)
    if int(max_frames) < 1:
        raise InvalidInput(f"max_frames: must be at least 1, got {max_frames!r}")
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise InvalidInput(f"path: expected a .gif or .mp4 file, got {path.name!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise MissingDependency("an MP4 animation needs ffmpeg on PATH (e.g. apt-get install ffmpeg); write a .gif instead")
    times = np.linspace(*scene_time_range(scene), int(max_frames))
    frames = _AnimationFrames(scene, dpi, blit=suffix == ".gif")
    if suffix == ".gif":
        _write_gif([frames.render(t) for t in times], path, fps)
    else:
        _write_mp4(frames, times, path, fps, dpi)
    return path


def _write_gif(images, path, fps):
    """Save RGBA frames ``(H, W, 4)`` (opaque) as a looping GIF quantized to the palette of the middle frame."""
    from PIL import Image

    pictures = [Image.fromarray(im).convert("RGB") for im in images]
    palette = pictures[len(pictures) // 2].quantize(colors=256, method=Image.Quantize.FASTOCTREE)
    indexed = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in pictures]
    indexed[0].save(path, save_all=True, append_images=indexed[1:], duration=round(1000 / fps), loop=0, optimize=False)


def _write_mp4(frames, times, path, fps, dpi):
    from matplotlib.animation import FFMpegWriter

    writer = FFMpegWriter(fps=fps, codec="h264", extra_args=["-pix_fmt", "yuv420p"])
    with writer.saving(frames.fig, str(path), dpi=dpi):
        for t in times:
            frames.update(t)
            writer.grab_frame()


class _AnimationFrames:
    """The world drawn once as a background image, with the moving parts as 2-D artists over it.

    With ``blit``, the background (world and static labels) is rasterized once and each
    :meth:`render` restores it and draws only the moving artists; without, the whole figure is
    drawn by whoever saves it (a movie writer).
    """

    def __init__(self, scene, dpi, blit=False):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.scene = scene
        self.scale = 2 * _vehicle_scale(scene)
        world, ax = _world_axes(scene, (6.4, 4.8), dpi, 30.0, -70.0, zoom=1.0, title=textwrap.shorten(scene["title"], 70))
        _draw_robots_3d(ax, scene, faded=True)
        _draw_markers_3d(ax, scene)
        FigureCanvasAgg(world).draw()
        background = np.asarray(world.canvas.buffer_rgba()).copy()
        height, width = background.shape[:2]
        self.project = _pixel_projector(ax, height)
        self.fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        FigureCanvasAgg(self.fig)
        self.fig.figimage(background, origin="upper", zorder=-1)
        overlay = self.fig.add_axes((0, 0, 1, 1))
        overlay.set_xlim(0, width)
        overlay.set_ylim(height, 0)
        overlay.set_axis_off()
        self.robots = [self._artists(overlay, robot, i) for i, robot in enumerate(scene["robots"])]
        self.clock = overlay.text(0.98, 0.03, "", transform=overlay.transAxes, ha="right", fontsize=10,
                                  bbox={"facecolor": "white", "edgecolor": "#dee2e6", "boxstyle": "round"})
        if self.scale > 1:
            overlay.text(0.02, 0.03, f"vehicle drawn \u00d7{self.scale:g}", transform=overlay.transAxes,
                         fontsize=8, color="#6c757d")
        self.overlay = overlay
        self.moving = [self.clock] + [parts[k] for parts in self.robots for k in ("trail", "lines", "shapes")]
        self.clean = None
        if blit:
            for artist in self.moving:
                artist.set_animated(True)
            self.fig.canvas.draw()
            self.clean = self.fig.canvas.copy_from_bbox(self.fig.bbox)

    def _artists(self, ax, robot, index):
        from matplotlib.collections import LineCollection, PolyCollection

        flown_color = ROBOT_COLORS[index % len(ROBOT_COLORS)][1]
        trail, = ax.plot([], [], color=flown_color, lw=2.2, solid_capstyle="round")
        lines = ax.add_collection(LineCollection([], colors="#212529", linewidths=2.0))
        shapes = ax.add_collection(PolyCollection([], edgecolors="#343a40", linewidths=0.8))
        return {"robot": robot, "trail": trail, "lines": lines, "shapes": shapes}

    def update(self, t):
        """Move every vehicle and trail to time ``t`` (s)."""
        for parts in self.robots:
            robot = parts["robot"]
            pose = _pose_at(robot, t)
            if pose is None:
                continue
            flown = robot["flown"]
            if flown is not None:
                k = int(np.searchsorted(flown["t"], t, side="right"))
                trail = self.project(np.vstack([flown["p"][:k], pose[0]]))
                parts["trail"].set_data(trail[:, 0], trail[:, 1])
            segments, polygons, colors = _vehicle_geometry(robot, *pose, self.scale)
            if robot["load"] is not None:
                segments, polygons, colors = _with_load(robot, t, pose[0], segments, polygons, colors)
            parts["lines"].set_segments([self.project(seg) for seg in segments])
            parts["shapes"].set_verts([self.project(poly) for poly in polygons])
            parts["shapes"].set_facecolors(colors)
        self.clock.set_text(f"t = {t:.2f} s")

    def render(self, t):
        """The frame at time ``t`` (s) as an RGBA array ``(H, W, 4)``."""
        self.update(t)
        canvas = self.fig.canvas
        if self.clean is None:
            canvas.draw()
        else:
            canvas.restore_region(self.clean)
            for artist in self.moving:
                self.overlay.draw_artist(artist)
        return np.array(self.fig.canvas.buffer_rgba())  # one contiguous copy; a channel slice copies 10x slower


def _finish(fig, path, crop_inches=None):
    """Save ``fig`` to ``path`` and return the path (the figure without a path).

    With ``crop_inches``, the picture is cut to the tight bounding box of what is drawn and that
    margin (a PNG is drawn once for it, other formats by matplotlib, which draws twice).
    """
    if path is None:
        return fig
    path = Path(path)
    if crop_inches is None:
        fig.savefig(path)
    elif path.suffix.lower() == ".png":
        _save_cropped_png(fig, path, crop_inches)
    else:
        fig.savefig(path, bbox_inches="tight", pad_inches=crop_inches)
    return path


def _save_cropped_png(fig, path, pad_inches):
    """Draw ``fig`` once on the Agg canvas and save its tight bounding box, ``pad_inches`` around, as
    a PNG (matplotlib's ``bbox_inches="tight"``, which draws twice, when something is drawn beyond
    the canvas)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    tight = fig.get_tightbbox(canvas.get_renderer())  # in
    width, height = fig.get_size_inches()
    if tight.x0 < 0 or tight.y0 < 0 or tight.x1 > width or tight.y1 > height:
        fig.savefig(path, bbox_inches="tight", pad_inches=pad_inches)
        return
    rgba = np.asarray(canvas.buffer_rgba())
    dpi, pad = fig.dpi, int(np.ceil(pad_inches * fig.dpi))
    framed = np.empty((rgba.shape[0] + 2 * pad, rgba.shape[1] + 2 * pad, 4), np.uint8)  # room for the margin
    framed[:] = np.round(np.asarray(fig.get_facecolor()) * 255).astype(np.uint8)
    framed[pad:pad + rgba.shape[0], pad:pad + rgba.shape[1]] = rgba
    left, right = int(round((tight.x0 - pad_inches) * dpi)), int(round((tight.x1 + pad_inches) * dpi))
    top, bottom = int(round((height - tight.y1 - pad_inches) * dpi)), int(round((height - tight.y0 + pad_inches) * dpi))
    Image.fromarray(framed[pad + top:pad + bottom, pad + left:pad + right]).save(path, format="png", dpi=(dpi, dpi))


def _title(scene, width=90):
    """The scene's title and status, wrapped to lines of at most ``width`` characters."""
    text = scene["title"] + (f" - {scene['status']}" if scene["status"] else "")
    return textwrap.fill(text, width)


def _world_axes(scene, figsize, dpi, elevation, azimuth, zoom=1.15, title=None):
    """A figure with one 3-D axes showing the bounds, the obstacles and equal scales."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    b = scene["bounds"]
    fig = Figure(figsize=figsize, dpi=dpi)
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    ax.set_xlim(b[0], b[1])
    ax.set_ylim(b[2], b[3])
    ax.set_zlim(b[4], b[5])
    ax.set_box_aspect((b[1] - b[0], b[3] - b[2], b[5] - b[4]), zoom=zoom)
    ax.view_init(elev=elevation, azim=azimuth)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_pane_color((0.96, 0.97, 0.98, 1.0))
        axis.set_major_locator(MaxNLocator(6, steps=[1, 2, 5, 10]))
    size = 11 if title is None else 10
    title = _title(scene) if title is None else title
    fig.suptitle(title, fontsize=size, y=1 - _TITLE_TOP / figsize[1], va="top")
    polygons, normals = _obstacle_faces(scene)
    if polygons:
        shade = 0.5 + 0.5 * np.clip(np.asarray(normals) @ LIGHT, 0, None)
        colors = np.column_stack([shade[:, None] * OBSTACLE_RGB, np.full(len(shade), 0.92)])
        ax.add_collection3d(Poly3DCollection(polygons, facecolors=colors, edgecolors=(0.13, 0.15, 0.16, 0.3),
                                             linewidths=0.3, zorder=1))
    fig.subplots_adjust(left=0, right=1, bottom=0.02, top=1 - (2 * _TITLE_TOP + 0.2 * (title.count("\n") + 1)) / figsize[1])
    return fig, ax


def _obstacle_faces(scene):
    """Every obstacle face as a polygon ``(n, 3)`` with its outward unit normal."""
    polygons, normals = [], []
    for box in scene["boxes"]:
        corners = np.array([[box[i & 1], box[2 + (i >> 1 & 1)], box[4 + (i >> 2 & 1)]] for i in range(8)])
        for idx, normal in _BOX_FACES:
            polygons.append(corners[list(idx)])
            normals.append(normal)
    for poly in scene["polytopes"]:
        vertices = poly["vertices"]
        middle = vertices.mean(axis=0)
        for face in poly["faces"]:
            pts = vertices[face]
            normal = np.cross(pts[1] - pts[0], pts[2] - pts[0])
            normal = normal / (np.linalg.norm(normal) or 1.0)
            polygons.append(pts)
            normals.append(normal if normal @ (pts.mean(axis=0) - middle) >= 0 else -normal)
    return polygons, normals


def _obstacle_handle(scene):
    from matplotlib.patches import Patch

    if not (len(scene["boxes"]) or scene["polytopes"]):
        return []
    return [Patch(facecolor=OBSTACLE_RGB, edgecolor="#495057", label="obstacles")]


def _series_styles(index):
    planned, flown = ROBOT_COLORS[index % len(ROBOT_COLORS)]
    return {
        "path": {"color": PATH_COLOR, "ls": "--", "lw": 1.3, "marker": "o", "ms": 3, "zorder": 3},
        "planned": {"color": planned, "ls": (0, (5, 3)), "lw": 1.6, "zorder": 3.2},
        "flown": {"color": flown, "lw": 2.2, "zorder": 3.1},
        "load": {"color": LOAD_COLOR, "lw": 1.6, "zorder": 3.05},
    }


def _robot_series(scene):
    """(key, points (K, 3), style, label) for each drawn line, in drawing order."""
    many = len(scene["robots"]) > 1
    names = {"path": "search path", "planned": "planned", "flown": "flown", "load": "load (flown)"}
    for i, robot in enumerate(scene["robots"]):
        styles = _series_styles(i)
        for key in ("path", "planned", "flown", "load"):
            data = robot[key]
            if data is not None:
                points = data if key == "path" else data["p"]
                label = f"{robot['name']}: {names[key]}" if many else names[key]
                yield key, points, styles[key], label


def _draw_robots_3d(ax, scene, faded):
    handles = []
    for key, p, style, label in _robot_series(scene):
        alpha = 0.3 if faded and key == "flown" else 1.0
        line, = ax.plot(p[:, 0], p[:, 1], p[:, 2], label=label, alpha=alpha, **style)
        handles.append(line)
        if key == "flown" and not faded:
            ax.scatter(*p[-1], color=style["color"], s=25, zorder=4, depthshade=False)
    return handles


def _draw_markers_3d(ax, scene):
    handles = []
    angles = np.linspace(0, 2 * np.pi, 41)
    for i, marker in enumerate(scene["markers"]):
        color = MARKER_COLORS[i % len(MARKER_COLORS)]
        x, y, z = marker["position"]
        r = marker["radius"]
        line, = ax.plot(x + r * np.cos(angles), y + r * np.sin(angles), np.full_like(angles, z),
                        color=color, lw=2, zorder=4, label=marker["name"])
        ax.text(x, y, z + r + 0.04 * (scene["bounds"][5] - scene["bounds"][4]), marker["name"], color=color, fontsize=8,
                ha="center", zorder=5)
        handles.append(line)
    return handles


def _draw_plane_view(ax, scene, axes):
    """Obstacles, lines and markers projected on the plane of world ``axes`` (two of 0, 1, 2)."""
    from matplotlib.patches import Circle, Polygon, Rectangle

    i, j = axes
    b = scene["bounds"]
    for box in scene["boxes"]:
        ax.add_patch(Rectangle((box[2 * i], box[2 * j]), box[2 * i + 1] - box[2 * i], box[2 * j + 1] - box[2 * j],
                               facecolor=(*OBSTACLE_RGB, 0.45), edgecolor=(*OBSTACLE_RGB * 0.6, 0.6), lw=0.5))
    for poly in scene["polytopes"]:
        ax.add_patch(Polygon(_hull_2d(poly["vertices"][:, [i, j]]), facecolor=(*OBSTACLE_RGB, 0.45),
                             edgecolor=(*OBSTACLE_RGB * 0.6, 0.6), lw=0.5))
    for _, p, style, label in _robot_series(scene):
        ax.plot(p[:, i], p[:, j], label=label, **style)
    for k, marker in enumerate(scene["markers"]):
        color = MARKER_COLORS[k % len(MARKER_COLORS)]
        centre = marker["position"][[i, j]]
        if j == 1:
            ax.add_patch(Circle(centre, marker["radius"], facecolor=color + "40", edgecolor=color, lw=1.5, zorder=4))
        else:
            ax.plot(centre[0] + marker["radius"] * np.array([-1, 1]), [centre[1]] * 2, color=color, lw=3, zorder=4)
        ax.annotate(marker["name"], centre, xytext=(0, 6), textcoords="offset points", ha="center",
                    color=color, fontsize=8, zorder=5)
    ax.set_xlim(b[2 * i], b[2 * i + 1])
    ax.set_ylim(b[2 * j], b[2 * j + 1])
    ax.set_aspect("equal")
    ax.set_xlabel(f"{'xyz'[i]} (m)")
    ax.set_ylabel(f"{'xyz'[j]} (m)")
    ax.grid(True, color="#dee2e6", lw=0.6)
    ax.set_axisbelow(True)


def _hull_2d(points):
    """Vertices of the convex hull of ``points (n, 2)`` in order (the points themselves if degenerate)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return points[ConvexHull(points).vertices]
    except QhullError:
        return points


def _pixel_projector(ax, height):
    """Function mapping world points ``(n, 3)`` to pixel coordinates ``(n, 2)`` of the drawn 3-D axes."""
    M = ax.M
    transform = ax.transData

    def project(points):
        points = np.atleast_2d(points)
        h = np.column_stack([points, np.ones(len(points))]) @ M.T
        xy = transform.transform(h[:, :2] / h[:, 3:4])
        return np.column_stack([xy[:, 0], height - xy[:, 1]])

    return project


def _vehicle_scale(scene):
    """Enlargement (1, 2, 5, 10, ...) that makes a vehicle visible at the world's scale, as the viewer does."""
    b = scene["bounds"]
    diag = float(np.linalg.norm(b[1::2] - b[0::2]))
    arms = [r["arm_length"] for r in scene["robots"]] or [diag]
    want = 0.03 * diag / min(arms)
    if want <= 1:
        return 1.0
    p = 10.0 ** np.floor(np.log10(want))
    return p * (5 if want / p >= 5 else 2 if want / p >= 2 else 1)


def _pose_at(robot, t):
    """Position (3,) and rotation matrix (3, 3) of ``robot`` at time ``t`` (s), or None without any position."""
    series = robot["flown"] or robot["planned"]
    if series is None:
        return None if robot["path"] is None else (robot["path"][0], np.eye(3))
    times = series["t"]
    p = np.array([np.interp(t, times, series["p"][:, k]) for k in range(3)])
    if "q" not in series:
        return p, np.eye(3)
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
    k1 = min(k + 1, len(times) - 1)
    w = 0.0 if times[k1] <= times[k] else float(np.clip((t - times[k]) / (times[k1] - times[k]), 0, 1))
    q0, q1 = series["q"][k], series["q"][k1]
    q = (1 - w) * q0 + w * (1.0 if q0 @ q1 >= 0 else -1.0) * q1
    return p, quat_to_rotmat(q / np.linalg.norm(q))


def _with_load(robot, t, p, segments, polygons, colors):
    """The vehicle's drawing with the cable from ``p`` to the load at time ``t`` and the load's ring."""
    load = robot["load"]
    q = np.array([np.interp(t, load["t"], load["p"][:, k]) for k in range(3)])
    a = np.linspace(0, 2 * np.pi, 16)
    ring = q + robot["load_radius"] * np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    return (np.concatenate([np.asarray(segments).reshape(-1, 2, 3), [[p, q]]]), [*polygons, ring],
            [*colors, LOAD_COLOR])


def _vehicle_geometry(robot, p, R, scale):
    """Line segments ``(n, 2, 3)``, polygons (each ``(k, 3)``) and the polygons' colours drawing a vehicle.

    A quadrotor is its arms and rotor rings (front rotors first, red); a ground robot its chassis
    and a heading arrow.
    """
    length = robot["arm_length"] * scale
    if robot["frame"] == "ground":
        chassis = length * np.array([[1, 0.7, 0], [-1, 0.7, 0], [-1, -0.7, 0], [1, -0.7, 0]])
        arrow = length * np.array([[1.35, 0, 0], [0.45, 0.45, 0], [0.45, -0.45, 0]])
        return np.zeros((0, 2, 3)), [p + chassis @ R.T, p + arrow @ R.T], ["#e8590c73", "#e03131"]
    h = np.sqrt(0.5)
    if robot["frame"] == "+":
        dirs = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], dtype=float)
    else:
        dirs = np.array([[h, h, 0], [h, -h, 0], [-h, -h, 0], [-h, h, 0]])
    dirs = dirs[np.argsort(-dirs[:, 0], kind="stable")]
    centres = p + length * dirs @ R.T
    arms = np.stack([np.broadcast_to(p, centres.shape), centres], axis=1)
    a = np.linspace(0, 2 * np.pi, 20)
    ring = 0.45 * length * (np.cos(a)[:, None] * R[:, 0] + np.sin(a)[:, None] * R[:, 1])
    colors = ["#e0313166" if d[0] > 0.1 else "#49505766" for d in dirs]
    return arms, centres[:, None, :] + ring[None], colors
