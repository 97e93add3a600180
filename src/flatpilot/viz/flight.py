"""Plots of one closed-loop quadrotor flight (seed 003's result figures).

Four panels against time: position and reference per axis, position error ``x - x_d`` per axis
and its norm, the attitude error function ``Psi`` (log scale), and the four applied rotor thrusts
with the rotor limits when given. matplotlib is imported inside the function; the figure is
built on the Agg canvas directly (``matplotlib.figure.Figure``), never through pyplot, so
plotting changes no global backend.

Examples
--------
>>> import numpy as np
>>> from flatpilot.vehicles import Quadrotor, preset
>>> from flatpilot.control import SE3Controller
>>> from flatpilot.sim import Hover, simulate
>>> p = preset("crazyflie")
>>> quad = Quadrotor(p)
>>> res = simulate(quad, SE3Controller(p), Hover([0, 0, 1.0]), duration=1.0,
...                initial_state=quad.hover_state([0.2, 0, 1.0]))
>>> fig = res.plot()
>>> len(fig.axes)
4
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_flight"]

_AXES = ("x", "y", "z")
#: Fixed margins (fractions of the figure) that fit the labels of an 11 x 8 in figure: cheaper
#: than a computed layout, which measures every label several times.
_MARGINS = {"left": 0.075, "right": 0.985, "bottom": 0.065, "wspace": 0.2, "hspace": 0.28}


def plot_flight(result, path=None, *, title: str | None = None, rotor_limits=None, dpi: int = 120):
    """Draw position vs reference, position error, ``Psi`` and rotor thrusts of one flight.

    Parameters
    ----------
    result : SimulationResult
        A single-vehicle result (``result.single``); for a batch, pass ``result.vehicle(i)``.
    path : str or os.PathLike, optional
        Write the figure there (PNG, or the format of the suffix).
    title : str, optional
        Figure title.
    rotor_limits : (float, float), optional
        ``(f_min, f_max)`` (N), drawn as dashed lines on the thrust panel.
    dpi : int, optional
        Resolution of the written file.

    Returns
    -------
    matplotlib.figure.Figure
        Four axes: positions (m), errors (m), ``Psi`` (dimensionless), rotor thrusts (N), all
        against time (s).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from flatpilot.errors import InvalidInput

    if not getattr(result, "single", False):
        raise InvalidInput("result: plot_flight draws one vehicle; pass result.vehicle(i) for a batch")
    fig = Figure(figsize=(11, 8))
    FigureCanvasAgg(fig)
    ax_pos, ax_err, ax_psi, ax_thr = fig.subplots(2, 2, gridspec_kw=_MARGINS | {"top": 0.91 if title else 0.95}).ravel()
    t = result.time
    _positions(ax_pos, t, result.positions, result.references[:, 0:3])
    _errors(ax_err, t, result.position_error)
    _psi(ax_psi, t, result.psi)
    _thrusts(ax_thr, t, result.rotor_thrusts, rotor_limits)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def _positions(ax, t, p, ref):
    for i, name in enumerate(_AXES):
        line, = ax.plot(t, p[:, i], label=name)
        ax.plot(t, ref[:, i], "--", color=line.get_color(), linewidth=1.0, label=f"{name} reference")
    ax.set(xlabel="time (s)", ylabel="position (m)", title="position and reference")
    ax.legend(fontsize="small", ncols=3)


def _errors(ax, t, e):
    for i, name in enumerate(_AXES):
        ax.plot(t, e[:, i], label=f"{name} - {name}_d")
    ax.plot(t, np.linalg.norm(e, axis=1), "k", linewidth=1.0, label="|x - x_d|")
    ax.set(xlabel="time (s)", ylabel="error (m)", title="position error")
    ax.legend(fontsize="small")


def _psi(ax, t, psi):
    from matplotlib.ticker import LogFormatter

    ax.semilogy(t, np.maximum(psi, 1e-16))
    ax.yaxis.set_major_formatter(LogFormatter())  # "1e-08": plain text, no math-text typesetting
    ax.set(xlabel="time (s)", ylabel="Psi", title="attitude error function Psi")


def _thrusts(ax, t, f, limits):
    for i in range(4):
        ax.plot(t, f[:, i], label=f"f{i + 1}")
    if limits is not None:
        for value in limits:
            ax.axhline(value, color="grey", linestyle="--", linewidth=1.0)
    ax.set(xlabel="time (s)", ylabel="thrust (N)", title="rotor thrusts")
    ax.legend(fontsize="small", ncols=4)
