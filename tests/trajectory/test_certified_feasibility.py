"""Certified feasibility: exact polynomial extrema, proven body bounds, and time scaling that holds between samples."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flatpilot.trajectory import feasibility, min_snap_trajectory, scale_to_limits
from flatpilot.trajectory.bounds import TimeModel, body_quantities, bound_body_quantities
from flatpilot.trajectory.extrema import norm_extrema, tilt_extrema
from flatpilot.trajectory.feasibility import meets_limits, vehicle_limits
from flatpilot.trajectory.flatness import flat_state
from flatpilot.trajectory.polynomial import PiecewisePolynomial
from flatpilot.trajectory.primitives import Hover
from flatpilot.trajectory.reference import Trajectory
from flatpilot.vehicles import preset, preset_names

DENSE = 400_000


def dense_quantities(traj, params, samples=DENSE):
    t = np.linspace(traj.t0, traj.t0 + traj.duration, samples)
    fs = flat_state(traj.flat_outputs(t), params)
    return {"rotor_thrust": fs.rotor_thrusts, "body_rate": np.linalg.norm(fs.omega, axis=1), "tilt": fs.tilt,
            "speed": np.linalg.norm(fs.flat[:, 3:6], axis=1), "acceleration": np.linalg.norm(fs.flat[:, 6:9], axis=1),
            "jerk": np.linalg.norm(fs.flat[:, 9:12], axis=1), "thrust": fs.thrust}


def worst_excess(traj, params, limits):
    """Largest violation of any limit over the dense samples, relative to the limit."""
    q = dense_quantities(traj, params)
    return max(max(float(np.max(q[k] - hi)), float(np.max(lo - q[k]))) / abs(hi) for k, (lo, hi) in limits.items())


def random_case(rng, n_segments):
    """Waypoints flown at 0.5..3 m/s over durations of 0.03, 0.3 or 1 s (short segments are short)."""
    T = rng.choice([0.03, 0.3, 1.0], n_segments)
    step = rng.normal(size=(n_segments, 3))
    step *= (rng.uniform(0.5, 3.0, n_segments) * T / np.linalg.norm(step, axis=1))[:, None]
    return np.vstack([[0.0, 0.0, 4.0], [0.0, 0.0, 4.0] + np.cumsum(step, axis=0)]), T


# ---- exact extrema ---------------------------------------------------------------------------------
def scipy_norm_maxima(pos, j):
    """Per-segment max of |p^(j)| by scipy: PPoly of |p^(j)|^2 (numpy products), roots of its derivative."""
    from numpy.polynomial import polynomial as P
    from scipy.interpolate import PPoly

    local = pos.local_coefficients()                                   # (N, D+1, 3) in t - t_i
    rows = []
    for seg in local:
        comps = [P.polyder(seg[:, d], j) for d in range(3)]
        rows.append(sum(P.polymul(c, c) for c in comps))
    width = max(len(r) for r in rows)
    c = np.array([np.pad(r, (0, width - len(r))) for r in rows])      # ascending
    sq = PPoly(c[:, ::-1].T.copy(), pos.breakpoints)
    out = []
    for i in range(pos.n_segments):
        a, b = pos.breakpoints[i], pos.breakpoints[i + 1]
        r = sq.derivative().roots(extrapolate=False)
        cand = np.concatenate([[a, b], r[(r >= a) & (r <= b)]])
        out.append(np.sqrt(max(sq(cand).max(), 0.0)))
    return np.array(out)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 6), st.sampled_from([3, 4, 5]))
def test_polynomial_norm_maxima_match_scipy(seed, n, order):
    rng = np.random.default_rng(seed)
    W = rng.uniform(-3, 3, (n + 1, 3))
    T = np.exp(rng.uniform(np.log(0.03), np.log(3.0), n))
    pos = min_snap_trajectory(W, T, order=order).position
    for j in (1, 2, 3):
        hi = norm_extrema(pos, j)[1]
        np.testing.assert_allclose(hi, scipy_norm_maxima(pos, j), rtol=1e-7, atol=1e-9 * hi.max())


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 5))
def test_tilt_maximum_is_the_local_maximum_of_dense_samples(seed, n):
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(seed)
    W = rng.uniform(-2, 2, (n + 1, 3))
    pos = min_snap_trajectory(W, np.exp(rng.uniform(np.log(0.3), np.log(3.0), n))).position

    def tilt(t):
        a = pos.evaluate(np.atleast_1d(t), 2) + [0.0, 0.0, 9.81]
        return np.arccos(np.clip(a[:, 2] / np.linalg.norm(a, axis=1), -1, 1))

    lo, hi = tilt_extrema(pos, 9.81)
    for i in range(n):
        a, b = pos.breakpoints[i], pos.breakpoints[i + 1]
        t = np.linspace(a, b, 2001)
        k = int(np.argmax(tilt(t)))
        step = (b - a) / 2000
        res = minimize_scalar(lambda x: -tilt(x)[0], bounds=(max(a, t[k] - step), min(b, t[k] + step)),
                              method="bounded", options={"xatol": 1e-12})
        best = max(-res.fun, tilt(t).max())
        assert best <= hi[i] + 1e-9 and hi[i] - best <= 1e-7
        assert lo[i] <= tilt(t).min() + 1e-9


def test_speed_violation_intervals_are_exact():
    traj = min_snap_trajectory([[0, 0, 1], [2, 0, 1], [2, 2, 1]], [1.5, 1.0])
    rep = feasibility(traj, preset("hector"), max_speed=1.5)
    t = np.linspace(0, traj.duration, 1_000_001)
    fast = np.linalg.norm(traj.evaluate(t, 1), axis=1) > 1.5
    edges = np.flatnonzero(np.diff(fast.astype(int)))
    expected = t[edges].reshape(-1, 2)
    got = np.array(rep.violations["speed"])
    assert got.shape == expected.shape
    np.testing.assert_allclose(got, expected, atol=2 * traj.duration / 1e6)


# ---- the flatness map on time models ----------------------------------------------------------------
def test_component_flatness_map_matches_flat_state():
    rng = np.random.default_rng(0)
    params = preset("lee2010")
    F = rng.normal(size=(500, 18)) * 3
    fs = flat_state(F, params)
    rate, rotors = body_quantities(tuple(F[:, 6:9].T), tuple(F[:, 9:12].T), tuple(F[:, 12:15].T),
                                   tuple(F[:, 15:18].T), params)
    np.testing.assert_allclose(rate, np.linalg.norm(fs.omega, axis=1), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(np.column_stack(rotors), fs.rotor_thrusts, rtol=1e-9,
                               atol=1e-9 * np.abs(fs.rotor_thrusts).max())


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=6, max_size=6), st.floats(0.0, 1.0), st.sampled_from(
    ["mul", "div", "sqrt", "cos", "sin", "square", "rdiv"]))
def test_time_model_operations_contain_every_value(coeffs, error, op):
    a0, a1, a2, b0, b1, b2 = coeffs
    tau = np.linspace(-1, 1, 2001)
    # x(tau) = a0 + a1 tau + e(tau) with |e| <= error: try the extreme remainders
    for e in (-error, 0.0, error):
        x = a0 + a1 * tau + e * np.sin(7 * tau + a2)
        y = b0 + b1 * tau + e * np.cos(5 * tau + b2)
        X, Y = TimeModel(a0, a1, error), TimeModel(b0, b1, error)
        if op == "mul":
            v, M = x * y, X * Y
        elif op == "div":
            v, M = x / y, X / Y
        elif op == "rdiv":
            v, M = 2.0 / y, 2.0 / Y
        elif op == "sqrt":
            v, M = np.sqrt(np.maximum(x, 0.0)), X.sqrt()
        elif op == "square":
            v, M = x * x, X.square()
        else:
            v, M = getattr(np, op)(x), getattr(X, op)()
        if not np.all(np.isfinite(v)):
            continue
        lo, hi = np.nan_to_num(M.lo, nan=-np.inf), np.nan_to_num(M.hi, nan=np.inf)    # NaN reads as unbounded
        assert np.all(v >= lo - 1e-12 * (1 + np.abs(v))) and np.all(v <= hi + 1e-12 * (1 + np.abs(v)))


# ---- proven body bounds -----------------------------------------------------------------------------
def test_sampled_rotor_maxima_miss_a_peak_three_times_higher():
    # Five 0.3 s segments: samples every 10 ms see 66 kN; the peak between them is 249 kN.
    params = preset("hector")
    rng = np.random.default_rng(14)
    traj = min_snap_trajectory(rng.uniform(-0.5, 0.5, (6, 3)), np.full(5, 0.3))
    dense = dense_quantities(traj, params)
    rep = feasibility(traj, params)
    assert rep.state.rotor_thrusts.max() < 0.5 * dense["rotor_thrust"].max()
    for k in ("rotor_thrust", "body_rate"):
        top = dense[k].max()
        assert top <= rep.maxima[k] <= top + 2e-4 * max(top, abs(dense[k].min()))
    assert rep.minima["rotor_thrust"] <= dense["rotor_thrust"].min()
    for k in ("speed", "acceleration", "jerk", "thrust", "tilt"):
        assert dense[k].max() <= rep.maxima[k] * (1 + 1e-12) and rep.maxima[k] - dense[k].max() <= 1e-4 * rep.maxima[k]


@pytest.mark.parametrize("yaw", [0.7, "facing"])
def test_body_bounds_are_within_their_tolerance(yaw):
    params = preset("hummingbird")
    rng = np.random.default_rng(3)
    W, T = random_case(rng, 5)
    traj = min_snap_trajectory(W, T, yaw=yaw).scaled(2.0)
    dense = dense_quantities(traj, params)
    res = bound_body_quantities(traj, params, rtol=1e-5)
    assert res.refined
    for k in ("rotor_thrust", "body_rate"):
        assert res.sample_max[k] <= dense[k].max() * (1 + 1e-9) + 1e-12 or res.sample_max[k] <= res.upper[k]
        assert dense[k].max() <= res.upper[k] <= res.sample_max[k] + res.tolerance[k] * (1 + 1e-6)
    assert res.lower["rotor_thrust"] <= dense["rotor_thrust"].min()


def test_singular_thrust_is_unbounded_not_hidden():
    # z'' = -g + 12 (t - 0.5)^2: free fall at t = 0.5 s, where the thrust direction is undefined.
    params = preset("hector")
    from numpy.polynomial import polynomial as P

    z = P.polyadd([10.0, 0.0, -params.gravity / 2], P.polypow([-0.5, 1.0], 4))
    c = np.zeros((1, 5, 3))
    c[0, :, 2], c[0, 1, 0] = z, 0.1
    traj = Trajectory(PiecewisePolynomial([1.0], c))
    res = bound_body_quantities(traj, params, rtol=1e-3, max_boxes=20_000)
    assert res.upper["body_rate"] > 1e3 or not np.isfinite(res.upper["body_rate"])


def test_a_primitive_is_sampled_and_says_so():
    rep = feasibility(Hover([0, 0, 1], duration=2.0), preset("hector"))
    assert rep.ok and not rep.certified


# ---- time scaling ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", preset_names())
def test_scaled_trajectories_meet_every_limit_between_samples(name):
    params = preset(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    for yaw in ("facing", float(rng.uniform(-3, 3))):
        W, T = random_case(rng, int(rng.integers(3, 7)))
        traj = min_snap_trajectory(W, T, yaw=yaw)
        lim = dict(max_body_rate=rng.uniform(1, 6), max_tilt=rng.uniform(0.3, 1.0), max_speed=rng.uniform(1, 5),
                   max_accel=rng.uniform(2, 8))
        scaled, factor = scale_to_limits(traj, params, **lim)
        assert worst_excess(scaled, params, vehicle_limits(params, **lim)) <= 1e-6
        assert feasibility(scaled, params, **lim).ok
        assert not meets_limits(traj, params, vehicle_limits(params, **lim), factor / 1.01)   # not needlessly slow
