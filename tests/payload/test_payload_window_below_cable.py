"""The window lower than the cable: a 0.9 m opening for a load on a 1 m cable, the load swinging
through. The plan is certified, re-checked at 10^5 instants with exact distances computed here,
and flown by the cable controller in the compiled closed loop without touching the wall.

The warm start is the swing the continuation of :func:`plan_by_lowering` reaches from a 1.3 m
opening (``python benchmarks/bench_payload.py --planner``: minutes of IPOPT iterations); the
planner re-solves from it and its certificate decides."""

import numpy as np
import pytest

from flatpilot.control.payload import CableController
from flatpilot.sim.payload import reference_rows, simulate_payload
from flatpilot.trajectory.payload_flatness import payload_flat_state
from flatpilot.trajectory.payload_window import WindowStatus, body_clearances, plan_through_window, window_world
from flatpilot.vehicles import preset
from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad
from flatpilot.world.collision import segment_box_distance

PAIR = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=1.0, load_radius=0.05)
R_Q = 0.2
START, GOAL = np.array([-0.9, 0.0, 1.3]), np.array([3.5, 0.0, 1.3])
ROOM = dict(room_lower=(-3.5, -2.0, 0.0), room_upper=(4.5, 2.0, 3.5))
OPENING = ((-0.6, 1.2), (0.6, 2.1))                       # 0.9 m high, the cable 1.0 m
SWING = np.array([[-0.8983574576773343, 0.0030424427390657385, 1.2142834122746418],
                  [-0.7877203320853946, 0.118790555237579, 0.9151029839944471],
                  [0.3164076546415046, 0.557062898334413, 1.399391239535844],
                  [2.1243061872784117, 0.40031481396987995, 2.052946887902552],
                  [3.19556471346304, 0.05937530225744896, 2.0468378491050836],
                  [3.501051822938403, -0.007524663734353419, 1.379373287414662]])


@pytest.fixture(scope="module")
def window():
    world = window_world(*OPENING, **ROOM)
    plan = plan_through_window(PAIR, world, START, GOAL, duration=3.0, quad_radius=R_Q, vias=6, dt=0.03,
                               initial=SWING, max_iter=10)
    return world, plan


def test_the_opening_lower_than_the_cable_is_solved_and_certified(window):
    world, plan = window
    assert OPENING[1][1] - OPENING[0][1] < PAIR.cable_length
    assert plan.status is WindowStatus.SOLVED, plan.reason
    assert min(plan.clearance.values()) >= 0.0 and set(plan.clearance) == {"quadrotor", "load", "cable"}
    assert plan.feasibility and plan.feasibility.min_tension >= 0.2 * PAIR.load_mass * 9.81
    assert plan.feasibility.max_cable_angle > np.radians(30)         # the load swings through


def test_the_certificate_holds_at_a_hundred_thousand_instants_with_exact_distances(window):
    world, plan = window
    rows = plan.reference.load_outputs(np.linspace(0.0, plan.reference.duration, 100_000))
    xl = rows[:, 0:3]
    t = rows[:, 6:9] + [0.0, 0.0, 9.81]
    tension = PAIR.load_mass * np.linalg.norm(t, axis=1)
    assert tension.min() > 0.2 * PAIR.load_mass * 9.81
    xq = xl + PAIR.cable_length * t / np.linalg.norm(t, axis=1, keepdims=True)     # x_Q = x_L - L q
    lo = np.array([b.lower for b in world.obstacles])
    hi = np.array([b.upper for b in world.obstacles])
    blo, bhi = world.bounds.lower, world.bounds.upper
    point = lambda p: np.linalg.norm(p[:, None] - np.clip(p[:, None], lo, hi), axis=-1).min(axis=1)  # noqa: E731
    walls = lambda p: np.minimum((p - blo).min(axis=1), (bhi - p).min(axis=1))   # noqa: E731
    dense = {"quadrotor": np.minimum(point(xq), walls(xq)) - R_Q,
             "load": np.minimum(point(xl), walls(xl)) - PAIR.load_radius,
             "cable": segment_box_distance(xq, xl, lo, hi).min(axis=1)}
    for name, d in dense.items():
        assert d.min() >= plan.clearance[name] >= 0.0, name


def test_the_plan_flown_by_the_cable_controller_stays_on_it_and_off_the_wall(window):
    world, plan = window
    dt = 1e-3
    t = np.arange(int(round(plan.reference.duration / dt)) + 1001) * dt          # and 1 s of hover at the goal
    rows = reference_rows(plan.reference, PAIR, t)
    x0 = payload_flat_state(plan.reference.load_outputs(t[:1]), PAIR).states()[0]
    flight = simulate_payload(SuspendedLoad(PAIR), CableController(PAIR), rows, x0, dt)
    assert flight.status and not flight.slack.any() and flight.tension[:-1].min() > 0.0
    assert flight.load_error.max() < 0.01
    assert np.linalg.norm(flight.states[-1, 0:3] - GOAL) < 0.01
    flown = body_clearances(world, flight.quad_positions, flight.states[:, 0:3], R_Q, PAIR.load_radius)
    assert flown.min() > 0.0


def test_an_opening_the_pair_cannot_swing_through_is_infeasible_with_the_reason():
    """0.5 m: each sphere alone fits (0.48 m with the clearance), so the input is valid; the planner
    finds no certified plan for the pair within its iterations and says what fails."""
    world = window_world((-0.6, 1.5), (0.6, 2.0), **ROOM)
    plan = plan_through_window(PAIR, world, START, GOAL, duration=3.0, quad_radius=R_Q, vias=6, dt=0.03,
                               initial=SWING, max_iter=10)
    assert plan.status is WindowStatus.INFEASIBLE and plan.reference is None
    assert "IPOPT" in plan.reason and ("clearance" in plan.reason or "rotor" in plan.reason)
