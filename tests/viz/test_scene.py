"""Scene validation names the bad key; downsampling keeps the ends and spreads samples evenly in time."""

import copy

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.viz.scene import downsample_indices, downsample_scene, scene_time_range, validate_scene


def _set(scene, keys, value):
    target = scene
    for key in keys[:-1]:
        target = target[key]
    target[keys[-1]] = value
    return scene


def _drop(scene, keys):
    target = scene
    for key in keys[:-1]:
        target = target[key]
    del target[keys[-1]]
    return scene


def test_defaults_are_filled_and_arrays_normalized(scene):
    minimal = validate_scene({"bounds": [0, 1, 0, 1, 0, 1]})
    assert minimal["title"] == "flatpilot" and minimal["status"] == ""
    assert minimal["boxes"].shape == (0, 6) and minimal["robots"] == [] and minimal["markers"] == []
    full = validate_scene(scene)
    flown = full["robots"][0]["flown"]
    assert flown["p"].shape == (600, 3) and flown["q"].shape == (600, 4)
    np.testing.assert_allclose(np.linalg.norm(flown["q"], axis=1), 1.0)
    assert full["robots"][0]["planned"]["t"].shape == (120,)


def test_validation_copies_and_normalizes_quaternions(scene):
    scene["robots"][0]["flown"]["q"] = 3.0 * np.asarray(scene["robots"][0]["flown"]["q"])
    before = copy.deepcopy(scene)
    out = validate_scene(scene)
    np.testing.assert_allclose(np.linalg.norm(out["robots"][0]["flown"]["q"], axis=1), 1.0)
    np.testing.assert_array_equal(scene["robots"][0]["flown"]["q"], before["robots"][0]["flown"]["q"])


@pytest.mark.parametrize("keys, value, named", [
    (("bounds",), [0, 1, 0, 1, 0], 'scene["bounds"]'),
    (("bounds",), [0, 1, 2, 1, 0, 1], 'scene["bounds"]'),
    (("bounds",), [0, 1, 0, 1, 0, float("nan")], 'scene["bounds"]'),
    (("title",), 3, 'scene["title"]'),
    (("status",), None, 'scene["status"]'),
    (("boxes",), "boxes", 'scene["boxes"]'),
    (("boxes", 2), [0, 1, 0, 1, 0], 'scene["boxes"][2]'),
    (("boxes", 3), [1, 0, 0, 1, 0, 1], 'scene["boxes"][3]'),
    (("polytopes", 0, "faces", 1), [0, 1], 'scene["polytopes"][0]["faces"][1]'),
    (("polytopes", 0, "faces", 2), [0, 1, 9], 'scene["polytopes"][0]["faces"][2]'),
    (("polytopes", 0, "vertices"), [[0, 0], [1, 1]], 'scene["polytopes"][0]["vertices"]'),
    (("markers", 1, "radius"), -0.5, 'scene["markers"][1]["radius"]'),
    (("markers", 1, "position"), [1, 2], 'scene["markers"][1]["position"]'),
    (("robots",), {"name": "r"}, 'scene["robots"]'),
    (("robots", 0, "arm_length"), 0.0, 'scene["robots"][0]["arm_length"]'),
    (("robots", 0, "arm_length"), True, 'scene["robots"][0]["arm_length"]'),
    (("robots", 0, "frame"), "h", 'scene["robots"][0]["frame"]'),
    (("robots", 0, "path"), [], 'scene["robots"][0]["path"]'),
    (("robots", 0, "planned", "p"), [[0, 0, 0]], 'scene["robots"][0]["planned"]["p"]'),
    (("robots", 0, "flown", "t"), list(range(600))[::-1], 'scene["robots"][0]["flown"]["t"]'),
    (("robots", 0, "flown", "q"), np.zeros((600, 4)), 'scene["robots"][0]["flown"]["q"]'),
    (("robots", 0, "flown", "q"), np.ones((600, 3)), 'scene["robots"][0]["flown"]["q"]'),
    (("robots", 0, "flown", "wind"), [0], 'scene["robots"][0]["flown"]'),
    (("robots", 0, "colour"), "red", 'scene["robots"][0]'),
    (("robots", 0, "load"), {"t": [0.0, 1.0], "p": [[0, 0, 0]]}, 'scene["robots"][0]["load"]["p"]'),
    (("robots", 0, "load"), {"t": [1.0, 0.0], "p": [[0, 0, 0], [1, 1, 1]]}, 'scene["robots"][0]["load"]["t"]'),
    (("robots", 0, "load_radius"), -0.1, 'scene["robots"][0]["load_radius"]'),
    (("robots", 0, "load_radius"), float("inf"), 'scene["robots"][0]["load_radius"]'),
    (("camera",), {}, "scene: unknown key 'camera'"),
])
def test_bad_values_name_their_key(scene, keys, value, named):
    with pytest.raises(InvalidInput) as err:
        validate_scene(_set(scene, keys, value))
    assert str(err.value).startswith(named), str(err.value)


