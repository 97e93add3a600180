"""Scenes for the visualization tests (a rubble field, a flight through it, a landing pad)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation


def make_scene(n_boxes=280, n_samples=5000, seed=3):
    """A 30 m x 20 m x 8 m world, the boxes of ``n_boxes`` random ones that are off the flight corridor
    (209 of the default 280), one flight of ``n_samples`` samples."""
    rng = np.random.default_rng(seed)
    lo = rng.uniform([0, 0, 0], [28, 18, 0], size=(n_boxes, 3))
    size = rng.uniform([0.4, 0.4, 0.5], [2.0, 2.0, 6.0], size=(n_boxes, 3))
    boxes = np.column_stack([lo[:, 0], lo[:, 0] + size[:, 0], lo[:, 1], lo[:, 1] + size[:, 1], lo[:, 2], size[:, 2]])
    centre_y = 3 + 14 * (np.clip(boxes[:, 0] / 30, 0, 1))
    boxes = boxes[np.abs((boxes[:, 2] + boxes[:, 3]) / 2 - centre_y) > 2.5]
    t = np.linspace(0.0, 12.0, n_samples)
    s = t / 12.0
    p = np.column_stack([2 + 25 * s, 3 + 14 * s + 1.5 * np.sin(2 * np.pi * s), 1 + 3 * np.sin(np.pi * s)])
    tilt = Rotation.from_euler("zyx", np.column_stack([0.5 * s, 0.3 * np.sin(6 * s), 0.2 * np.cos(5 * s)]))
    return {
        "title": "rubble: flight to the landing pad",
        "bounds": [0, 30, 0, 20, 0, 8],
        "boxes": boxes.tolist(),
        "polytopes": [{
            "vertices": [[10, 1, 0], [12, 1, 0], [11, 2.5, 0], [11, 1.5, 2]],
            "faces": [[0, 1, 2], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
        }],
        "markers": [{"name": "start", "position": p[0].tolist(), "radius": 0.5},
                    {"name": "pad", "position": [27, 17, 0], "radius": 0.8}],
        "robots": [{
            "name": "quadrotor", "arm_length": 0.17, "frame": "x",
            "path": p[:: max(1, n_samples // 8)].tolist() + [p[-1].tolist()],
            "planned": {"t": t[::5].tolist(), "p": (p[::5] + 0.05).tolist()},
            "flown": {"t": t, "p": p, "q": tilt.as_quat()},
        }],
        "status": "landed 3 cm from the pad",
    }


@pytest.fixture
def scene():
    return make_scene(n_boxes=60, n_samples=600)


@pytest.fixture(scope="session")
def big_scene():
    return make_scene()
