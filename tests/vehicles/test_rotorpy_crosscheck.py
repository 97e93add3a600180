"""Cross-check against RotorPy's Multirotor (a peer, from the ``bench`` extra), aerodynamics on and off.

flatpilot's ``crazyflie`` and ``hummingbird`` presets are RotorPy's parameter sets. Open loop: both
tumble for 1 s from a moving start under constant unequal rotor speeds (in wind with aerodynamics
on); RotorPy's rotor-speed lag is neutralized by starting its rotors at the commanded speeds.
Closed loop: RotorPy's own SE3Control flies both plants (flatpilot's with motor dynamics on) from an
offset start in wind. RotorPy integrates with DOP853 at rtol = atol = 1e-12, flatpilot with RK4 at a
twentieth of the control step.
"""

import numpy as np
import pytest

from flatpilot.sim import simulate_open_loop
from flatpilot.vehicles import Quadrotor, preset

rotorpy = pytest.importorskip("rotorpy", reason="RotorPy is not installed (pip install -e '.[bench]')")

TIGHT = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}
SUB = 20  # flatpilot RK4 steps per control step


def _peer_params(name):
    from rotorpy.vehicles.crazyflie_params import quad_params as crazyflie
    from rotorpy.vehicles.hummingbird_params import quad_params as hummingbird

    return {"crazyflie": crazyflie, "hummingbird": hummingbird}[name]


@pytest.mark.parametrize("name", ["crazyflie", "hummingbird"])
def test_presets_are_rotorpy_parameter_sets(name):
    qp, p = _peer_params(name), preset(name)
    assert p.mass == qp["mass"] and p.motor_time_constant == qp["tau_m"] and p.k_thrust == qp["k_eta"]
    assert np.array_equal(np.diag(p.inertia), [qp["Ixx"], qp["Iyy"], qp["Izz"]])
    np.testing.assert_allclose(p.rotor_positions, np.array(list(qp["rotor_pos"].values())), rtol=1e-10, atol=1e-15)
    assert np.array_equal(p.rotor_directions, qp["rotor_directions"])
    assert p.torque_coefficient == pytest.approx(qp["k_m"] / qp["k_eta"], rel=1e-15)
    assert (p.rotor_speed_min, p.rotor_speed_max) == (qp["rotor_speed_min"], qp["rotor_speed_max"])
    assert (p.rotor_drag_coefficient, p.induced_inflow_coefficient, p.translational_lift_coefficient,
            p.flapping_coefficient) == (qp["k_d"], qp["k_z"], qp["k_h"], qp["k_flap"])
    assert np.array_equal(p.parasitic_drag, [qp["c_Dx"], qp["c_Dy"], qp["c_Dz"]])


@pytest.mark.parametrize("aero", [False, True])
@pytest.mark.parametrize("name, speeds", [("crazyflie", [1700.0, 1850.0, 1790.0, 1820.0]),
                                          ("hummingbird", [450.0, 480.0, 470.0, 460.0])])
