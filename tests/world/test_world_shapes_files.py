"""Shapes, worlds and world files: brute-force checks, round trips, and errors that name file and line."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.errors import FileFormatError, InvalidInput
from flatpilot.world import (Bounds, Box, Polytope, Union, World, read_3dmap, read_3dscen, read_map, read_scen,
                             read_world, write_rotorpy_world, write_world)


def test_box_distance_is_euclidean_and_polytope_agrees_in_front_of_faces():
    rng = np.random.default_rng(0)
    box = Box([0, 0, 0], [1, 2, 3])
    pts = rng.uniform(-2, 4, (2000, 3))
    nearest = np.clip(pts, box.lower, box.upper)
    assert np.allclose(box.distance(pts), np.linalg.norm(pts - nearest, axis=1))
    poly = box.to_polytope()
    assert np.array_equal(poly.contains(pts), box.contains(pts))
    assert np.all(poly.distance(pts) <= box.distance(pts) + 1e-12)  # a lower bound everywhere
    face_region = np.sum((pts < box.lower) | (pts > box.upper), axis=1) == 1
    assert np.allclose(poly.distance(pts[face_region]), box.distance(pts[face_region]))
    assert np.allclose(np.sort(poly.vertices, axis=0), np.sort(np.array(np.meshgrid([0, 1], [0, 2], [0, 3])).reshape(3, -1).T, axis=0))


def test_union_is_the_or_of_its_parts():
    ell = Union((Box([0, 0], [3, 1]), Box([0, 0], [1, 3])))
    assert ell.contains(np.array([[2.5, 0.5], [0.5, 2.5], [2.5, 2.5]])).tolist() == [True, True, False]
    assert ell.distance(np.array([[2.0, 2.0]]))[0] == pytest.approx(1.0)


@pytest.mark.parametrize("make", [
    lambda: Box([0, 0], [0, 1]), lambda: Box([0, 0, 0], [1, 1]), lambda: Polytope([[1, 0], [0, 1]], [1, 1]),
    lambda: Polytope([[1, 0], [-1, 0], [0, 1], [0, -1]], [0, 1, -1, 0.5]), lambda: World(Bounds([0, 0], [1, 1]), [Box([0, 0, 0], [1, 1, 1])]),
])
def test_degenerate_shapes_are_rejected(make):
    with pytest.raises(InvalidInput):
        make()


def test_world_json_round_trips(tmp_path):
    world = World(Bounds([0, 0, 0], [10, 10, 4]), [
        Box([1, 1, 0], [2, 2, 3]), Polytope.from_points([[5, 5, 0], [6, 5, 0], [5, 6, 0], [5, 5, 1]]),
        Union((Box([7, 7, 0], [8, 8, 1]), Box([7, 7, 0], [7.5, 9, 2]))),
    ], {"start": [1, 5, 1]}, "demo")
    write_world(world, tmp_path / "w.json")
    back = read_world(tmp_path / "w.json")
    pts = np.random.default_rng(1).uniform([0, 0, 0], [10, 10, 4], (3000, 3))
    assert np.array_equal(back.is_free(pts, 0.1), world.is_free(pts, 0.1))
    assert back.name == "demo" and back.landmarks["start"].tolist() == [1, 5, 1]


def test_rotorpy_json(tmp_path):
    text = {"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "blocks": [{"extents": [1, 2, 1, 2, 0, 3], "color": [1, 0, 0]}]}
    (tmp_path / "r.json").write_text(json.dumps(text))
    world = read_world(tmp_path / "r.json")
    write_rotorpy_world(world, tmp_path / "again.json")
    again = json.loads((tmp_path / "again.json").read_text())
    assert again["blocks"][0]["extents"] == [1, 2, 1, 2, 0, 3] and again["blocks"][0]["color"] == [1, 0, 0]
    with pytest.raises(InvalidInput, match="boxes"):
        write_rotorpy_world(World(world.bounds, [Polytope.from_points([[1, 1, 1], [2, 1, 1], [1, 2, 1], [1, 1, 2]])]), tmp_path / "x.json")


@pytest.mark.parametrize("text,line,expected", [
    ('{"bounds": {"extents": [0, 5, 0, 5, 0, 3]},\n "blocks": [1, 2,]}', 2, "valid JSON"),
    ('{"bounds": {"extents": [0, 5, 0, 5]}, "blocks": []}', None, "bounds.extents: expected 6 numbers"),
    ('{"bounds": {"extents": [0, 5, 0, 5, 0, 3]}, "blocks": [{"extents": [3, 2, 0, 1, 0, 1]}]}', None, "blocks[0]"),
    ('{"format": "flatpilot-world", "version": 1, "bounds": [0, 1, 0, 1], "obstacles": [{"cone": 1}]}', None, "obstacles[0]"),
    ('[1, 2]', 1, "JSON object"),
])
def test_world_file_errors_name_file_line_and_expectation(tmp_path, text, line, expected):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(FileFormatError) as info:
        read_world(path)
    assert info.value.path == str(path) and info.value.line == line and expected in str(info.value)


MAP_OK = "type octile\nheight 2\nwidth 3\nmap\n.T@\nG.S\n"


@pytest.mark.parametrize("text,line,expected", [
    ("type tile\nheight 2\nwidth 3\nmap\n...\n...\n", 1, "type octile"),
    ("type octile\nheight x\nwidth 3\nmap\n...\n...\n", 2, "height"),
    ("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", 6, "row of 3"),
    ("type octile\nheight 2\nwidth 3\nmap\n...\n.?.\n", 6, "terrain"),
    ("type octile\nheight 3\nwidth 3\nmap\n...\n...\n", 7, "3 map rows"),
])
def test_map_errors(tmp_path, text, line, expected):
    (tmp_path / "m.map").write_text(text)
    with pytest.raises(FileFormatError) as info:
        read_map(tmp_path / "m.map")
    assert info.value.line == line and expected in info.value.reason


def test_map_terrain_and_orientation(tmp_path):
    (tmp_path / "m.map").write_text(MAP_OK)
    grid = read_map(tmp_path / "m.map")
    assert grid.occupied.T.astype(int).tolist() == [[0, 1, 1], [0, 0, 0]]  # rows are y, G and S passable


@pytest.mark.parametrize("reader,text,line,expected", [
    (read_scen, "version 2\n", 1, "version"),
    (read_scen, "version 1\n0\tm.map\t3\t2\t0\t0\t1\n", 2, "9 fields"),
    (read_scen, "version 1\n0\tm.map\t3\t2\t0\tx\t1\t1\t1.5\n", 2, "integers"),
    (read_3dmap, "voxel 3 3\n", 1, "voxel X Y Z"),
    (read_3dmap, "voxel 3 3 3\n0 0 0\n1 1\n", 3, "triples"),
    (read_3dmap, "voxel 3 3 3\n0 0 0\n1 3 1\n", 3, "inside"),
    (read_3dscen, "version 1\nm.3dmap\n1 2 3 4 5 6 7.5\n", 3, "8 fields"),
])
def test_scenario_and_voxel_errors(tmp_path, reader, text, line, expected):
    (tmp_path / "f").write_text(text)
    with pytest.raises(FileFormatError) as info:
        reader(tmp_path / "f")
    assert info.value.line == line and expected in info.value.reason


def test_scenario_precision(tmp_path):
    (tmp_path / "s.scen").write_text("version 1.0\n1 m.map 3 2 0 0 2 1 2.41\n")
    scen = read_scen(tmp_path / "s.scen")
    assert scen.start.tolist() == [[0, 0]] and scen.goal.tolist() == [[2, 1]]
    assert scen.tolerance[0] == pytest.approx(0.01, rel=1e-6)
    (tmp_path / "s.3dscen").write_text("version 1\nm.3dmap\n1 2 3 4 5 6 7.5 1.0\n")
    assert read_3dscen(tmp_path / "s.3dscen").tolerance[0] == pytest.approx(0.1, rel=1e-6)


def test_toml_world_and_its_errors(tmp_path):
    (tmp_path / "w.toml").write_text(
        'format = "flatpilot-world"\nversion = 1\nbounds = [0, 10, 0, 10, 0, 4]\n'
        '[[obstacles]]\nbox = [1, 2, 1, 2, 0, 4]\n[landmarks]\nstart = [0.5, 0.5, 1]\n')
    world = read_world(tmp_path / "w.toml")
    assert world.boxes()[0].extents.tolist() == [1, 2, 1, 2, 0, 4] and world.landmarks["start"].tolist() == [0.5, 0.5, 1]
    (tmp_path / "bad.toml").write_text('format = "flatpilot-world"\nversion = 1\nbounds = [0, 10\n')
    with pytest.raises(FileFormatError, match="TOML"):
        read_world(tmp_path / "bad.toml")


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([2, 3]), st.integers(5, 40))
def test_hull_vertices_match_the_vertex_enumeration_of_its_halfspaces(seed, dim, n):
    """``from_points`` keeps the hull's corners; enumerating the corners of its A x <= b finds the same."""
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(n, dim)) * rng.uniform(0.1, 10.0, size=dim) + rng.uniform(-10.0, 10.0, size=dim)
    hull = Polytope.from_points(pts)
    again = Polytope(hull.A, hull.b)
    assert hull.vertices.shape == again.vertices.shape
    scale = np.abs(pts).max()
    assert np.allclose(hull.vertices, again.vertices, rtol=0, atol=1e-9 * scale)
    assert np.all(hull.face_distance(pts) <= 1e-9 * scale)
    assert np.allclose(np.linalg.norm(hull.A, axis=1), 1.0)
