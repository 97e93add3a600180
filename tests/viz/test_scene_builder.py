"""The scene builder produces scenes the validator accepts, and its occupancy boxes cover the map."""

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from flatpilot.viz.scene import build_scene, marker, occupancy_boxes, polytope_mesh, robot, validate_scene


def test_a_built_scene_is_json_and_valid():
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    t = np.linspace(0.0, 1.0, 5)
    p = np.column_stack([t, t, np.ones_like(t)])
    q = np.tile([0.0, 0.0, 0.0, 1.0], (5, 1))
    scene = build_scene("demo", np.array([0, 2, 0, 2, 0, 2.0]), polytopes=[polytope_mesh(cube)],
                        markers=[marker("goal", np.array([1.0, 1.0, 1.0]), robot=0)],
                        robots=[robot("q0", 0.1, "x", path=p, planned=(t, p), flown=(t, p, q))], status="ok")
    assert json.loads(json.dumps(scene)) == scene
    checked = validate_scene(scene)
    assert len(checked["polytopes"][0]["faces"]) == 6          # coplanar hull triangles merged into squares
    np.testing.assert_array_equal(checked["robots"][0]["flown"]["q"], q)


def test_non_finite_numbers_become_null():
    assert build_scene("x", [0, 1, 0, 1, 0, np.inf])["bounds"][-1] is None


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 8), st.integers(1, 8))), st.floats(0.05, 2.0))
def test_occupancy_boxes_cover_the_occupied_area_exactly(occupied, resolution):
    boxes = np.array(occupancy_boxes(occupied, [1.0, -2.0], resolution, 0.4)).reshape(-1, 6)
    area = np.sum((boxes[:, 1] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 2]))
    np.testing.assert_allclose(area, occupied.sum() * resolution**2, rtol=1e-9, atol=1e-12)
    centres = (np.argwhere(occupied) + 0.5) * resolution + [1.0, -2.0]
    inside = ((boxes[None, :, 0] < centres[:, None, 0]) & (centres[:, None, 0] < boxes[None, :, 1])
              & (boxes[None, :, 2] < centres[:, None, 1]) & (centres[:, None, 1] < boxes[None, :, 3]))
    assert np.all(inside.sum(axis=1) == 1)                       # every occupied cell in exactly one box
