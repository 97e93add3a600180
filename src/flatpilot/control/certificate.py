"""Sufficient conditions for exponential stability of the Lee SE(3) controller (seed 003's appendix).

Lee, Leok & McClamroch (CDC 2010), as written in seed 003. For a reference with
``|m x_d'' - m g e3| < B``, an initial attitude error ``Psi(R(0), R_d(0)) <= psi_1 < 1`` and gains
``k_x, k_v, k_R, k_Omega``::

    alpha  = sqrt(psi_1 (2 - psi_1)),   e_vmax = max(|e_v(0)|, B / (k_v (1 - alpha)))
    W1  = [[c1 k_x / m,                 -c1 k_v (1 + alpha) / (2 m)],
           [-c1 k_v (1 + alpha) / (2 m), k_v (1 - alpha) - c1      ]]
    W12 = [[k_x e_vmax + c1 B / m, 0], [B, 0]]
    W2  = [[c2 k_R / lambda_max(J),         -c2 k_Omega / (2 lambda_min(J))],
           [-c2 k_Omega / (2 lambda_min(J)), k_Omega - c2                   ]]

    c1 < min(k_v (1 - alpha), 4 m k_x k_v (1 - alpha) / (k_v^2 (1 + alpha)^2 + 4 m k_x), sqrt(k_x m))
    c2 < min(k_Omega, 4 k_Omega k_R lambda_min(J)^2 / (k_Omega^2 lambda_max(J) + 4 k_R lambda_min(J)^2),
             sqrt(k_R lambda_min(J)), sqrt(2 k_R lambda_max(J) / (2 - alpha)))
    lambda_min(W2) > 4 |W12|^2 / lambda_min(W1)

then the zero tracking error is exponentially stable. The second bound on ``c1`` (``c2``) is
exactly where ``W1`` (``W2``) stops being positive definite; the last bound on ``c2`` never binds
(it exceeds ``sqrt(k_R lambda_min(J))``) and is kept as the source writes it. ``|W12|`` is the
spectral norm. :func:`lee_certificate` searches ``c1`` and ``c2`` inside their bounds for the best
margin and reports the constants, or the condition that fails.

The conditions are sufficient, not necessary, and conservative: ``B >= m (g - |x_d''|)``, so
``W12`` is never small, and the paper's own example gains do not pass (see the tests).

Examples
--------
>>> from flatpilot.vehicles import preset
>>> from flatpilot.control import SE3Controller
>>> from flatpilot.control.certificate import lee_certificate
>>> p = preset("lee2010")
>>> from flatpilot.control.se3 import LEE2010_GAINS         # the paper's gains: k_x = 16 m, k_v = 5.6 m
>>> cert = lee_certificate(SE3Controller(p, **LEE2010_GAINS), B=1.2 * p.weight, psi1=0.5)
>>> bool(cert), cert.failed
(False, 'lambda_min(W2) > 4 ||W12||^2 / lambda_min(W1)')
>>> stiff = SE3Controller(p, k_x=50, k_v=200, k_R=1e5, k_Omega=1e4)
>>> cert = lee_certificate(stiff, B=1.2 * p.weight, psi1=0.1)
>>> bool(cert), cert.lambda_min_W2 > cert.required
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flatpilot.errors import InvalidInput, check_positive

__all__ = ["LeeCertificate", "lee_certificate", "reference_force_bound"]

_CONDITION = "lambda_min(W2) > 4 ||W12||^2 / lambda_min(W1)"


@dataclass(frozen=True, eq=False)
class LeeCertificate:
    """What :func:`lee_certificate` found; truthy exactly when the conditions hold.

    Attributes
    ----------
    certified : bool
    failed : str or None
        The condition that fails (None when certified).
    alpha, e_vmax : float
        ``sqrt(psi_1 (2 - psi_1))`` and the velocity-error bound (m/s).
    c1, c2 : float
        The constants chosen (inside their bounds).
    c1_bound, c2_bound : float
        The strict upper bounds on ``c1`` and ``c2``.
    W1, W12, W2 : numpy.ndarray, shape (2, 2)
    lambda_min_W1, lambda_min_W2, norm_W12 : float
    required : float
        ``4 |W12|^2 / lambda_min(W1)``, what ``lambda_min(W2)`` must exceed.
    margin : float
        ``lambda_min(W2) - required``: positive when certified.
    """

    certified: bool
    failed: str | None
    alpha: float
    e_vmax: float
    c1: float
    c2: float
    c1_bound: float
    c2_bound: float
    W1: np.ndarray
    W12: np.ndarray
    W2: np.ndarray
    lambda_min_W1: float
    lambda_min_W2: float
    norm_W12: float
    required: float
    margin: float

    def __bool__(self):
        return self.certified


def lee_certificate(controller, *, B: float, psi1: float, e_v0: float = 0.0) -> LeeCertificate:
    """Check seed 003's sufficient conditions for an :class:`~flatpilot.control.SE3Controller`.

    Parameters
    ----------
    controller : SE3Controller
        Gains ``k_x`` (N/m), ``k_v`` (N s/m), ``k_R`` (N m), ``k_Omega`` (N m s) and its model's
        mass (kg) and inertia (kg m^2).
    B : float
        Bound on ``|m x_d'' - m g e3|`` over the reference (N); see :func:`reference_force_bound`.
    psi1 : float
        Bound on the initial attitude error function, ``0 <= psi1 < 1``.
    e_v0 : float, optional
        Initial velocity error ``|e_v(0)|`` (m/s).

    Returns
    -------
    LeeCertificate

    Raises
    ------
    InvalidInput
        For a controller that is not an SE3Controller, non-positive ``B``, ``psi1`` outside
        [0, 1), negative ``e_v0``.
    """
    from flatpilot.control.se3 import SE3Controller

    if not isinstance(controller, SE3Controller):
        raise InvalidInput(f"controller: expected SE3Controller, got {type(controller).__name__}")
    B = check_positive("B", B)
    e_v0 = check_positive("e_v0", e_v0, allow_zero=True)
    psi1 = check_positive("psi1", psi1, allow_zero=True)
    if psi1 >= 1.0:
        raise InvalidInput(f"psi1: must be below 1 (the attitude error bound), got {psi1}")
    m = controller.model.mass
    eig = np.linalg.eigvalsh(controller.model.inertia)
    j_min, j_max = float(eig[0]), float(eig[-1])
    if controller.k_i != 0.0:
        raise InvalidInput("controller.k_i: the certificate covers Lee 2010's law, without integral action (k_i = 0)")
    kx, kv, kR, kW = controller.gains_vector()[:4]
    alpha = float(np.sqrt(psi1 * (2.0 - psi1)))
    e_vmax = max(e_v0, B / (kv * (1.0 - alpha)))
    W1 = lambda c: np.array([[c * kx / m, -c * kv * (1 + alpha) / (2 * m)],  # noqa: E731
                             [-c * kv * (1 + alpha) / (2 * m), kv * (1 - alpha) - c]])
    W12 = lambda c: np.array([[kx * e_vmax + c * B / m, 0.0], [B, 0.0]])  # noqa: E731
    W2 = lambda c: np.array([[c * kR / j_max, -c * kW / (2 * j_min)],  # noqa: E731
                             [-c * kW / (2 * j_min), kW - c]])
    c1_bound = min(kv * (1 - alpha), 4 * m * kx * kv * (1 - alpha) / (kv**2 * (1 + alpha) ** 2 + 4 * m * kx),
                   np.sqrt(kx * m))
    c2_bound = min(kW, 4 * kW * kR * j_min**2 / (kW**2 * j_max + 4 * kR * j_min**2), np.sqrt(kR * j_min),
                   np.sqrt(2 * kR * j_max / (2 - alpha)))
    c1 = _best(lambda c: _lam_min(W1(c)) / np.linalg.norm(W12(c), 2) ** 2, c1_bound)
    c2 = _best(lambda c: _lam_min(W2(c)), c2_bound)
    w1, w12, w2 = W1(c1), W12(c1), W2(c2)
    l1, l2, n12 = _lam_min(w1), _lam_min(w2), float(np.linalg.norm(w12, 2))
    required = 4 * n12**2 / l1
    ok = l2 > required
    return LeeCertificate(
        certified=bool(ok), failed=None if ok else _CONDITION, alpha=alpha, e_vmax=float(e_vmax),
        c1=float(c1), c2=float(c2), c1_bound=float(c1_bound), c2_bound=float(c2_bound), W1=w1, W12=w12, W2=w2,
        lambda_min_W1=l1, lambda_min_W2=l2, norm_W12=n12, required=float(required), margin=float(l2 - required))


def reference_force_bound(reference, mass: float, gravity: float = 9.81, samples: int = 2001) -> float:
    """``max |m x_d'' - m g e3|`` (N) over ``samples`` times spanning ``reference.duration`` (s).

    Parameters
    ----------
    reference : object with ``duration`` (finite) and ``flat_outputs(t) -> (K, 18)``
    mass : float
        kg.
    gravity : float
        m/s^2.
    samples : int
        Number of evenly spaced times (the bound is that of the samples).
    """
    mass, gravity = check_positive("mass", mass), check_positive("gravity", gravity)
    duration = getattr(reference, "duration", np.inf)
    if not np.isfinite(duration):
        raise InvalidInput("reference: needs a finite duration to bound its acceleration")
    t = np.linspace(0.0, duration, int(samples))
    acc = np.asarray(reference.flat_outputs(t), dtype=float)[:, 6:9] - [0.0, 0.0, gravity]
    return float(mass * np.linalg.norm(acc, axis=1).max())


def _lam_min(W) -> float:
    return float(np.linalg.eigvalsh(W)[0])


def _best(score, bound) -> float:
    """The ``c`` in ``(0, bound)`` that maximizes ``score``: a grid, then a bounded refinement."""
    from scipy.optimize import minimize_scalar

    grid = bound * np.linspace(1e-4, 1.0 - 1e-4, 400)
    values = np.array([score(c) for c in grid])
    i = int(np.argmax(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(lambda c: -score(c), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * bound})
    return float(res.x) if -res.fun >= values[i] else float(grid[i])