@pytest.mark.parametrize("keys, named", [
    (("bounds",), 'scene["bounds"]: missing'),
    (("robots", 0, "frame"), 'scene["robots"][0]["frame"]: missing'),
    (("robots", 0, "flown", "q"), 'scene["robots"][0]["flown"]["q"]: missing'),
    (("markers", 0, "position"), 'scene["markers"][0]["position"]: missing'),
])
def test_missing_keys_are_named(scene, keys, named):
    with pytest.raises(InvalidInput, match=named.replace("[", r"\[")):
        validate_scene(_drop(scene, keys))


def test_a_load_is_validated_thinned_and_timed_with_the_robot(scene):
    t = np.linspace(0.0, 30.0, 5000)
    scene["robots"][0]["load"] = {"t": t, "p": np.column_stack([t, t, t])}
    out = validate_scene(scene)
    assert out["robots"][0]["load_radius"] == 0.05 and out["robots"][0]["load"]["p"].shape == (5000, 3)
    assert scene_time_range(out)[1] == 30.0
    thin = downsample_scene(scene, 100)["robots"][0]["load"]
    assert len(thin["t"]) <= 100 and thin["t"][-1] == 30.0 and np.array_equal(thin["p"][:, 0], thin["t"])


def test_not_a_dict():
    with pytest.raises(InvalidInput, match="scene: expected a dict"):
        validate_scene([0, 1, 0, 1, 0, 1])


def test_downsample_indices_keep_ends_and_are_even_in_time():
    t = np.sort(np.random.default_rng(0).uniform(0, 10, 5000))
    idx = downsample_indices(t, 101)
    assert idx[0] == 0 and idx[-1] == t.size - 1
    assert np.all(np.diff(idx) > 0) and 90 <= idx.size <= 101
    assert np.max(np.abs(t[idx] - np.linspace(t[0], t[-1], idx.size))) < 0.1
    np.testing.assert_array_equal(downsample_indices(t[:50], 101), np.arange(50))
    with pytest.raises(InvalidInput, match="max_samples"):
        downsample_indices(t, 1)


def test_downsample_scene_thins_every_series(big_scene):
    out = downsample_scene(big_scene, 500)
    robot = out["robots"][0]
    assert len(robot["flown"]["t"]) <= 500 and len(robot["flown"]["q"]) == len(robot["flown"]["t"])
    assert robot["flown"]["t"][-1] == big_scene["robots"][0]["flown"]["t"][-1]
    assert len(robot["planned"]["t"]) <= 500 and len(robot["planned"]["p"]) == len(robot["planned"]["t"])
    assert scene_time_range(out) == (0.0, 12.0)


def test_time_range_without_series():
    scene = validate_scene({"bounds": [0, 1, 0, 1, 0, 1], "robots": [{"name": "r", "arm_length": 0.1, "frame": "+"}]})
    assert scene_time_range(scene) == (0.0, 0.0)


def test_triangulated_hull_faces_merge_into_outward_polygons():
    from scipy.spatial import ConvexHull

    corners = np.array([[x, y, z] for x in (0, 2) for y in (0, 1) for z in (0, 3)], dtype=float)
    hull = ConvexHull(corners)
    assert len(hull.simplices) == 12
    poly = validate_scene({"bounds": [0, 2, 0, 1, 0, 3],
                           "polytopes": [{"vertices": corners, "faces": hull.simplices}]})["polytopes"][0]
    assert sorted(len(f) for f in poly["faces"]) == [4] * 6
    centre = corners.mean(axis=0)
    for face in poly["faces"]:
        p = corners[face]
        turn = np.cross(p[1] - p[0], p[2] - p[1])
        assert turn @ (p.mean(axis=0) - centre) > 0  # counter-clockwise seen from outside
        assert all(np.cross(p[(k + 1) % 4] - p[k], p[(k + 2) % 4] - p[(k + 1) % 4]) @ turn > 0 for k in range(4))


def test_degenerate_polytope_faces_are_dropped():
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [2, 0, 0]]
    faces = [[0, 1, 2], [0, 1, 3], [1, 2, 3], [2, 0, 3], [0, 1, 4]]
    poly = validate_scene({"bounds": [0, 2, 0, 1, 0, 1], "polytopes": [{"vertices": vertices, "faces": faces}]})
    assert len(poly["polytopes"][0]["faces"]) == 4
