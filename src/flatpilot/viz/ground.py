"""Plots for ground robots: the C-space mission (map, inflation, A*, plan, executed poses).

matplotlib is imported inside the functions. Figures are built on the Agg canvas directly
(``matplotlib.figure.Figure``), never through pyplot, so plotting changes no global backend.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_ground_mission"]


def plot_ground_mission(result, path=None, *, heading_arrows: int = 20):
    """Draw a :class:`~flatpilot.scenario.ground_mission.GroundMissionResult`.

    Left: the map (black), its inflation by the footprint (grey), A*'s cell path, the pruned
    waypoints, the planned spline, the tracked trajectory with heading arrows, the parking
    manoeuvre, start and goal poses. Right: distance to the reference while tracking and to the
    goal while parking (log scale).

    Parameters
    ----------
    result : GroundMissionResult
    path : str or os.PathLike, optional
        Write the figure there (format from the suffix, e.g. ``.png``).
    heading_arrows : int, optional
        Number of heading arrows along the executed trajectory.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 5))
    FigureCanvasAgg(fig)
    ax_map, ax_err = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    _draw_map(ax_map, result, heading_arrows)
    _draw_errors(ax_err, result)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def _draw_map(ax, result, heading_arrows):
    grid = result.grid
    lo = grid.origin
    hi = grid.origin + np.array(grid.shape) * grid.resolution
    extent = (lo[0], hi[0], lo[1], hi[1])
    arrow = 0.04 * float(np.max(hi - lo))                     # heading arrow length (m)
    layers = np.where(grid.occupied, 2, np.where(result.cspace.occupied, 1, 0)).T
    ax.imshow(layers, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=2, interpolation="nearest")
    ax.plot(*result.cell_path.T, ".", color="tab:orange", ms=3, label="A* cells")
    ax.plot(*result.waypoints.T, "s", color="tab:purple", ms=5, label="waypoints")
    s = np.linspace(0.0, result.path.duration, 400)
    ax.plot(*result.path.evaluate(s).T, "--", color="tab:blue", label="plan")
    tracked = result.states[~result.parking]
    ax.plot(*tracked[:, :2].T, color="tab:green", lw=1.5, label="tracked")
    if result.parking.any():
        ax.plot(*result.states[result.parking, :2].T, color="tab:red", lw=1.5, label="parking")
    pose = tracked[np.linspace(0, len(tracked) - 1, max(heading_arrows, 2)).astype(int)]
    ax.quiver(pose[:, 0], pose[:, 1], np.cos(pose[:, 2]), np.sin(pose[:, 2]), color="tab:green",
              angles="xy", scale_units="xy", scale=1.0 / arrow, width=0.004)
    for label, p, color in (("start", result.states[0], "tab:red"), ("goal", result.goal, "black")):
        ax.quiver(p[0], p[1], np.cos(p[2]), np.sin(p[2]), color=color, angles="xy", scale_units="xy",
                  scale=1.0 / (1.5 * arrow), width=0.008, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{result.status.name}: {'parked' if result.reached_goal else 'not parked'}, "
                 f"clearance {result.min_clearance:.3f} m")
    ax.legend(loc="best", fontsize=8)


def _draw_errors(ax, result):
    tracking = ~result.parking
    error = np.linalg.norm(result.states[:, :2] - result.reference, axis=1)
    ax.semilogy(result.time[tracking], np.maximum(error[tracking], 1e-16), label="tracking error (m)")
    if result.parking.any():
        ax.semilogy(result.time[result.parking], np.maximum(error[result.parking], 1e-16), label="distance to goal (m)")
    ax.set_xlabel("t (s)")
    ax.set_title(f"final: {result.position_error:.2e} m, {result.heading_error:.2e} rad")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
