"""Shared helpers for the ground-robot tests."""

import numpy as np
import pytest

from flatpilot.sim.integrate import integrate


def _simulate_time_varying(derivative, x0, inputs_at, duration, dt):
    """RK4 of ``x' = derivative(x, inputs_at(t))`` with the input evaluated at every stage time.

    Time rides along as the last state so the library integrator samples the input exactly where
    RK4 needs it (no zero-order hold). Returns states at ``0, dt, ..., duration``, shape (K + 1, n).
    """
    steps = int(round(duration / dt))

    def augmented(state, _):
        t = state[..., -1]
        u = inputs_at(np.atleast_1d(t))
        return np.concatenate([derivative(state[..., :-1], u.reshape(state[..., :-1].shape[:-1] + u.shape[-1:])),
                               np.ones(state.shape[:-1] + (1,))], axis=-1)

    start = np.append(np.asarray(x0, dtype=float), 0.0)
    return integrate(augmented, start, (lambda k, t, x: None, steps), dt)[:, :-1]


@pytest.fixture
def simulate_time_varying():
    return _simulate_time_varying
