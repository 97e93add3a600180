"""The interactive 3-D viewer: one self-contained ``index.html`` that works offline.

The page embeds the scene (see :mod:`flatpilot.viz.scene`) as JSON and a small renderer of its
own on an HTML canvas: no network, no external file. It shows the obstacles (shaded, depth
sorted), a ground grid with axis labels, each robot's search path, planned and flown
trajectories, the markers, and the vehicle (arms and rotors, oriented by the flown quaternion)
at the current time, with the load and its cable when the scene has one, with play/pause, a
time slider and a legend. Mouse: drag to orbit, shift-drag or right-drag to pan, wheel to zoom,
double-click to frame the world again; keyboard: space plays or pauses, arrows step the time.
*See-through* draws the obstacles translucent, to follow a flight inside a maze or under a ceiling.

Scripts can drive the page through ``window.flatpilotViewer``: ``setTime(t)``, ``time()``,
``timeRange``, ``play()``, ``pause()``, ``isPlaying()``, ``vehiclePosition(i=0)`` (m),
``vehicleRotation(i=0)`` (rotation matrix, body to world, as rows), ``loadPosition(i=0)`` (m;
null without a load), ``camera()``, ``setCamera({azimuth, elevation, distance, target})``,
``setSeeThrough(on)``, ``stats()``.

Examples
--------
>>> import tempfile
>>> from flatpilot.viz.viewer import write_viewer
>>> scene = {"title": "demo", "bounds": [0, 4, 0, 2, 0, 2], "boxes": [[1, 2, 0.5, 1.5, 0, 1]]}
>>> with tempfile.TemporaryDirectory() as folder:
...     out = write_viewer(scene, folder)
...     print(out.name, "flatpilotViewer" in out.read_text(encoding="utf-8"))
index.html True
"""

from __future__ import annotations

import html
import json
from importlib import resources
from pathlib import Path

import numpy as np

from flatpilot.viz.scene import downsample_scene

__all__ = ["write_viewer", "viewer_html"]

_DECIMALS = {"t": 4, "p": 4, "q": 5}

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>@TITLE@</title>
<style>
@CSS@
</style>
</head>
<body>
<div id="fp-app">
  <header id="fp-header">
    <h1>@TITLE@</h1><span id="fp-status">@STATUS@</span>
    <span id="fp-help">drag: orbit &middot; shift-drag: pan &middot; wheel: zoom &middot; double-click: reset</span>
  </header>
  <main id="fp-stage">
    <canvas id="fp-canvas" aria-label="3-D view of the world and the flight"></canvas>
    <div id="fp-hud" class="fp-panel"></div>
    <div id="fp-legend" class="fp-panel"></div>
    <div id="fp-error" hidden></div>
  </main>
  <footer id="fp-controls">
    <button id="fp-play" type="button">Play</button>
    <input id="fp-slider" type="range" aria-label="time">
    <span id="fp-time"></span>
    <label>speed <select id="fp-speed">
      <option value="0.25">0.25&times;</option><option value="0.5">0.5&times;</option>
      <option value="1" selected>1&times;</option><option value="2">2&times;</option>
      <option value="4">4&times;</option><option value="8">8&times;</option>
    </select></label>
    <button id="fp-see-through" type="button" aria-pressed="false" title="draw the obstacles translucent">See-through</button>
    <button id="fp-reset" type="button">Reset view</button>
  </footer>
</div>
<script>
window.addEventListener("error", function (ev) {
  var box = document.getElementById("fp-error");
  box.textContent = "The viewer failed: " + ev.message;
  box.hidden = false;
});
</script>
<script id="flatpilot-scene" type="application/json">@SCENE@</script>
<script>
@JS@
</script>
</body>
</html>
"""


def viewer_html(scene, *, max_samples: int = 4000) -> str:
    """The viewer page for ``scene`` as one HTML string.

    Parameters
    ----------
    scene : Mapping
        A scene (see :mod:`flatpilot.viz.scene`); validated here.
    max_samples : int, optional
        Planned and flown series longer than this are thinned evenly in time (default 4000).

    Returns
    -------
    str
        A complete HTML document with the scene, the style and the script inlined.

    Raises
    ------
    InvalidInput
        When the scene is malformed (the message names the key).
    """
    scene = downsample_scene(scene, max_samples)
    replacements = {
        "@TITLE@": html.escape(scene["title"]),
        "@STATUS@": html.escape(scene["status"]),
        "@CSS@": _asset("viewer.css"),
        "@SCENE@": _json_in_html(_jsonable(scene)),
        "@JS@": _asset("viewer.js"),
    }
    page = _PAGE
    for key, value in replacements.items():
        page = page.replace(key, value)
    return page


def write_viewer(scene, path, *, max_samples: int = 4000) -> Path:
    """Write the self-contained interactive viewer for ``scene``.

    Parameters
    ----------
    scene : Mapping
        A scene (see :mod:`flatpilot.viz.scene`).
    path : str or os.PathLike
        The HTML file to write, or an existing directory (then ``index.html`` inside it).
    max_samples : int, optional
        Longest planned or flown series kept (default 4000); longer ones are thinned evenly.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    InvalidInput
        When the scene is malformed; nothing is written then.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "index.html"
    page = viewer_html(scene, max_samples=max_samples)
    path.write_text(page, encoding="utf-8")
    return path


def _asset(name: str) -> str:
    """A packaged asset, with ``</`` written ``<\\/`` (the same string in JavaScript) so it cannot end its block."""
    text = resources.files("flatpilot.viz").joinpath("assets", name).read_text(encoding="utf-8")
    return text.replace("</", "<\\/")


def _json_in_html(data) -> str:
    """Compact JSON with ``<``, ``>`` and ``&`` escaped, safe inside a ``<script>`` element."""
    text = json.dumps(data, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _jsonable(scene: dict) -> dict:
    """The validated scene as plain lists, rounded to sub-millimetre precision to keep the page small."""
    out = dict(scene)
    out["bounds"] = np.round(scene["bounds"], 6).tolist()
    out["boxes"] = np.round(scene["boxes"], 6).tolist()
    out["polytopes"] = [{"vertices": np.round(p["vertices"], 6).tolist(), "faces": p["faces"]} for p in scene["polytopes"]]
    out["markers"] = [{**m, "position": np.round(m["position"], 6).tolist()} for m in scene["markers"]]
    out["robots"] = [_robot_jsonable(r) for r in scene["robots"]]
    return out


def _robot_jsonable(robot: dict) -> dict:
    out = dict(robot)
    # optional parts a robot does not have are left out: such a robot is written as before
    if robot["load"] is None:
        del out["load"], out["load_radius"]
    if robot["estimate"] is None:
        del out["estimate"]
    if not robot["ellipses"]:
        del out["ellipses"], out["ellipse_scale"]
    if robot["path"] is not None:
        out["path"] = np.round(robot["path"], 6).tolist()
    for key in ("planned", "flown", "load", "estimate"):
        if robot[key] is not None:
            out[key] = {k: np.round(v, _DECIMALS[k]).tolist() for k, v in robot[key].items()}
    if robot["ellipses"]:
        out["ellipses"] = [np.round(e, _DECIMALS["p"] + 2).tolist() for e in robot["ellipses"]]
    return out
