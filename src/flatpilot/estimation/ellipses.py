"""Uncertainty ellipses from a 2-D covariance's eigen-decomposition (seed 002: "the smaller the
ellipse, the lesser the uncertainty"; equal eigenvalues give a circle), and the principal
sections of a 3-D uncertainty ellipsoid.

For ``P = V diag(l1, l2) V^T`` (``l1 >= l2``), the ellipse ``{x : x^T P^-1 x = k^2}`` has
semi-axes ``k sqrt(l1)`` along ``v1`` and ``k sqrt(l2)`` along ``v2``. ``k`` is the number of
standard deviations, or ``sqrt(chi2.ppf(probability, 2))`` for a probability contour. In 3-D the
ellipsoid ``{x : x^T P^-1 x = k^2}`` is drawn by its three principal sections: the ellipses in
the planes of two eigenvectors, with semi-axes ``k sqrt(l_i)`` and ``k sqrt(l_j)``
(:func:`ellipsoid_sections`).

Examples
--------
>>> import numpy as np
>>> from flatpilot.estimation.ellipses import covariance_ellipse
>>> axes, angle = covariance_ellipse(np.array([[4.0, 0.0], [0.0, 1.0]]), n_sigma=3.0)
>>> axes.tolist(), float(angle)
([6.0, 3.0], 0.0)
"""

from __future__ import annotations

import numpy as np
import scipy.stats

from flatpilot.errors import InvalidInput, check_array

__all__ = ["covariance_ellipse", "ellipse_points", "ellipsoid_sections"]


def _scale(n_sigma, probability):
    if probability is not None:
        if not 0.0 < probability < 1.0:
            raise InvalidInput(f"probability: must be in (0, 1), got {probability}")
        return float(np.sqrt(scipy.stats.chi2.ppf(probability, 2)))
    if not np.isfinite(n_sigma) or n_sigma <= 0:
        raise InvalidInput(f"n_sigma: must be positive, got {n_sigma}")
    return float(n_sigma)


def covariance_ellipse(P, n_sigma: float = 1.0, probability: float | None = None):
    """Semi-axes and orientation of the uncertainty ellipse of ``P``.

    Parameters
    ----------
    P : array_like, shape (..., 2, 2)
        Symmetric positive semi-definite covariances (m^2).
    n_sigma : float
        Standard deviations along each axis.
    probability : float, optional
        Instead of ``n_sigma``: the contour holding this probability of a Gaussian.

    Returns
    -------
    axes : numpy.ndarray, shape (..., 2)
        Semi-major, semi-minor (m).
    angle : numpy.ndarray, shape (...)
        Direction of the major axis from the x axis (rad, in ``(-pi/2, pi/2]``).
    """
    P = check_array("P", P)
    if P.shape[-2:] != (2, 2):
        raise InvalidInput(f"P: expected shape (..., 2, 2), got {P.shape}")
    if np.any(np.abs(P[..., 0, 1] - P[..., 1, 0]) > 1e-9 * (1.0 + np.abs(P).max())):
        raise InvalidInput("P: must be symmetric")
    lam, V = np.linalg.eigh(P)
    if np.any(lam < -1e-12 * (1.0 + np.abs(lam).max())):
        raise InvalidInput("P: must be positive semi-definite")
    k = _scale(n_sigma, probability)
    axes = k * np.sqrt(np.clip(lam[..., ::-1], 0.0, None))
    major = V[..., :, 1]
    angle = np.arctan2(major[..., 1], major[..., 0])
    angle = np.where(angle > np.pi / 2, angle - np.pi, np.where(angle <= -np.pi / 2, angle + np.pi, angle))
    return axes, angle


def ellipse_points(center, P, n_sigma: float = 1.0, probability: float | None = None, points: int = 64):
    """Closed outline (points + 1, 2) of the uncertainty ellipse of ``P`` around ``center``.

    Parameters
    ----------
    center : array_like, shape (2,)
        m.
    P : array_like, shape (2, 2)
        Covariance.
    n_sigma : float
        Standard deviations.
    probability : float, optional
        Probability contour instead.
    points : int
        Vertices on the outline.
    """
    c = check_array("center", center, shape=(2,))
    (a, b), angle = covariance_ellipse(P, n_sigma, probability)
    t = np.linspace(0.0, 2.0 * np.pi, int(points) + 1)
    ca, sa = np.cos(angle), np.sin(angle)
    x, y = a * np.cos(t), b * np.sin(t)
    return np.stack([c[0] + ca * x - sa * y, c[1] + sa * x + ca * y], axis=1)


def ellipsoid_sections(center, P, n_sigma: float = 1.0, points: int = 48) -> np.ndarray:
    """The three principal sections (3, points + 1, 3) of the uncertainty ellipsoid of ``P``.

    Parameters
    ----------
    center : array_like, shape (3,)
        m.
    P : array_like, shape (3, 3)
        Symmetric positive semi-definite covariance (m^2).
    n_sigma : float
        Standard deviations along each axis.
    points : int
        Vertices on each closed outline.

    Returns
    -------
    numpy.ndarray, shape (3, points + 1, 3)
        Section ``m`` lies in the plane of the eigenvectors ``(i, j) = (0, 1), (0, 2), (1, 2)``
        (largest eigenvalue first); every point ``x`` satisfies ``(x - c)^T P^-1 (x - c) = k^2``.

    Examples
    --------
    >>> import numpy as np
    >>> s = ellipsoid_sections(np.zeros(3), np.diag([9.0, 4.0, 1.0]))
    >>> np.abs(s).max(axis=(1, 2)).round(6).tolist()
    [3.0, 3.0, 2.0]
    """
    c = check_array("center", center, shape=(3,))
    P = check_array("P", P, shape=(3, 3))
    if np.any(np.abs(P - P.T) > 1e-9 * (1.0 + np.abs(P).max())):
        raise InvalidInput("P: must be symmetric")
    lam, V = np.linalg.eigh(P)
    if np.any(lam < -1e-12 * (1.0 + np.abs(lam).max())):
        raise InvalidInput("P: must be positive semi-definite")
    k = _scale(n_sigma, None)
    axes = k * np.sqrt(np.clip(lam[::-1], 0.0, None))
    V = V[:, ::-1]
    t = np.linspace(0.0, 2.0 * np.pi, int(points) + 1)
    return np.stack([c + np.outer(axes[i] * np.cos(t), V[:, i]) + np.outer(axes[j] * np.sin(t), V[:, j])
                     for i, j in ((0, 1), (0, 2), (1, 2))])
