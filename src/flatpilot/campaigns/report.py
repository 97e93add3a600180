"""The campaign report folder: ``summary.json``, ``runs.csv``, plots and ``index.html``.

- ``summary.json``: the campaign (enough to replay any run), the success rate with its Wilson
  95 % interval, failure modes, distributions (median, 5 %, 95 %) of RMSE, goal error, minimum
  clearance and peak rotor thrust, success against each varied parameter, the worst runs with
  their parameters, and the run time;
- ``runs.csv``: one row a run, its parameters and metrics;
- ``distributions.png`` (histograms) and ``success.png`` (success rate against each parameter);
- ``index.html``: the numbers, the worst runs listed, each with its own 3-D viewer
  (``worst/run-NNNNNN.html``, the run replayed in full).
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from flatpilot.campaigns.runner import METRICS, CampaignPlan, CampaignRuns, replay_run
from flatpilot.campaigns.statistics import success_by_parameter, summarize, worst_runs

__all__ = ["campaign_summary", "write_campaign_contents"]


def campaign_summary(plan: CampaignPlan, runs: CampaignRuns, seconds: float) -> dict:
    """Everything ``summary.json`` holds.

    Parameters
    ----------
    plan : CampaignPlan
        The campaign's plan.
    runs : CampaignRuns
        Its metrics.
    seconds : float
        Wall time of the flights (s).
    """
    mission = plan.scenario.mission
    out = summarize(runs, plan.radius, mission.landing_tolerance)
    out.update({"campaign": runs.spec.to_dict(), "scenario": plan.scenario.name, "seconds": seconds,
                "vehicle_steps": int(runs.spec.runs * round((plan.trajectory.duration + plan.scenario.simulation.settle_time)
                                                            / plan.scenario.simulation.dt)),
                "success_by_parameter": success_by_parameter(runs),
                "worst_runs": worst_runs(runs, runs.spec.keep_worst)})
    return out


def _runs_csv(runs: CampaignRuns, path: Path) -> None:
    names = list(runs.spec.vary)
    cols = ["run", *names, *METRICS]
    data = np.column_stack([np.arange(runs.metrics.shape[0]), *[runs.parameters[n] for n in names], runs.metrics])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")


def _plots(runs: CampaignRuns, summary: dict, folder: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(14, 3.2))
    for ax, (name, unit) in zip(axes, (("rmse", "m"), ("goal_error", "m"), ("min_clearance", "m"), ("peak_thrust", "N"))):
        ax.hist(runs.column(name), bins=40, color="#4477aa")
        ax.set_xlabel(f"{name.replace('_', ' ')} ({unit})")
    axes[0].set_ylabel("runs")
    fig.tight_layout()
    fig.savefig(folder / "distributions.png", dpi=90)
    plt.close(fig)
    by = summary["success_by_parameter"]
    fig, axes = plt.subplots(1, max(1, len(by)), figsize=(3.4 * max(1, len(by)), 3.0), squeeze=False)
    for ax, (name, row) in zip(axes[0], by.items()):
        ax.plot(row["centres"], row["success_rate"], "o-", color="#228833")
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(name.replace("_", " "))
    axes[0][0].set_ylabel("success rate")
    fig.tight_layout()
    fig.savefig(folder / "success.png", dpi=90)
    plt.close(fig)


def _worst_viewers(plan: CampaignPlan, worst: list, folder: Path) -> list[str]:
    from flatpilot.scenario.report import scene_of
    from flatpilot.viz.viewer import write_viewer

    (folder / "worst").mkdir()
    pages = []
    for row in worst:
        flight = replay_run(plan, row["run"])
        base = plan.report
        base.result, base.message = flight, f"run {row['run']}: " + ("success" if row["metrics"]["success"] else "failed")
        page = f"worst/run-{row['run']:06d}.html"
        write_viewer(scene_of(base), folder / page)
        pages.append(page)
    plan.report.result = None
    return pages


def write_campaign_contents(plan: CampaignPlan, runs: CampaignRuns, summary: dict, folder) -> None:
    """Write the report's files into ``folder`` (an empty folder the caller owns).

    Parameters
    ----------
    plan : CampaignPlan
        The campaign's plan (its worst runs are replayed for their viewers).
    runs : CampaignRuns
        The metrics.
    summary : dict
        :func:`campaign_summary`'s output.
    folder : path-like
        Where to write.
    """
    folder = Path(folder)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _runs_csv(runs, folder / "runs.csv")
    _plots(runs, summary, folder)
    pages = _worst_viewers(plan, summary["worst_runs"], folder)
    low, high = summary["success_rate_95"]
    rows = "".join(
        f"<tr><td><a href='{page}'>{row['run']}</a></td><td>{'yes' if row['metrics']['success'] else 'no'}</td>"
        f"<td>{row['metrics']['goal_error']:.3f}</td><td>{row['metrics']['rmse']:.3f}</td>"
        f"<td>{html.escape(json.dumps({k: round(v, 4) for k, v in row['parameters'].items()}))}</td></tr>"
        for row, page in zip(summary["worst_runs"], pages))
    modes = ", ".join(f"{k}: {v}" for k, v in summary["failure_modes"].items())
    (folder / "index.html").write_text(f"""<!doctype html><html><head><meta charset="utf-8">
<title>flatpilot campaign - {html.escape(summary['scenario'])}</title>
<style>body{{font-family:sans-serif;margin:2em}}td,th{{padding:2px 8px;text-align:left}}</style></head><body>
<h1>Campaign: {html.escape(summary['scenario'])}, {summary['runs']} runs</h1>
<p>Success rate <b>{100 * summary['success_rate']:.1f} %</b> (95 % interval {100 * low:.1f} - {100 * high:.1f} %).
Outcomes: {html.escape(modes)}. Flown in {summary['seconds']:.1f} s.</p>
<img src="distributions.png"><br><img src="success.png">
<h2>Worst runs</h2><p>Replay one with <code>flatpilot fly --replay REPORT_DIR RUN</code>.</p>
<table><tr><th>run</th><th>success</th><th>goal error (m)</th><th>RMSE (m)</th><th>parameters</th></tr>{rows}</table>
<p><a href="runs.csv">runs.csv</a> · <a href="summary.json">summary.json</a></p></body></html>
""")
