"""The suspended load in the generic compiled closed loop: the same flight as a step-by-step
Python loop over the model, ``simulate`` and ``simulate_payload`` agreeing, the guards (ground,
world: quadrotor sphere, load sphere, cable segment), wind on both bodies, and bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.control.payload import CableController, PayloadSE3Controller, hover_row
from flatpilot.errors import InvalidInput
from flatpilot.sim import Disturbances, ExitStatus, Hover, simulate
from flatpilot.sim.guards import pack_world
from flatpilot.sim.kinds import plant_kind
from flatpilot.sim.payload import fly_kernel, reference_rows, simulate_payload
from flatpilot.sim.payload_plant import segment_touches
from flatpilot.trajectory.payload_flatness import load_reference
from flatpilot.vehicles import Quadrotor, preset
from flatpilot.vehicles.mixing import allocate_one
from flatpilot.vehicles.payload import CABLE, PayloadParams, SuspendedLoad
from flatpilot.world import Bounds, Box, Polytope, World
from flatpilot.world.collision import segment_box_distance

DT = 2e-3


def _pair(motors=False, **kw):
    """Hector with 0.3 kg on 1 m; with motor dynamics the Crazyflie (whose preset has motor constants)
    with 5 g on 0.4 m."""
    if motors:
        p = PayloadParams(preset("crazyflie"), load_mass=0.005, cable_length=0.4, **kw)
    else:
        p = PayloadParams(preset("hector"), load_mass=0.3, cable_length=1.0, **kw)
    return p, SuspendedLoad(p, motor_dynamics=motors)


def _swung(sys, angle, at=(0.0, 0.0, 1.0)):
    x = sys.hover_state(list(at))
    x[CABLE] = [np.sin(angle), 0.0, -np.cos(angle)]
    return x


def _python_loop(sys, ctrl, rows, x0, dt, wind, every):
    """The loop written out with the model's public step: wrench, allocation, tension, RK4 step."""
    quad = sys.params.quad
    A_inv = np.linalg.inv(quad.mixing_matrix)
    x = x0.copy()
    states, controls, tensions = [], [], []
    f = np.empty(4)
    for k in range(rows.shape[0]):
        out = ctrl.wrench(x, rows[k])
        allocate_one(out, A_inv, quad.rotor_thrust_min, quad.rotor_thrust_max, f)
        u = np.sqrt(f / quad.k_thrust) if sys.motor_dynamics else f.copy()
        if k % every == 0:
            states.append(x.copy())
            controls.append(out)
            tensions.append(float(sys.tension(x, u, wind=wind)))
        if k < rows.shape[0] - 1:
            x = sys.step(x, u, dt, wind=wind)
    return np.array(states), np.array(controls), np.array(tensions)


@pytest.mark.parametrize("motors", [False, True])
def test_compiled_loop_equals_the_model_stepped_from_python(motors):
    """A swinging load in wind, through a short load trajectory: ``simulate_payload`` (the generic
    loop) and the model stepped from Python agree to round-off (states, commands, tensions)."""
    p, sys = _pair(motors, load_drag=0.05 * (0.005 if motors else 0.3))
    ref = load_reference([[0, 0, 1], [0.6, 0.3, 1.2]], [0.8])
    rows = reference_rows(ref, p, np.minimum(DT * np.arange(401), ref.duration))
    x0 = _swung(sys, 0.5)
    wind = np.array([2.0, -1.0, 0.3])
    ctrl = CableController(p)
    fl = simulate_payload(sys, ctrl, rows, x0, DT, every=20, wind=wind)
    states, controls, tensions = _python_loop(sys, ctrl, rows, x0, DT, wind, 20)
    assert fl.status is ExitStatus.COMPLETE
    assert np.allclose(fl.states, states, rtol=0, atol=1e-11)
    assert np.allclose(fl.control, controls, rtol=1e-11, atol=1e-11)
    assert np.allclose(fl.tension, tensions, rtol=1e-11, atol=1e-11)
    # hector's load stays taut; the light Crazyflie load goes slack and jerks taut again (impact law)
    assert (tensions.min() == 0.0) == motors and tensions.max() > p.load_mass * 9.81


