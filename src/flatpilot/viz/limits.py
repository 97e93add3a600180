"""Trajectories side by side against the vehicle's limits: speed and rotor thrusts over time.

One column per trajectory (minimum snap and time-optimal, say), on a shared time axis: the speed
with its limit, and the four rotor thrusts from the flatness map with the rotor limits.
matplotlib is imported inside the function and the figure is built on the Agg canvas directly.

Examples
--------
>>> import numpy as np
>>> from flatpilot.trajectory import min_snap_trajectory
>>> from flatpilot.vehicles import preset
>>> traj = min_snap_trajectory(np.array([[0, 0, 1.0], [1, 0, 1.0]]), [2.0])
>>> fig = plot_against_limits({"min snap": traj}, preset("crazyflie"), max_speed=1.0)
>>> len(fig.axes)
2
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_against_limits"]


def plot_against_limits(trajectories: dict, params, path=None, *, max_speed=None, samples: int = 2000, dpi: int = 110):
    """Speed and rotor thrusts of each trajectory against the limits.

    Parameters
    ----------
    trajectories : dict of str to Trajectory
        Label -> trajectory.
    params : QuadrotorParams
        The vehicle (rotor limits, flatness map).
    path : str or os.PathLike, optional
        Save the figure there.
    max_speed : float, optional
        Speed limit (m/s) to draw.
    samples : int, optional
        Samples per trajectory.
    dpi : int, optional
        Resolution when saved.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from flatpilot.trajectory.flatness import flat_state

    n = len(trajectories)
    fig = Figure(figsize=(5.0 * n, 5.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, n, sharex=True, squeeze=False)
    end = max(t.duration for t in trajectories.values())
    for col, (label, traj) in enumerate(trajectories.items()):
        t = np.linspace(0.0, traj.duration, samples)
        flat = traj.flat_outputs(t)
        speed = np.linalg.norm(flat[:, 3:6], axis=1)
        ax = axes[0, col]
        ax.plot(t, speed, color="#4477aa")
        if max_speed is not None:
            ax.axhline(max_speed, color="#cc3311", ls="--", lw=1, label="limit")
            ax.legend(loc="lower right", fontsize=8)
        ax.set_title(f"{label}: {traj.duration:.2f} s")
        ax.set_ylabel("speed (m/s)")
        ax = axes[1, col]
        ax.plot(t, flat_state(flat, params).rotor_thrusts, lw=0.8)
        for limit in (params.rotor_thrust_min, params.rotor_thrust_max):
            ax.axhline(limit, color="#cc3311", ls="--", lw=1)
        ax.set_ylabel("rotor thrusts (N)")
        ax.set_xlabel("time (s)")
        ax.set_xlim(0.0, end)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig
