"""Plots of a gain tuning: convergence, and default against tuned gains on held-out flights.

matplotlib is imported inside each function; figures are drawn on the Agg canvas without pyplot,
so no global backend is changed and no figure is left open.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> from flatpilot.viz.tuning import plot_convergence
>>> path = pathlib.Path(tempfile.mkdtemp()) / "convergence.png"
>>> fig = plot_convergence(np.array([0.3, 0.2, 0.2]), np.array([5.0, 1.0, 0.6]), default_cost=0.3, path=path)
>>> path.is_file()
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_convergence", "plot_comparison"]


def plot_convergence(history, median_costs=None, default_cost: float | None = None, path=None):
    """Best-so-far (and swarm-median) cost per iteration, log scale.

    Parameters
    ----------
    history : array_like, shape (K,)
        Best cost after each iteration (m-equivalent).
    median_costs : array_like, shape (K,), optional
        Median cost of the swarm at each iteration.
    default_cost : float, optional
        Cost of the default gains, drawn as a horizontal line.
    path : str or Path, optional
        Write a PNG there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure((6, 4))
    ax = fig.subplots()
    best = np.asarray(history, dtype=float)
    k = np.arange(1, best.size + 1)
    ax.plot(k, best, marker="o", ms=3, label="best so far")
    if median_costs is not None:
        ax.plot(k, np.asarray(median_costs, dtype=float), alpha=0.6, label="swarm median")
    if default_cost is not None:
        ax.axhline(default_cost, color="k", ls="--", lw=1, label="default gains")
    ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("cost (m)")
    ax.set_title("Particle swarm convergence")
    ax.legend()
    fig.tight_layout()
    return _finish(fig, path)


def plot_comparison(validation, path=None):
    """Position RMSE per held-out flight, default against tuned, and the top view of each flight.

    Parameters
    ----------
    validation : ValidationReport
        From :class:`flatpilot.tuning.TuningResult` (``result`` holds the default flights, then the
        tuned ones).
    path : str or Path, optional
        Write a PNG there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(validation.names)
    V = len(names)
    fig = _figure((4 * (V + 1), 4))
    axes = fig.subplots(1, V + 1, squeeze=False)
    bars = axes[0, 0]
    x = np.arange(V)
    bars.bar(x - 0.2, validation.default_rmse, 0.4, label="default")
    bars.bar(x + 0.2, validation.tuned_rmse, 0.4, label="tuned")
    bars.set_xticks(x, names, rotation=30)
    bars.set_ylabel("position RMSE (m)")
    bars.set_title(f"held out: mean RMSE {-100 * validation.improvement:+.0f} %")
    bars.legend()
    result = validation.result
    positions, references = result.positions, result.references
    for i, ax in enumerate(axes[0, 1:]):
        ax.plot(references[:, i, 0], references[:, i, 1], "k--", lw=1, label="reference")
        ax.plot(positions[:, i, 0], positions[:, i, 1], label="default")
        ax.plot(positions[:, V + i, 0], positions[:, V + i, 1], label="tuned")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(names[i])
    axes[0, 1].legend()
    fig.tight_layout()
    return _finish(fig, path)


def _figure(size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _finish(fig, path):
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
