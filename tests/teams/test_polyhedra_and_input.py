"""Obstacle faces and team problems: conversions, convexity, and bad input rejected before any solve."""

import numpy as np
import pytest

from flatpilot.errors import InvalidInput
from flatpilot.teams import ConvexPolyhedron, TeamProblem, TeamRobot, plan_team
from flatpilot.world import Bounds, Box, Polytope, Union

BOUNDS = Bounds([0, 0, 0], [4, 2, 2])


def _l_prism():
    """An L-shaped prism: planar faces, a closed surface, not convex."""
    outline = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    vertices = np.vstack([np.c_[outline, np.zeros(6)], np.c_[outline, np.ones(6)]])
    sides = [[i, (i + 1) % 6, 6 + (i + 1) % 6, 6 + i] for i in range(6)]
    return vertices, [list(range(6)), list(range(6, 12))] + sides


def test_box_faces_are_offset_by_the_robot_box_exactly():
    cube = ConvexPolyhedron.from_obstacle(Box([1, 1, 1], [2, 2, 2]))
    half = np.array([0.1, 0.2, 0.3])
    # The Minkowski sum of two boxes is the box grown by the half widths: touching at its faces.
    for axis in range(3):
        for side, face in ((-1, 1.0), (1, 2.0)):
            p = np.full(3, 1.5)
            p[axis] = face + side * half[axis]
            assert cube.separation(p[None], half)[0] == pytest.approx(0.0, abs=1e-12)
            p[axis] += side * 0.01
            assert cube.separation(p[None], half)[0] == pytest.approx(0.01, abs=1e-12)


def test_polytope_faces_have_outward_unit_normals_and_vertices_on_them():
    slab = Polytope.from_points(np.array(np.meshgrid([0, 1], [0, 2], [0, 0.5], indexing="ij")).reshape(3, -1).T
                                @ np.array([[0.8, -0.6, 0], [0.6, 0.8, 0], [0, 0, 1]]))
    poly = ConvexPolyhedron.from_obstacle(slab)
    assert poly.n_faces == 6 and not poly.is_box
    assert np.allclose(np.linalg.norm(poly.A, axis=1), 1.0)
    centre = poly.vertices.mean(axis=0)
    assert np.all(poly.A @ centre < poly.b)
    for f, loop in enumerate(poly.faces):
        assert np.allclose(poly.vertices[list(loop)] @ poly.A[f], poly.b[f])


def test_faces_given_by_hand_build_the_same_halfspaces_as_the_hull():
    tetra = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    by_hand = ConvexPolyhedron.from_faces(tetra, [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])  # mixed windings
    hull = ConvexPolyhedron.from_obstacle(Polytope.from_points(tetra))
    key = lambda P: sorted(np.round(np.c_[P.A, P.b], 9).tolist())  # noqa: E731
    assert key(by_hand) == key(hull)


def test_non_convex_faces_are_rejected():
    vertices, faces = _l_prism()
    with pytest.raises(InvalidInput, match="not convex"):
        ConvexPolyhedron.from_faces(vertices, faces)


def test_non_planar_and_open_face_sets_are_rejected():
    cube = np.array(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij")).reshape(3, -1).T.astype(float)
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    assert ConvexPolyhedron.from_faces(cube, faces).is_box
    bent = cube.copy()
    bent[7] += [0.0, 0.0, 0.2]
    with pytest.raises(InvalidInput, match="not planar"):
        ConvexPolyhedron.from_faces(bent, faces)
    with pytest.raises(InvalidInput, match="do not close a solid"):
        ConvexPolyhedron.from_faces(cube, faces[:5])


def test_a_union_contributes_its_convex_parts():
    problem = TeamProblem(BOUNDS, [Union((Box([1, 0, 0], [1.2, 0.5, 2]), Box([1, 1.5, 0], [1.2, 2, 2])))],
                          [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=0.5)
    assert len(problem.obstacles) == 2


@pytest.mark.parametrize("make, message", [
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1]),
                                      TeamRobot("b", [0.6, 1.1, 1], [3.5, 0.5, 1])], horizon=4.0, time_step=0.5),
     "start boxes overlap"),
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 0.5, 1], [3.5, 1, 1]),
                                      TeamRobot("b", [0.5, 1.5, 1], [3.5, 1.1, 1.1])], horizon=4.0, time_step=0.5),
     "goal boxes overlap"),
    (lambda: TeamProblem(BOUNDS, [Box([3, 0.5, 0.5], [3.8, 1.5, 1.5])], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])],
                         horizon=4.0, time_step=0.5),
     "goal .* inside obstacle 0"),
    (lambda: TeamProblem(BOUNDS, [Box([3.55, 0.5, 0.5], [3.8, 1.5, 1.5])], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])],
                         horizon=4.0, time_step=0.5),
     "goal .* overlaps obstacle 0"),
    (lambda: TeamProblem(BOUNDS, [ConvexPolyhedron.from_faces(*_l_prism())], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])],
                         horizon=4.0, time_step=0.5),
     "not convex"),
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=0.3),
     "does not divide the horizon"),
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=1.0, time_step=0.125),
     "needs 3 m/s"),
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=1.0),
     "at least 6 are needed"),
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.05, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=0.5),
     "outside the bounds"),
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1], half_size=[0.1, 0, 0.1])],
                         horizon=4.0, time_step=0.5),
     "half_size must be positive"),
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1]),
                                      TeamRobot("a", [0.5, 0.5, 1], [3.5, 0.5, 1])], horizon=4.0, time_step=0.5),
     "names must be unique"),
    (lambda: TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1], vehicle="blimp")],
                         horizon=4.0, time_step=0.5),
     "vehicle must be one of the presets"),
])
def test_bad_input_raises_before_any_solver_starts(monkeypatch, make, message):
    import flatpilot.teams.solvers as solvers

    monkeypatch.setattr(solvers, "solve_program", lambda *a, **k: pytest.fail("a solver was started"))
    with pytest.raises(InvalidInput, match=message):
        plan_team(make())


def test_bad_solver_options_raise():
    problem = TeamProblem(BOUNDS, [], [TeamRobot("a", [0.5, 1, 1], [3.5, 1, 1])], horizon=4.0, time_step=0.5)
    with pytest.raises(InvalidInput, match="solver"):
        plan_team(problem, solver="cplex")
    with pytest.raises(InvalidInput, match="time_limit"):
        plan_team(problem, time_limit=0)
