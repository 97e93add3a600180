"""Plots of estimation quality: estimate vs truth with 3-sigma bands, and uncertainty ellipses.

- :func:`plot_estimate`: for one quadrotor flight on estimates, the estimation error of position
  and attitude per axis against time inside the filter's own ``+-3 sigma`` band (a consistent
  filter keeps the error inside about 99.7 % of the time), and the NEES.
- :func:`plot_ellipses`: for a ground robot, the true and estimated paths with the 3-sigma
  position ellipses at intervals (axes from the eigen-decomposition of the covariance,
  :mod:`flatpilot.estimation.ellipses`).

Figures are built on ``matplotlib.figure.Figure`` (no pyplot, no global backend change).

Examples
--------
>>> import numpy as np
>>> from flatpilot.viz.estimation import plot_ellipses
>>> t = np.linspace(0, 1, 20)
>>> truth = np.column_stack([t, t ** 2, np.zeros(20)])
>>> P = np.broadcast_to(np.diag([0.01, 0.02, 0.001]), (20, 3, 3))
>>> fig = plot_ellipses(truth, truth + 0.01, P, every=5)
>>> len(fig.axes[0].patches) + len(fig.axes[0].lines) >= 6
True
"""

from __future__ import annotations

import numpy as np

from flatpilot.errors import InvalidInput, check_array
from flatpilot.estimation.ellipses import ellipse_points

__all__ = ["plot_estimate", "plot_ellipses"]

_AXES = ("x", "y", "z")


def _figure(size):
    from matplotlib.figure import Figure

    return Figure(figsize=size, layout="constrained")


def plot_estimate(run, path=None, *, vehicle: int = 0, dpi: int = 120):
    """Estimation error with 3-sigma bands (position, attitude) and the NEES of one flight.

    Parameters
    ----------
    run : EstimatedFlight
        From :func:`flatpilot.estimation.flight.fly_on_estimates`.
    path : str or os.PathLike, optional
        Write a PNG there.
    vehicle : int
        Which vehicle of a batch.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = run.errors_batch.shape[1]
    if not 0 <= vehicle < n:
        raise InvalidInput(f"vehicle: index out of range 0..{n - 1}, got {vehicle}")
    t = run.simulation.time
    e, s = run.errors_batch[:, vehicle], run.sigmas_batch[:, vehicle]
    fig = _figure((9, 8))
    axes = fig.subplots(3, 1, sharex=True)
    for ax, block, unit, label in ((axes[0], slice(0, 3), "m", "position"), (axes[1], slice(6, 9), "rad", "attitude")):
        for i, (err, sig) in enumerate(zip(e[:, block].T, s[:, block].T)):
            line, = ax.plot(t, err, lw=1.0, label=f"{label} error {_AXES[i]}")
            ax.fill_between(t, -3 * sig, 3 * sig, color=line.get_color(), alpha=0.15, lw=0)
        ax.set_ylabel(f"{label} error ({unit})")
        ax.legend(loc="upper right", fontsize=8)
    axes[2].semilogy(t, np.maximum(run.nees_batch[:, vehicle], 1e-6), lw=1.0, label="NEES")
    axes[2].axhline(e.shape[-1], color="k", ls="--", lw=0.8, label=f"dimension {e.shape[-1]}")
    axes[2].set_ylabel("NEES")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(loc="upper right", fontsize=8)
    axes[0].set_title("estimate minus truth with the filter's 3-sigma band")
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def plot_ellipses(truth, estimates, covariances, path=None, *, every: int = 10, n_sigma: float = 3.0,
                  dpi: int = 120):
    """Ground-robot paths with the position uncertainty ellipses every ``every`` samples.

    Parameters
    ----------
    truth : array_like, shape (K, 3)
        True poses ``[x, y, theta]``.
    estimates : array_like, shape (K, 3)
        Estimated poses.
    covariances : array_like, shape (K, 3, 3)
        The filter's covariances (the position block is drawn).
    path : str or os.PathLike, optional
        Write a PNG there.
    every : int
        Samples between ellipses.
    n_sigma : float
        Ellipse size in standard deviations.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    matplotlib.figure.Figure
    """
    x = check_array("truth", truth)
    xh = check_array("estimates", estimates)
    P = check_array("covariances", covariances)
    if x.ndim != 2 or x.shape[1] < 2 or xh.shape != x.shape or P.shape[:1] != x.shape[:1]:
        raise InvalidInput(f"truth, estimates, covariances: expected (K, 3), (K, 3), (K, 3, 3); "
                           f"got {x.shape}, {xh.shape}, {P.shape}")
    if int(every) < 1:
        raise InvalidInput(f"every: expected a positive integer, got {every!r}")
    fig = _figure((8, 6))
    ax = fig.subplots()
    ax.plot(x[:, 0], x[:, 1], "k-", lw=1.2, label="truth")
    ax.plot(xh[:, 0], xh[:, 1], "C0--", lw=1.0, label="estimate")
    for k in range(0, len(x), int(every)):
        outline = ellipse_points(xh[k, :2], P[k, :2, :2], n_sigma=n_sigma)
        ax.plot(outline[:, 0], outline[:, 1], "C1-", lw=0.8)
    ax.plot([], [], "C1-", lw=0.8, label=f"{n_sigma:g}-sigma ellipses")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig
