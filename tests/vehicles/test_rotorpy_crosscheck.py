"""Cross-check against RotorPy's Multirotor (a peer, from the ``bench`` extra).

Crazyflie parameters as RotorPy has them (x frame, arm 0.043 m, k_m 7.8e-10), constant unequal
rotor speeds, no aerodynamics; RotorPy's rotor-speed lag is neutralized by starting its rotors at
the commanded speeds. Both tumble for 1 s from rest.
"""

import numpy as np
import pytest

from flatpilot.sim import simulate_open_loop
from flatpilot.vehicles import Quadrotor, preset

rotorpy = pytest.importorskip("rotorpy", reason="RotorPy is not installed (pip install -e '.[bench]')")


def test_tumbling_open_loop_matches_rotorpy():
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    params = preset("crazyflie").replace(
        frame="x", arm_length=0.043, torque_coefficient=quad_params["k_m"] / quad_params["k_eta"]
    )
    speeds = np.array([1700.0, 1850.0, 1790.0, 1820.0])  # rad/s, unequal: it tumbles
    x0 = {"x": np.array([0.0, 0.0, 5.0]), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
          "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": speeds.copy()}
    peer = Multirotor(quad_params, initial_state=x0, aero=False, enable_ground=False,
                      integrator_kwargs={"method": "DOP853", "rtol": 1e-12, "atol": 1e-12})
    state = {k: v.copy() for k, v in x0.items()}
    dt, steps = 0.01, 100
    peer_pos = [state["x"].copy()]
    for _ in range(steps):
        state = peer.step(state, {"cmd_motor_speeds": speeds}, dt)
        peer_pos.append(state["x"].copy())
    peer_pos = np.array(peer_pos)

    quad = Quadrotor(params)
    ours = simulate_open_loop(quad, np.full((steps * 20, 4), params.k_thrust * speeds**2), dt / 20,
                              quad.hover_state([0.0, 0.0, 5.0]))
    assert np.linalg.norm(ours[-1, 0:3] - x0["x"]) > 0.5  # it moved far and tumbled
    assert np.abs(np.linalg.norm(ours[-1, 10:13])) > 1.0
    assert np.abs(ours[::20, 0:3] - peer_pos).max() < 1e-6
    assert np.allclose(ours[-1, 6:10] * np.sign(ours[-1, 9]), state["q"] * np.sign(state["q"][3]), atol=1e-6)