def test_tumbling_open_loop_matches_rotorpy(name, speeds, aero):
    from rotorpy.vehicles.multirotor import Multirotor

    params = preset(name) if aero else _rigid(preset(name))
    speeds = np.array(speeds)  # rad/s, unequal: it tumbles
    wind = np.array([3.0, -2.0, 0.5]) if aero else np.zeros(3)
    x0 = {"x": np.array([0.0, 0.0, 5.0]), "v": np.array([1.0, 0.5, 0.0]), "q": np.array([0.0, 0.0, 0.0, 1.0]),
          "w": np.zeros(3), "wind": wind, "rotor_speeds": speeds.copy()}
    peer = Multirotor(_peer_params(name), initial_state=x0, aero=aero, enable_ground=False, integrator_kwargs=TIGHT)
    state = {k: v.copy() for k, v in x0.items()}
    dt, steps = 0.01, 100
    peer_pos = [state["x"].copy()]
    for _ in range(steps):
        state = peer.step(state, {"cmd_motor_speeds": speeds}, dt)
        peer_pos.append(state["x"].copy())
    peer_pos = np.array(peer_pos)

    quad = Quadrotor(params)
    start = quad.hover_state(x0["x"])
    start[3:6] = x0["v"]
    ours = simulate_open_loop(quad, np.full((steps * SUB, 4), params.k_thrust * speeds**2), dt / SUB, start, wind=wind)
    assert np.linalg.norm(ours[-1, 0:3] - x0["x"]) > 0.5  # it moved far and tumbled
    assert np.abs(np.linalg.norm(ours[-1, 10:13])) > 0.1
    assert np.abs(ours[::SUB, 0:3] - peer_pos).max() < 1e-6
    assert np.allclose(ours[-1, 6:10] * np.sign(ours[-1, 9]), state["q"] * np.sign(state["q"][3]), atol=1e-6)
    if aero:  # the aerodynamics matter at this tolerance: the rigid body alone misses RotorPy by far more
        rigid = simulate_open_loop(Quadrotor(_rigid(params)), np.full((steps * SUB, 4), params.k_thrust * speeds**2),
                                   dt / SUB, start, wind=wind)
        assert np.abs(rigid[::SUB, 0:3] - peer_pos).max() > 1e-2


@pytest.mark.parametrize("name", ["crazyflie", "hummingbird"])
def test_closed_loop_with_rotorpy_se3control_matches_rotorpy(name):
    """RotorPy's SE3Control (motor-speed commands) flies RotorPy's plant and flatpilot's, aero and motor lag on."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.multirotor import Multirotor

    qp = _peer_params(name)
    params = preset(name)
    quad = Quadrotor(params, motor_dynamics=True)
    wind = np.array([2.0, 1.0, 0.0])
    start = quad.hover_state([0.3, -0.2, 1.0])
    x0 = {"x": start[0:3].copy(), "v": np.zeros(3), "q": start[6:10].copy(), "w": np.zeros(3), "wind": wind,
          "rotor_speeds": start[13:17].copy()}
    peer = Multirotor(qp, initial_state=x0, aero=True, enable_ground=False, integrator_kwargs=TIGHT)
    ctrl = SE3Control(qp)
    flat = {"x": np.array([0.0, 0.0, 1.0]), "x_dot": np.zeros(3), "x_ddot": np.zeros(3), "x_dddot": np.zeros(3),
            "x_ddddot": np.zeros(3), "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0}
    dt, steps = 0.01, 150
    theirs = {k: v.copy() for k, v in x0.items()}
    ours = start.copy()
    worst = 0.0
    for k in range(steps):
        cmd = ctrl.update(k * dt, theirs, flat)["cmd_motor_speeds"]
        theirs = peer.step(theirs, {"cmd_motor_speeds": cmd}, dt)
        mine = ctrl.update(k * dt, _as_rotorpy_state(ours, wind), flat)["cmd_motor_speeds"]
        mine = np.clip(mine, params.rotor_speed_min, params.rotor_speed_max)  # as RotorPy's step clips
        ours = simulate_open_loop(quad, np.tile(mine, (SUB, 1)), dt / SUB, ours, wind=wind)[-1]
        worst = max(worst, float(np.abs(ours[0:3] - theirs["x"]).max()))
    assert worst < 1e-6
    assert np.linalg.norm(ours[0:3] - start[0:3]) > 0.1  # it flew toward the set point against the wind


def _rigid(params):
    """``params`` without aerodynamics (RotorPy's ``aero=False``)."""
    return params.replace(parasitic_drag=np.zeros(3), rotor_drag_coefficient=0.0, induced_inflow_coefficient=0.0,
                          translational_lift_coefficient=0.0, flapping_coefficient=0.0)


def _as_rotorpy_state(x, wind):
    return {"x": x[0:3].copy(), "v": x[3:6].copy(), "q": x[6:10].copy(), "w": x[10:13].copy(), "wind": wind,
            "rotor_speeds": x[13:17].copy()}
