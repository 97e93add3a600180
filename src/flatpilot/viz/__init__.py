"""Plots, animations and the interactive HTML viewer of worlds and flights.

Every picture of a flight is drawn from one *scene* dict (:mod:`flatpilot.viz.scene`):
:func:`write_viewer` writes the self-contained offline 3-D viewer (``index.html``),
:func:`plot_scene` and :func:`plot_tracking` the PNG views of the world with the search path and
the planned and flown trajectories, :func:`animate_scene` the GIF (or MP4) animation. Time series
of one flight are plotted by :func:`plot_flight`, payload flights (tension, cable angle) by
:func:`plot_payload_flight`, ground-robot missions by
:func:`plot_ground_mission`, gain tuning by :func:`plot_convergence` and :func:`plot_comparison`.

Names load on first use, and matplotlib only inside the plotting functions, so importing this
package is cheap.
"""

from importlib import import_module

_EXPORTS = {
    "validate_scene": "scene",
    "downsample_indices": "scene",
    "downsample_scene": "scene",
    "scene_time_range": "scene",
    "write_viewer": "viewer",
    "viewer_html": "viewer",
    "plot_scene": "world_plot",
    "plot_tracking": "world_plot",
    "animate_scene": "world_plot",
    "plot_flight": "flight",
    "plot_payload_flight": "payload",
    "plot_ground_mission": "ground",
    "plot_convergence": "tuning",
    "plot_comparison": "tuning",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(f"flatpilot.viz.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'flatpilot.viz' has no attribute {name!r}")


def __dir__():
    return __all__
