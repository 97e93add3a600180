"""Pictures of estimation quality: estimate vs truth with 3-sigma bands, NEES against its chi-square
bounds, uncertainty ellipses on the map, and the estimate and its uncertainty in the viewer scene.

- :func:`plot_error_bands`: the estimated and true positions, then per block the estimation error
  (truth minus estimate) against time inside the filter's own ``+-3 sigma`` band (a consistent
  filter keeps the error inside about 99.7 % of the time), then the NEES with the two-sided 95 %
  chi-square bounds of one run, ``[chi2.ppf(0.025, n), chi2.ppf(0.975, n)]``.
- :func:`plot_estimate` (a quadrotor flight on estimates: position and attitude) and
  :func:`plot_ground_estimate` (a ground robot: position and heading) draw it for a flight.
- :func:`plot_ellipses`: for a ground robot, the true and estimated paths over the map with the
  3-sigma position ellipses at intervals (axes from the eigen-decomposition of the covariance,
  :mod:`flatpilot.estimation.ellipses`).
- :func:`uncertainty_outlines`: the same ellipses (2-D, lifted to a height) or the principal
  sections of the 3-D ellipsoids as closed outlines for the viewer
  (:func:`flatpilot.viz.scene.robot_estimate`).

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
import scipy.stats

from flatpilot.errors import InvalidInput, check_array
from flatpilot.estimation.ellipses import ellipse_points, ellipsoid_sections

__all__ = ["plot_error_bands", "plot_estimate", "plot_ground_estimate", "plot_ellipses", "uncertainty_outlines",
           "nees_bounds", "magnification"]

_AXES = ("x", "y", "z")


def _figure(size):
    from matplotlib.figure import Figure

    return Figure(figsize=size, layout="constrained")


def nees_bounds(dof: int, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided chi-square bounds of one run's NEES with ``dof`` degrees of freedom.

    Parameters
    ----------
    dof : int
        Dimension of the estimated state.
    probability : float
        Probability inside the bounds.

    Examples
    --------
    >>> [round(b, 2) for b in nees_bounds(3)]
    [0.22, 9.35]
    """
    a = 0.5 * (1.0 - probability)
    return float(scipy.stats.chi2.ppf(a, dof)), float(scipy.stats.chi2.ppf(1.0 - a, dof))


def magnification(covariances, extent: float, n_sigma: float = 3.0, share: float = 0.02) -> float:
    """A round factor (1, 2 or 5 times a power of ten, at least 1) that draws the median
    ``n_sigma`` semi-major axis of ``covariances`` at about ``share`` of ``extent``.

    Centimetre ellipses on a map of tens of metres are invisible at their true size; drawn
    magnified (and labelled so) their sizes still compare with each other.

    Parameters
    ----------
    covariances : array_like, shape (K, d, d)
        Position covariances (m^2).
    extent : float
        Size of the drawing (m), e.g. the map's diagonal.
    n_sigma : float
        Ellipse size in standard deviations.
    share : float
        Wanted size of the median ellipse as a fraction of ``extent``.

    Examples
    --------
    >>> import numpy as np
    >>> magnification(np.broadcast_to(np.eye(2) * 1e-4, (5, 2, 2)), 30.0)   # 3 cm ellipses, 60 cm wanted
    20.0
    """
    P = check_array("covariances", covariances, ndim=3)
    major = n_sigma * np.sqrt(np.clip(np.linalg.eigvalsh(P)[:, -1], 0.0, None))
    size = float(np.median(major))
    want = share * float(extent) / size if size > 0 else 1.0
    if want <= 1.0:
        return 1.0
    decade = 10.0 ** np.floor(np.log10(want))
    return float(decade * max(m for m in (1.0, 2.0, 5.0) if m * decade <= want * (1 + 1e-12)))


def plot_error_bands(t, errors, sigmas, nees, blocks, path=None, *, truth=None, estimate=None, dpi: int = 120):
    """Estimate vs truth, errors in their 3-sigma bands per block, and the NEES in its 95 % bounds.

    Parameters
    ----------
    t : array_like, shape (K,)
        Times (s).
    errors : array_like, shape (K, n)
        Truth minus estimate.
    sigmas : array_like, shape (K, n)
        The filter's standard deviations of the same components.
    nees : array_like, shape (K,)
        Normalized estimation error squared with ``n`` degrees of freedom.
    blocks : sequence of (label, unit, indices, names)
        One panel each: e.g. ``("position", "m", [0, 1, 2], "xyz")``.
    path : str or os.PathLike, optional
        Write a PNG there.
    truth, estimate : array_like, shape (K, d), optional
        True and estimated positions, drawn in a first panel.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = check_array("t", t, ndim=1)
    e = check_array("errors", errors, shape=(t.size, None))
    s = check_array("sigmas", sigmas, shape=e.shape)
    nees = check_array("nees", nees, shape=(t.size,))
    with_paths = truth is not None and estimate is not None
    fig = _figure((9, 2.6 * (len(blocks) + 1 + with_paths)))
    axes = fig.subplots(len(blocks) + 1 + with_paths, 1, sharex=True)
    if with_paths:
        for i, (true, est) in enumerate(zip(np.asarray(truth, float).T, np.asarray(estimate, float).T)):
            line, = axes[0].plot(t, true, lw=1.2, label=f"true {_AXES[i]}")
            axes[0].plot(t, est, "--", lw=1.0, color=line.get_color(), label=f"estimated {_AXES[i]}")
        axes[0].set_ylabel("position (m)")
        axes[0].legend(loc="upper right", fontsize=7, ncol=2)
        axes[0].set_title("estimate vs truth; below, truth minus estimate with the filter's 3-sigma band")
    for ax, (label, unit, idx, names) in zip(axes[with_paths:], blocks):
        for i, name in zip(idx, names):
            line, = ax.plot(t, e[:, i], lw=1.0, label=f"{label} error {name}")
            ax.fill_between(t, -3 * s[:, i], 3 * s[:, i], color=line.get_color(), alpha=0.15, lw=0)
        ax.set_ylabel(f"{label} error ({unit})")
        ax.legend(loc="upper right", fontsize=8)
    dof = e.shape[1]
    lo, hi = nees_bounds(dof)
    ax = axes[-1]
    ax.semilogy(t, np.maximum(nees, 1e-6), lw=1.0, label=f"NEES (mean {np.mean(nees):.2f})")
    ax.axhline(dof, color="k", ls="--", lw=0.8, label=f"dimension {dof}")
    ax.axhline(lo, color="C2", ls=":", lw=1.0, label=f"95 % chi-square bounds [{lo:.2f}, {hi:.2f}]")
    ax.axhline(hi, color="C2", ls=":", lw=1.0)
    ax.set_ylabel("NEES")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper right", fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def plot_estimate(run, path=None, *, vehicle: int = 0, dpi: int = 120):
    """Estimate vs truth, position and attitude errors with 3-sigma bands and the NEES of one flight.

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
    blocks = (("position", "m", range(0, 3), _AXES), ("attitude", "rad", range(6, 9), _AXES))
    return plot_error_bands(run.simulation.time, run.errors_batch[:, vehicle], run.sigmas_batch[:, vehicle],
                            run.nees_batch[:, vehicle], blocks, path,
                            truth=run.simulation.states_batch[:, vehicle, 0:3],
                            estimate=run.estimates_batch[:, vehicle, 0:3], dpi=dpi)