def test_simulate_flies_the_pair_from_a_load_reference_like_simulate_payload():
    """``simulate`` on a SuspendedLoad with a load reference: same histories as ``simulate_payload``
    on the rows of that reference; batched over two references it keeps each vehicle's flight."""
    p, sys = _pair()
    ctrl = CableController(p)
    ref = load_reference([[0, 0, 1], [0.6, 0.3, 1.2]], [3.0])
    other = load_reference([[0, 0, 1], [-0.4, 0.2, 0.9]], [3.0])
    res = simulate(sys, ctrl, [ref, other], duration=3.0, dt=DT, record_every=10)
    assert plant_kind(sys).name == "payload" and list(res.status) == [ExitStatus.COMPLETE] * 2
    for v, r in enumerate((ref, other)):
        rows = reference_rows(r, p, DT * np.arange(1501))
        fl = simulate_payload(sys, ctrl, rows, sys.hover_state([0.0, 0.0, 1.0]), DT, every=10)
        assert np.array_equal(res.states_batch[:, v], fl.states)
        assert np.array_equal(res.control_batch[:, v], fl.control)
        assert np.linalg.norm(fl.states[-1, :3] - r.load_outputs(np.array([3.0]))[0, :3]) < 0.05
    assert np.allclose(res.end_position, [ref.load_outputs(np.array([3.0]))[0, :3],
                                          other.load_outputs(np.array([3.0]))[0, :3]], atol=0.05)


def test_flatness_fed_se3_and_motor_dynamics_fly_through_simulate():
    """The second controller kind and the motor plant kind go through the same loop."""
    ref = load_reference([[0, 0, 1], [0.3, 0, 1]], [2.0])
    for motors, controller in ((True, CableController), (False, PayloadSE3Controller)):
        p, sys = _pair(motors=motors)
        res = simulate(sys, controller(p), ref, dt=DT)
        assert plant_kind(sys).name == ("payload_motors" if motors else "payload")
        assert res.status is ExitStatus.COMPLETE
        assert np.linalg.norm(res.positions[-1] - [0.3, 0, 1]) < 0.05


def test_fly_kernel_keeps_its_signature_and_names_kinds_by_the_old_integers():
    p, sys = _pair()
    rows = np.tile(hover_row(p, [0.0, 0.0, 1.0]), (51, 1))
    x0 = _swung(sys, 0.3)[None]
    out = []
    for kind in (0, CableController.kind):
        states, tension, control = np.empty((6, 1, 19)), np.empty((6, 1)), np.empty((6, 1, 5))
        status = np.empty(1, dtype=np.int64)
        quad = p.quad
        z = np.zeros((1, 3))
        fly_kernel(kind, x0, rows, CableController(p).gains_vector()[None], sys.plant, sys.plant,
                   np.linalg.inv(quad.mixing_matrix), quad.rotor_thrust_min, quad.rotor_thrust_max, quad.k_thrust,
                   False, z, z, z, z, DT, 10, states, tension, control, status)
        out.append(states)
    assert np.array_equal(out[0], out[1]) and status[0] == 0
    with pytest.raises(InvalidInput, match="kind"):
        fly_kernel(7, x0, rows, None, None, None, None, 0, 0, 1, False, z, z, z, z, DT, 10, None, None, None, status)


# ---- guards ---------------------------------------------------------------------------------------

def _hold(sys, p, world=None, floor="auto", at=(0.0, 0.0, 1.0)):
    return simulate(sys, CableController(p), _Still(p, at), duration=0.2, dt=DT, world=world, floor=floor)


class _Still:
    """A load reference that holds one position (load_outputs rows: position, zero derivatives)."""

    duration = 0.2

    def __init__(self, p, at):
        self.at = np.asarray(at, float)

    def load_outputs(self, t):
        out = np.zeros((len(t), 24))
        out[:, :3] = self.at
        return out


@pytest.mark.parametrize("box, status", [
    (None, ExitStatus.COMPLETE),
    # only the cable crosses it: 4 cm thick at mid-cable, clear of both spheres
    (([-1.0, -0.02, 1.48], [1.0, 0.02, 1.52]), ExitStatus.COLLIDED),
    # only the load's sphere (5 cm) reaches it, 3 cm beside the load
    (([0.03, -0.5, 0.5], [0.5, 0.5, 1.2]), ExitStatus.COLLIDED),
    # only the quadrotor's sphere (1.5 arm lengths) reaches it, beside the quadrotor
    (([0.2, -0.5, 1.9], [0.5, 0.5, 2.2]), ExitStatus.COLLIDED),
    # beside the whole pair, clear of every body
    (([0.6, -0.5, 0.5], [0.9, 0.5, 2.2]), ExitStatus.COMPLETE),
])
def test_world_guard_checks_both_spheres_and_the_cable(box, status):
    """The load hangs at (0, 0, 1), the quadrotor at (0, 0, 2): each body alone trips the guard."""
    p, sys = _pair()
    assert 1.5 * p.quad.arm_length > 0.2 and 1.5 * p.quad.arm_length < 0.6
    obstacles = [] if box is None else [Box(*box)]
    res = _hold(sys, p, World(Bounds([-3, -3, 0], [3, 3, 3]), obstacles))
    assert res.status is status
    if status is ExitStatus.COLLIDED:
        assert res.end_time[()] == 0.0


def test_ground_guard_judges_the_load():
    """The floor under the quadrotor but above the load: CRASHED at once; lower, the flight completes."""
    p, sys = _pair()
    assert _hold(sys, p, floor=1.2).status is ExitStatus.CRASHED
    assert _hold(sys, p, floor=0.8).status is ExitStatus.COMPLETE


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6), st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),
       st.lists(st.floats(0.01, 1.0), min_size=3, max_size=3))
def test_segment_guard_agrees_with_the_world_segment_distance(ends, corner, size):
    """Cable-segment clipping against a box: a miss wherever the world module's exact segment-box
    distance exceeds 1e-9 m, a hit wherever a point of the segment lies 1e-9 m inside the box
    (between, a graze may go either way)."""
    lo = np.array(corner)
    hi = lo + np.array(size)
    packed = pack_world(World(Bounds([-5, -5, -5], [5, 5, 5]), [Box(lo, hi)]))
    a, b = np.array(ends[:3]), np.array(ends[3:])
    distance = segment_box_distance(a[None], b[None], lo[None], hi[None])[0, 0]
    hit = segment_touches(*a, *b, packed[0], packed[1], packed[2], packed[3])
    points = a + np.linspace(0.0, 1.0, 201)[:, None] * (b - a)
    inside = np.all((points > lo + 1e-9) & (points < hi - 1e-9), axis=1).any()
    if distance > 1e-9:
        assert not hit
    if inside:
        assert hit
    # the same box as a polytope (six half-spaces): the polytope branch answers alike
    as_polytope = Polytope(np.vstack([-np.eye(3), np.eye(3)]), np.concatenate([-lo, hi]))
    packed = pack_world(World(Bounds([-5, -5, -5], [5, 5, 5]), [as_polytope]))
    assert segment_touches(*a, *b, packed[0], packed[1], packed[2], packed[3]) == hit


# ---- wind on both bodies ---------------------------------------------------------------------------

def test_steady_wind_tilts_the_cable_by_the_loads_drag():
    """Held still in a steady wind, the load's forces balance: the cable leans from the vertical by
    ``atan(c_L |w| / (m_L g))`` whatever the quadrotor's drag (closed form)."""
    p, sys = _pair(load_drag=0.2)
    quad = p.quad.replace(drag_coefficients=np.array([0.3, 0.3, 0.1]))
    p = PayloadParams(quad, load_mass=0.3, cable_length=1.0, load_drag=0.2)
    sys = SuspendedLoad(p)
    wind = np.array([3.0, 0.0, 0.0])
    rows = np.tile(hover_row(p, [0.0, 0.0, 1.0]), (6001, 1))
    fl = simulate_payload(sys, CableController(p), rows, sys.hover_state([0.0, 0.0, 1.0]), DT, every=100, wind=wind)
    expected = np.arctan(0.2 * 3.0 / (0.3 * quad.gravity))
    assert fl.status and abs(fl.cable_angle[-1] - expected) < 1e-3
    assert np.linalg.norm(fl.states[-1, 3:6]) < 1e-3                 # at rest: drag only from the wind
    still = simulate_payload(sys, CableController(p), rows, sys.hover_state([0.0, 0.0, 1.0]), DT, every=100)
    assert still.cable_angle[-1] < 1e-6


# ---- bad input ---------------------------------------------------------------------------------------

def test_bad_pairings_are_refused_before_flying():
    p, sys = _pair()
    with pytest.raises(InvalidInput, match="load_outputs"):
        simulate(sys, CableController(p), Hover([0, 0, 1]), duration=0.1, dt=DT)
    with pytest.raises(InvalidInput, match="provides"):
        simulate(Quadrotor(preset("hector")), CableController(p), load_reference([[0, 0, 1], [1, 0, 1]], [1.0]))
    with pytest.raises(InvalidInput, match="noise"):
        simulate(sys, CableController(p), load_reference([[0, 0, 1], [1, 0, 1]], [1.0]), dt=DT,
                 disturbances=Disturbances(position_noise=0.01))
