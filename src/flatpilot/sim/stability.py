"""The largest stable step of the sampled closed loop: what ``simulate`` checks ``dt`` against.

Each feedback loop of a controller is, linearized about hover, a double integrator under PD
control with gains in acceleration units: ``e'' = u``, ``u = -a e - b e'`` (``a`` 1/s^2, ``b`` 1/s;
``QuadController.loop_gains``). The simulator holds ``u`` over a step and integrates with RK4,
and with motor dynamics the applied acceleration follows the command through the first-order lag
``f' = (u - f) / tau``. For the linear system ``z' = A z + B u`` with ``u`` held, one RK4 step is
exactly ``z+ = P(hA) z + h Q(hA) B u`` with ``P(M) = I + M + M^2/2 + M^3/6 + M^4/24`` and
``Q(M) = I + M/2 + M^2/6 + M^3/24``, so the sampled closed loop is ``z+ = (P + h Q B K) z``. The
step is stable when that matrix's spectral radius is at most one; :func:`largest_stable_step`
finds the first ``h`` where it is not (a scan on a log grid refined by bisection). Without
feedback the motor lag alone limits RK4 to ``h < 2.785 tau``.

This is the linearization: it bounds the step of the attitude and position loops near hover; it
is not a proof for large manoeuvres (those also end with a status, never silently).

Examples
--------
>>> import numpy as np

from flatpilot.errors import InvalidInput
>>> h = largest_stable_step(np.array([[625.0, 45.0]]), 0.0)     # 25 rad/s attitude loop, no lag
>>> bool(0.03 < h < 0.05), bool(spectral_radius(625.0, 45.0, 0.0, 0.9 * h) <= 1.0)
(True, True)
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput

__all__ = ["spectral_radius", "largest_stable_step", "sampled_loop", "check_step"]


def sampled_loop(a, b, tau, h) -> np.ndarray:
    """The one-step matrices of loops with gains ``a``, ``b`` (arrays (L,)) at step ``h``: (L, d, d).

    Parameters
    ----------
    a, b : array_like, shape (L,)
        Stiffness (1/s^2) and damping (1/s) of each loop.
    tau : float
        Actuator time constant (s), 0 for none.
    h : float
        Step (s).
    """
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    L = a.size
    d = 3 if tau > 0 else 2
    A = np.zeros((d, d))
    A[0, 1] = 1.0
    B = np.zeros(d)
    if tau > 0:
        A[1, 2], A[2, 2], B[2] = 1.0, -1.0 / tau, 1.0 / tau
    else:
        B[1] = 1.0
    M = h * A
    I = np.eye(d)
    M2 = M @ M
    M3 = M2 @ M
    P = I + M + M2 / 2 + M3 / 6 + M3 @ M / 24
    QB = h * (I + M / 2 + M2 / 6 + M3 / 24) @ B
    K = np.zeros((L, d))
    K[:, 0], K[:, 1] = -a, -b
    return P[None] + QB[None, :, None] * K[:, None, :]


def spectral_radius(a, b, tau, h) -> np.ndarray:
    """Spectral radius of each sampled loop (module docstring); shape (L,) or a float for scalars.

    Parameters
    ----------
    a, b : float or array_like, shape (L,)
        Loop gains (1/s^2, 1/s).
    tau : float
        Actuator time constant (s), 0 for none.
    h : float
        Step (s).
    """
    rho = np.abs(np.linalg.eigvals(sampled_loop(a, b, tau, h))).max(axis=-1)
    return float(rho[0]) if np.ndim(a) == 0 else rho


def largest_stable_step(loops, tau, *, upper: float = 10.0) -> float:
    """The largest step (s) at which every loop is stable (module docstring).

    Parameters
    ----------
    loops : array_like, shape (L, 2)
        ``[a, b]`` per loop (1/s^2, 1/s); may be empty (then only the lag limits the step).
    tau : float
        Actuator time constant (s), 0 for none.
    upper : float
        Largest step considered (s); returned when nothing is unstable below it.
    """
    loops = np.asarray(loops, float).reshape(-1, 2)
    if loops.shape[0] == 0:
        loops = np.zeros((1, 2))

    def stable(h):
        return bool(np.all(spectral_radius(loops[:, 0], loops[:, 1], tau, h) <= 1.0 + 1e-12))

    grid = np.geomspace(1e-7, upper, 200)
    bad = next((i for i, h in enumerate(grid) if not stable(h)), None)
    if bad is None:
        return float(upper)
    if bad == 0:
        return 0.0
    lo, hi = grid[bad - 1], grid[bad]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(lo)


def check_step(vehicles, controllers, dt) -> None:
    """Refuse ``dt`` above the largest stable step of any (vehicle, controller) pair of a batch.

    Parameters
    ----------
    vehicles : sequence of vehicles
        Registered plant kinds (their ``lag`` is the actuator time constant).
    controllers : sequence of controllers
        Their optional ``loop_gains()`` (L, 2); a controller without it adds no loop.
    dt : float
        The step (s).

    Raises
    ------
    InvalidInput
        Naming the largest stable step, when ``dt`` is above it for some pair; saying that no step
        is, when the loops are unstable even in continuous time (gains too high for the lag);
        giving a controller's own ``unstable_reason()`` when it has one.
    """
    from flatpilot.sim.kinds import plant_kind

    pairs = {}
    for i in range(max(len(vehicles), len(controllers))):
        v, c = vehicles[i % len(vehicles)], controllers[i % len(controllers)]
        pairs.setdefault((id(v), id(c)), (v, c))
    seen = {}
    for v, c in pairs.values():
        reason = getattr(c, "unstable_reason", lambda: None)()
        if reason:
            raise InvalidInput(reason)
        gains = getattr(c, "loop_gains", None)
        loops = np.asarray(gains(), float).reshape(-1, 2) if callable(gains) else np.zeros((0, 2))
        tau = plant_kind(v).lag(v)
        seen.setdefault((tau, loops.tobytes()), (v, c, loops, tau))
    for v, c, loops, tau in seen.values():
        ab = loops if loops.size else np.zeros((1, 2))
        if np.all(spectral_radius(ab[:, 0], ab[:, 1], tau, dt) <= 1.0 + 1e-12):
            continue
        limit = largest_stable_step(loops, tau)
        name = getattr(getattr(v, "params", None), "name", type(v).__name__)
        if limit == 0.0:
            raise InvalidInput(
                f"dt: no step is stable for {type(c).__name__} on {name!r}: its linearized feedback loops with "
                f"the motor time constant {tau} s are unstable however small the step (the gains are too high "
                f"for the lag); lower the controller's gains or fly without motor dynamics")
        raise InvalidInput(
            f"dt: {dt} s is above the largest stable step {limit:.6g} s for {type(c).__name__} on {name!r} "
            f"(linearized feedback loops under RK4 with the command held over the step"
            f"{f', motor time constant {tau} s' if tau else ''}); use dt <= {limit:.6g}")