def plot_ground_estimate(estimator, path=None, *, dpi: int = 120):
    """Estimate vs truth, position and heading errors with 3-sigma bands and the NEES of a ground robot.

    Parameters
    ----------
    estimator : GroundEstimator
        After the flight (:class:`flatpilot.estimation.ground.GroundEstimator`).
    path : str or os.PathLike, optional
        Write a PNG there.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    matplotlib.figure.Figure
    """
    sigmas = np.sqrt(np.diagonal(estimator.covariances, axis1=1, axis2=2))
    blocks = (("position", "m", range(2), _AXES), ("heading", "rad", [2], ["theta"]))
    return plot_error_bands(estimator.times, estimator.errors(), sigmas, estimator.nees(), blocks, path,
                            truth=estimator.truth[:, :2], estimate=estimator.estimates[:, :2], dpi=dpi)


def plot_ellipses(truth, estimates, covariances, path=None, *, every: int = 10, n_sigma: float = 3.0,
                  obstacles=(), scale: float = 1.0, dpi: int = 120):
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
    obstacles : sequence of array_like, shape (>= 4,)
        Map rectangles ``[xmin, xmax, ymin, ymax, ...]`` (m) drawn under the paths, e.g. a
        scene's ``boxes``.
    scale : float
        Draw the ellipses this many times their size around their centres (say so in the legend),
        e.g. :func:`magnification`.
    dpi : int
        Resolution of the PNG.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.patches import Rectangle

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
    for box in obstacles:
        ax.add_patch(Rectangle((box[0], box[2]), box[1] - box[0], box[3] - box[2], color="0.6", lw=0))
    ax.plot(x[:, 0], x[:, 1], "k-", lw=1.2, label="truth")
    ax.plot(xh[:, 0], xh[:, 1], "C0--", lw=1.0, label="estimate")
    for k in range(0, len(x), int(every)):
        outline = xh[k, :2] + scale * (ellipse_points(xh[k, :2], P[k, :2, :2], n_sigma=n_sigma) - xh[k, :2])
        ax.plot(outline[:, 0], outline[:, 1], "C1-", lw=0.8)
    drawn = f" (drawn x{scale:g})" if scale != 1 else ""
    ax.plot([], [], "C1-", lw=0.8, label=f"{n_sigma:g}-sigma ellipses{drawn}")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def uncertainty_outlines(centres, covariances, *, count: int = 12, n_sigma: float = 3.0, height: float = 0.0,
                         scale: float = 1.0):
    """Closed outlines of the position uncertainty at ``count`` samples spread over the flight.

    Parameters
    ----------
    centres : array_like, shape (K, d)
        Estimated positions (m), ``d = 2`` (a ground robot) or 3.
    covariances : array_like, shape (K, d, d)
        Their covariances (m^2).
    count : int
        How many samples get outlines (first and last included).
    n_sigma : float
        Size in standard deviations.
    height : float
        z (m) of the 2-D ellipses.
    scale : float
        Outlines drawn this many times their size around their centres.

    Returns
    -------
    list of numpy.ndarray, each shape (M, 3)
        One ellipse per sample in 2-D; the three principal sections of the ellipsoid in 3-D.
    """
    c = check_array("centres", centres, ndim=2)
    d = c.shape[1]
    P = check_array("covariances", covariances, shape=(len(c), d, d))
    if d not in (2, 3) or int(count) < 1:
        raise InvalidInput(f"centres, count: expected (K, 2) or (K, 3) and a positive count, got {c.shape}, {count!r}")
    picks = np.unique(np.linspace(0, len(c) - 1, min(int(count), len(c))).astype(int))
    if d == 3:
        return [c[k] + scale * (section - c[k]) for k in picks
                for section in ellipsoid_sections(c[k], P[k], n_sigma=n_sigma)]
    outlines = [c[k] + scale * (ellipse_points(c[k], P[k], n_sigma=n_sigma) - c[k]) for k in picks]
    return [np.column_stack([xy, np.full(len(xy), float(height))]) for xy in outlines]
