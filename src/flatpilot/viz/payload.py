"""Plots of one flight of a quadrotor with a cable-suspended load.

Four panels against time: the load's position and reference per axis, the load's position error,
the cable tension (with the planned minimum when given, and the slack intervals shaded) and the
cable angle from the downward vertical. Built on the Agg canvas directly, never through pyplot.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import preset
>>> from flatpilot.vehicles.payload import PayloadParams, SuspendedLoad
>>> from flatpilot.control.payload import CableController, hover_row
>>> from flatpilot.sim.payload import simulate_payload
>>> p = PayloadParams(preset("hummingbird"), load_mass=0.1, cable_length=0.8)
>>> sys = SuspendedLoad(p)
>>> rows = np.tile(hover_row(p, [0.5, 0.0, 1.0]), (501, 1))
>>> flight = simulate_payload(sys, CableController(p), rows, sys.hover_state([0.0, 0.0, 1.0]), 2e-3)
>>> fig = plot_payload_flight(flight, min_tension=0.2)
>>> [ax.get_title() for ax in fig.axes]
['load position and reference', 'load position error', 'cable tension', 'cable angle from the vertical']
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_payload_flight"]

_AXES = ("x", "y", "z")


def plot_payload_flight(flight, path=None, *, title: str | None = None, min_tension: float | None = None,
                        dpi: int = 120):
    """Draw the load's tracking, the cable tension and the cable angle of one payload flight.

    Parameters
    ----------
    flight : PayloadFlight
        One vehicle's histories (:func:`flatpilot.sim.payload.simulate_payload`).
    path : str or os.PathLike, optional
        Write the figure there (PNG, or the format of the suffix).
    title : str, optional
        Figure title.
    min_tension : float, optional
        The lowest tension the plan allowed (N), drawn dashed on the tension panel.
    dpi : int, optional
        Resolution of the written file.

    Returns
    -------
    matplotlib.figure.Figure
        Four axes: load positions (m), load error (m), tension (N), cable angle (deg), all
        against time (s).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from flatpilot.errors import InvalidInput

    if np.ndim(flight.tension) != 1:
        raise InvalidInput("flight: plot_payload_flight draws one vehicle; got a batch")
    fig = Figure(figsize=(11, 8), layout="constrained")
    FigureCanvasAgg(fig)
    ax_pos, ax_err, ax_ten, ax_ang = fig.subplots(2, 2).ravel()
    t = flight.time
    for i, name in enumerate(_AXES):
        line, = ax_pos.plot(t, flight.states[:, i], label=f"load {name}")
        ax_pos.plot(t, flight.rows[:, i], "--", color=line.get_color(), linewidth=1.0, label=f"{name} reference")
    ax_pos.set(xlabel="time (s)", ylabel="position (m)", title="load position and reference")
    ax_pos.legend(fontsize="small", ncols=3)
    ax_err.plot(t, flight.load_error, "k", linewidth=1.0, label="|x_L - x_L,d|")
    ax_err.set(xlabel="time (s)", ylabel="error (m)", title="load position error")
    ax_err.legend(fontsize="small")
    _tension(ax_ten, t, flight.tension, flight.slack, min_tension)
    ax_ang.plot(t, np.degrees(flight.cable_angle), color="#f59f00")
    ax_ang.set(xlabel="time (s)", ylabel="angle (deg)", title="cable angle from the vertical")
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def _tension(ax, t, tension, slack, min_tension):
    ax.plot(t[:-1], tension[:-1], color="#1c7ed6", label="tension")
    if min_tension is not None:
        ax.axhline(min_tension, color="grey", linestyle="--", linewidth=1.0, label="planned minimum")
    if np.any(slack):
        ax.fill_between(t, 0, 1, where=slack, color="#e03131", alpha=0.2, transform=ax.get_xaxis_transform(),
                        label="slack")
    ax.set(xlabel="time (s)", ylabel="tension (N)", title="cable tension")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize="small")
