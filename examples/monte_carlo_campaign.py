"""A small Monte Carlo campaign: one plan, many randomized flights, the success rate with its interval.

Run: ``python examples/monte_carlo_campaign.py``
"""

from flatpilot.campaigns.runner import prepare_campaign, run_campaign
from flatpilot.campaigns.spec import parse_campaign
from flatpilot.campaigns.statistics import summarize

spec = parse_campaign("""
[sweep]
scenario = "window"
runs = 16
seed = 1
[sweep.vary]
wind_speed = { uniform = [0.0, 3.0] }
wind_heading = { uniform = [0.0, 6.283185] }
mass_scale = { normal = [1.0, 0.05] }
start_offset = { normal = [0.0, 0.02] }
""", "example campaign")
plan = prepare_campaign(spec)
runs = run_campaign(spec, plan=plan)
summary = summarize(runs, plan.radius, plan.scenario.mission.landing_tolerance)
low, high = summary["success_rate_95"]
print(f"success {100 * summary['success_rate']:.0f} % of {spec.runs} runs (95 % interval {100 * low:.0f}-{100 * high:.0f} %)")
print("outcomes:", summary["failure_modes"])
print(f"goal error median {100 * summary['distributions']['goal_error']['median']:.1f} cm")
assert sum(summary["failure_modes"].values()) == spec.runs
