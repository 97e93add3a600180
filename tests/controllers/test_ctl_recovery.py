"""Recovery from any attitude within rotor limits, Lee 2010's flip with rotor limits, and wind on every preset.

Before attitude came before thrust in the allocation, an SE(3) hover tilted past 90 degrees asked for
negative thrust, the allocation clipped the collective to zero first and no moment was left: the
vehicle fell with its rotors stopped (a Crazyflie tilted 95 degrees at 1 m reached z = -121.6 m in
5 s). And the presets had no drag, so wind did nothing.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flatpilot.control import SE3Controller
from flatpilot.control.se3 import LEE2010_GAINS
from flatpilot.geometry import rotmat_to_quat
from flatpilot.sim import Disturbances, Hover, simulate
from flatpilot.vehicles import Quadrotor, preset, preset_names

from control_support import S_DOWN_TO_UP

HEIGHT = 3.0  # hover point above the floor z = 0 (m)


def test_every_preset_recovers_from_1000_random_attitudes_above_a_floor_3_m_below():
    """1,000 attitudes (uniform on SO(3), plus exactly inverted about x and y, and upright) at rest on the
    hover point, for each of the five presets with its rotor limits and aerodynamics: one batch of 5,000.
    Every flight comes back within 5 cm and none goes below z = 0. The lowest point of a fall is where
    v_z = 0, so sampling every 20 ms misses it by at most a g dt^2 / 2 < 5 mm."""
    names = preset_names()
    q = Rotation.random(1000, random_state=7).as_quat()
    q[0], q[1], q[2] = [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]
    vehicles, controllers, x0 = [], [], []
    for name in names:
        p = preset(name)
        quad = Quadrotor(p)
        start = np.tile(quad.hover_state([0.0, 0.0, HEIGHT]), (len(q), 1))
        start[:, 6:10] = q
        vehicles += [quad] * len(q)
        controllers += [SE3Controller(p)] * len(q)
        x0.append(start)
    res = simulate(vehicles, controllers, Hover([0.0, 0.0, HEIGHT]), duration=6.0, dt=0.002,
                   initial_state=np.concatenate(x0), record_every=10)
    z = res.states[:, :, 2]  # (time, vehicle)
    final = np.linalg.norm(res.states[-1, :, 0:3] - [0.0, 0.0, HEIGHT], axis=1)
    for i, name in enumerate(names):
        part = slice(i * len(q), (i + 1) * len(q))
        assert z[:, part].min() > 0.005, name
        assert final[part].max() < 0.05, name
        assert HEIGHT - z[:, part].min() > 0.3, name  # the inverted ones really fell before turning upright


@pytest.mark.parametrize("name", ["crazyflie", "hummingbird"])
@pytest.mark.parametrize("tilt", [95.0, 120.0, 178.0])
def test_the_reported_tilts_recover_instead_of_falling(name, tilt):
    """The reported cases: at rest at 1 m, tilted about x, SE(3) hover at 1 m (the old code fell 122 m)."""
    p = preset(name)
    quad = Quadrotor(p)
    x0 = quad.hover_state([0.0, 0.0, 1.0])
    x0[6:10] = Rotation.from_euler("x", tilt, degrees=True).as_quat()
    res = simulate(quad, SE3Controller(p), Hover([0.0, 0.0, 1.0]), duration=5.0, dt=0.002, initial_state=x0)
    assert res.positions[:, 2].min() > 0.0
    assert np.linalg.norm(res.positions[-1] - [0.0, 0.0, 1.0]) < 0.01
    assert res.rotor_thrusts[0].max() > 0.1 * p.hover_thrust  # the first command already turns it


def test_lee2010_flip_with_the_paper_gains_and_rotor_limits_converges():
    """The paper's case (ii), nearly upside down (178 degrees), flown in the simulator with the lee2010 preset's
    rotor limits (0 <= f_i <= m g / 2) and aerodynamics: it first falls (the paper's controller asks for
    negative thrust, which rotors cannot give), turns upright, climbs back and converges."""
    p = preset("lee2010")
    R0 = np.array([[1, 0, 0], [0, -0.9995, -0.0314], [0, 0.0314, -0.9995]])
    U, _, Vt = np.linalg.svd(R0)
    quad = Quadrotor(p)
    x0 = quad.hover_state([0.0, 0.0, 0.0])
    x0[6:10] = rotmat_to_quat(S_DOWN_TO_UP @ (U @ Vt) @ S_DOWN_TO_UP)
    # the paper's case has no floor: the vehicle falls about 17 m before it turns and climbs back
    res = simulate(quad, SE3Controller(p, **LEE2010_GAINS), Hover([0.0, 0.0, 0.0]), duration=15.0, dt=0.002,
                   initial_state=x0, floor=None, track_limit=None)
    err = np.linalg.norm(res.positions, axis=1)
    assert res.psi[0] == pytest.approx(1.9995, abs=1e-3)
    assert err.max() > 1.0  # it fell first
    assert err[res.time > 12.0].max() < 1e-3 and res.psi[res.time > 12.0].max() < 1e-6
    assert np.all(res.rotor_thrusts >= p.rotor_thrust_min) and np.all(res.rotor_thrusts <= p.rotor_thrust_max)


@pytest.mark.parametrize("name", ["crazyflie", "hector", "hummingbird", "lee2010", "nanoplus"])
def test_wind_moves_every_preset(name):
    """5 m/s wind with gusts against a hover: the vehicle is pushed downwind off its point (rotor drag and
    parasitic drag); calm air leaves it exactly on the point; the same wind on the rigid body does nothing."""
    p = preset(name)
    quad = Quadrotor(p)
    calm = simulate(quad, SE3Controller(p), Hover([0.0, 0.0, 1.0], duration=3.0), dt=0.002)
    windy = simulate(quad, SE3Controller(p), Hover([0.0, 0.0, 1.0], duration=3.0), dt=0.002,
                     disturbances=Disturbances(wind=[5.0, 0.0, 0.0], gust_std=1.0, seed=2))
    assert np.abs(calm.positions - [0.0, 0.0, 1.0]).max() < 1e-12
    push = windy.positions[:, 0] - calm.positions[:, 0]
    assert push.max() > 0.005  # downwind, millimetres to centimetres
    rigid = simulate(Quadrotor(p.without_aerodynamics()), SE3Controller(p), Hover([0.0, 0.0, 1.0], duration=3.0),
                     dt=0.002, disturbances=Disturbances(wind=[5.0, 0.0, 0.0], gust_std=1.0, seed=2))
    assert np.abs(rigid.positions - calm.positions).max() < 1e-12  # without aerodynamics wind has no handle
