"""Filter consistency over Monte Carlo runs: NEES and NIS with chi-square bounds (Bar-Shalom et al.,
"Estimation with Applications to Tracking and Navigation", 2001, sec. 5.4).

For M independent runs of a filter whose errors ``e`` (dimension n) have covariance ``P``, the
average NEES ``(1/M) sum e^T P^-1 e`` at each time is chi-square with ``M n`` degrees of freedom
divided by M; a consistent filter keeps it inside the two-sided interval
``[chi2.ppf(a/2, M n) / M, chi2.ppf(1 - a/2, M n) / M]`` about ``1 - a`` of the time. NIS is the
same for innovations and their covariance ``S``.

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation.consistency import chi2_bounds, nees
>>> lo, hi = chi2_bounds(3, 50)
>>> round(lo, 2), round(hi, 2)
(2.36, 3.72)
>>> rng = np.random.default_rng(0)
>>> P = np.broadcast_to(np.diag([1.0, 4.0, 9.0]), (50, 100, 3, 3))
>>> e = rng.standard_normal((50, 100, 3)) * [1.0, 2.0, 3.0]
>>> float(np.mean(nees(e, P))) > lo
True
"""

from __future__ import annotations

import numpy as np
import scipy.stats

from flatpilot.errors import InvalidInput, check_array

__all__ = ["nees", "nis", "chi2_bounds", "ConsistencyReport", "consistency"]


def nees(errors, covariances):
    """Normalized squared errors ``e^T P^-1 e``, shape ``errors.shape[:-1]``.

    Parameters
    ----------
    errors : array_like, shape (..., n)
        True minus estimated (angles wrapped).
    covariances : array_like, shape (..., n, n)
        The filter's covariances (symmetric positive definite).
    """
    e = check_array("errors", errors)
    P = check_array("covariances", covariances)
    if P.shape != e.shape + e.shape[-1:]:
        raise InvalidInput(f"covariances: expected shape {e.shape + e.shape[-1:]}, got {P.shape}")
    try:
        L = np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        raise InvalidInput("covariances: not positive definite") from None
    y = np.linalg.solve(L, e[..., None])[..., 0]
    return np.sum(y * y, axis=-1)


def nis(innovations, innovation_covariances):
    """Normalized innovations squared ``nu^T S^-1 nu`` (same rules as :func:`nees`).

    Parameters
    ----------
    innovations : array_like, shape (..., m)
        Measurement minus prediction.
    innovation_covariances : array_like, shape (..., m, m)
        ``S = H P H^T + R``.
    """
    return nees(innovations, innovation_covariances)


def chi2_bounds(dof: int, runs: int, probability: float = 0.95):
    """Two-sided bounds of the average of ``runs`` chi-square(``dof``) variables.

    Parameters
    ----------
    dof : int
        Dimension of the error (or innovation).
    runs : int
        Number of Monte Carlo runs averaged.
    probability : float
        Probability of the interval.

    Returns
    -------
    (float, float)
    """
    if int(dof) < 1 or int(runs) < 1:
        raise InvalidInput(f"dof, runs: must be positive integers, got {dof}, {runs}")
    if not 0.0 < probability < 1.0:
        raise InvalidInput(f"probability: must be in (0, 1), got {probability}")
    a = 1.0 - probability
    k = int(dof) * int(runs)
    return float(scipy.stats.chi2.ppf(a / 2, k) / runs), float(scipy.stats.chi2.ppf(1 - a / 2, k) / runs)


class ConsistencyReport(dict):
    """``mean`` (time average of the run-averaged statistic), ``inside`` (fraction of times inside
    the bounds), ``bounds`` ``(lo, hi)``, ``dof``, ``runs``; a dict for JSON."""


def consistency(statistic, dof: int, probability: float = 0.95) -> ConsistencyReport:
    """Summarize a NEES or NIS history over Monte Carlo runs.

    Parameters
    ----------
    statistic : array_like, shape (M, K)
        Per run and time.
    dof : int
        Its degrees of freedom.
    probability : float
        Probability of the bounds.
    """
    s = check_array("statistic", statistic)
    if s.ndim != 2:
        raise InvalidInput(f"statistic: expected shape (M, K), got {s.shape}")
    lo, hi = chi2_bounds(dof, s.shape[0], probability)
    avg = s.mean(axis=0)
    return ConsistencyReport(mean=float(avg.mean()), inside=float(np.mean((avg >= lo) & (avg <= hi))),
                             bounds=(lo, hi), dof=int(dof), runs=int(s.shape[0]))
