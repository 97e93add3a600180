"""Campaign statistics: success rate with a Wilson interval, failure modes, distributions,
success against each varied parameter, and the worst runs.

The Wilson score interval (Wilson 1927) for ``k`` successes in ``n`` runs at ``z`` (1.96 for 95 %):
``(k + z^2 / 2) / (n + z^2) +/- z sqrt(k (n - k) / n + z^2 / 4) / (n + z^2)``; unlike the normal
approximation it stays inside [0, 1] and is honest at 0 or ``n`` successes.

Examples
--------
>>> [round(x, 4) for x in wilson_interval(0, 10)]
[0.0, 0.2775]
>>> [round(x, 4) for x in wilson_interval(81, 100)]
[0.7222, 0.8749]
"""

from __future__ import annotations

import math

import numpy as np

from flatpilot.campaigns.runner import METRICS, CampaignRuns
from flatpilot.errors import InvalidInput

__all__ = ["wilson_interval", "failure_modes", "summarize", "worst_runs", "success_by_parameter"]

_Z95 = 1.959963984540054


def wilson_interval(successes: int, runs: int, z: float = _Z95) -> tuple[float, float]:
    """The Wilson score interval of a success rate.

    Parameters
    ----------
    successes : int
        ``k``, between 0 and ``runs``.
    runs : int
        ``n``, positive.
    z : float, optional
        Normal quantile (1.96: 95 %).

    Returns
    -------
    (float, float)
        Lower and upper bounds.
    """
    if runs < 1 or not 0 <= successes <= runs:
        raise InvalidInput(f"successes, runs: need 0 <= successes <= runs, runs > 0; got {successes}, {runs}")
    n, k = float(runs), float(successes)
    centre = (k + z * z / 2) / (n + z * z)
    half = z * math.sqrt(k * (n - k) / n + z * z / 4) / (n + z * z)
    return max(0.0, centre - half), min(1.0, centre + half)


def failure_modes(runs: CampaignRuns, radius: float, tolerance: float) -> dict:
    """Runs counted by how they ended: ``success`` and each failure (first that applies).

    Parameters
    ----------
    runs : CampaignRuns
        The campaign's metrics.
    radius : float
        Vehicle radius (m): clearance below it is a collision.
    tolerance : float
        Landing tolerance (m).
    """
    from flatpilot.sim import ExitStatus

    status = runs.column("status").astype(int)
    counts = {"success": int(runs.column("success").sum())}
    failed = runs.column("success") == 0
    for code in np.unique(status[failed]):
        if code != int(ExitStatus.COMPLETE):
            counts[ExitStatus(code).name.lower()] = int(np.sum(failed & (status == code)))
    complete = failed & (status == int(ExitStatus.COMPLETE))
    collided = complete & (runs.column("min_clearance") < radius)
    counts["collided"] = counts.get("collided", 0) + int(collided.sum())
    counts["missed_goal"] = int(np.sum(complete & ~collided & (runs.column("goal_error") > tolerance)))
    return {k: v for k, v in counts.items() if v or k == "success"}


def summarize(runs: CampaignRuns, radius: float, tolerance: float) -> dict:
    """The campaign's headline numbers (what ``summary.json`` holds).

    Parameters
    ----------
    runs : CampaignRuns
        The campaign's metrics.
    radius : float
        Vehicle radius (m).
    tolerance : float
        Landing tolerance (m).
    """
    n = runs.metrics.shape[0]
    k = int(runs.column("success").sum())
    low, high = wilson_interval(k, n)
    dist = {}
    for name in ("rmse", "goal_error", "min_clearance", "peak_thrust"):
        v = runs.column(name)
        dist[name] = {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95)),
                      "min": float(v.min()), "max": float(v.max())}
    return {"runs": n, "successes": k, "success_rate": k / n, "success_rate_95": [low, high],
            "failure_modes": failure_modes(runs, radius, tolerance), "distributions": dist}


def worst_runs(runs: CampaignRuns, count: int) -> list[dict]:
    """The ``count`` worst runs (failures first, then the largest goal error) with their parameters.

    Parameters
    ----------
    runs : CampaignRuns
        The campaign's metrics.
    count : int
        How many.
    """
    order = np.lexsort((-runs.column("goal_error"), runs.column("success")))[:count]
    out = []
    for i in order:
        params = {name: float(runs.parameters[name][i]) for name in runs.spec.vary}
        metrics = {m: float(runs.metrics[i, j]) for j, m in enumerate(METRICS)}
        out.append({"run": int(i), "parameters": params, "metrics": metrics})
    return out


def success_by_parameter(runs: CampaignRuns, bins: int = 8) -> dict:
    """Success rate in quantile bins of each varied, non-constant parameter.

    Parameters
    ----------
    runs : CampaignRuns
        The campaign's metrics.
    bins : int, optional
        Number of bins.

    Returns
    -------
    dict
        name -> ``{"centres": [...], "success_rate": [...], "runs": [...]}``.
    """
    out = {}
    success = runs.column("success")
    for name, dist in runs.spec.vary.items():
        if dist.is_constant:
            continue
        v = runs.parameters[name]
        edges = np.unique(np.quantile(v, np.linspace(0, 1, bins + 1)))
        if edges.size < 2:
            continue
        which = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, edges.size - 2)
        counts = np.bincount(which, minlength=edges.size - 1)
        wins = np.bincount(which, weights=success, minlength=edges.size - 1)
        keep = counts > 0
        out[name] = {"centres": (0.5 * (edges[:-1] + edges[1:]))[keep].tolist(),
                     "success_rate": (wins[keep] / counts[keep]).tolist(), "runs": counts[keep].tolist()}
    return out
