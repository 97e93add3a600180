"""``flatpilot sweep``: Monte Carlo campaigns of a scenario, and ``flatpilot fly --replay``.

::

    flatpilot sweep [CAMPAIGN | SCENARIO] [--runs N] [--seed S]
                    [--executor local|process|dask|dask://HOST:PORT] [--workers N]
                    [--resume CHECKPOINT] [--out DIR]
    flatpilot fly --replay REPORT_DIR RUN

``CAMPAIGN`` is a campaign file (a ``[sweep]`` table, :mod:`flatpilot.campaigns.spec`); a scenario
(built-in name or file; default ``rubble``) is swept with the default variations. The report
(``summary.json``, ``runs.csv``, plots, ``index.html`` with the worst runs in the 3-D viewer;
:mod:`flatpilot.campaigns.report`) goes to ``DIR`` (default ``flatpilot-out/sweep-<scenario>``;
with ``--resume``, the checkpoint's folder), checked before any work; ``checkpoint.json`` there
is updated as chunks finish. Exit codes (:mod:`flatpilot.cli.common`): 0 the campaign ran (its
success rate is the answer, whatever it is), 1 the scenario could not be planned, 2 bad input,
130 interrupted (the checkpoint is kept; the message says how to resume).

Examples
--------
>>> import argparse
>>> sub = argparse.ArgumentParser(prog="flatpilot").add_subparsers(dest="command")
>>> args = add_sweep_parser(sub).parse_args(["rubble", "--runs", "1000"])
>>> args.campaign, args.runs, args.executor
('rubble', 1000, 'local')
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from flatpilot.cli.common import (EXIT_INTERRUPTED, EXIT_MISSION_FAILED, EXIT_OK, add_shared_options, guarded,
                                  non_negative_int, positive_int)

__all__ = ["add_sweep_parser", "run_sweep", "run_replay"]


def add_sweep_parser(subparsers, parents=()) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to an ``argparse`` subparsers object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers()``.
    parents : sequence of argparse.ArgumentParser
        Shared option parsers.

    Returns
    -------
    argparse.ArgumentParser
        The ``sweep`` parser; its ``func`` default is :func:`run_sweep`.
    """
    p = subparsers.add_parser("sweep", parents=list(parents), help="Monte Carlo campaign of a scenario",
                              description="Fly many randomized runs of a scenario and report the statistics.")
    p.add_argument("campaign", nargs="?", default=None,
                   help="a campaign file ([sweep] table) or a scenario (built-in name or file; default: rubble)")
    p.add_argument("--runs", type=positive_int, metavar="N", help="number of runs (default: the campaign's, or 100)")
    p.add_argument("--executor", default="local", metavar="WHERE",
                   help="local (default), process, dask (a local cluster) or dask://HOST:PORT")
    p.add_argument("--workers", type=positive_int, metavar="N", help="processes of a process pool or local Dask cluster")
    p.add_argument("--resume", metavar="CHECKPOINT", help="continue the campaign saved in CHECKPOINT")
    p.add_argument("--chunk", type=positive_int, default=512, metavar="N", help="runs per task and checkpoint (512)")
    add_shared_options(p)
    p.set_defaults(func=run_sweep)
    return p


def run_sweep(args) -> int:
    """Run ``flatpilot sweep`` from parsed arguments; returns the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_sweep_parser`.
    """
    return guarded(_sweep, args, "flatpilot sweep")


def _spec(args):
    from flatpilot.campaigns.spec import default_campaign, load_campaign
    from flatpilot.errors import InvalidInput

    if args.resume:
        if args.campaign is not None or args.runs is not None:
            raise InvalidInput("--resume takes the campaign from the checkpoint; drop "
                               + ("CAMPAIGN" if args.campaign is not None else "--runs"))
        return _checkpoint_spec(args.resume)
    name = args.campaign or "rubble"
    spec = load_campaign(name) if name.endswith(".toml") and _is_campaign(name) else default_campaign(name)
    changes = {k: v for k, v in (("runs", args.runs), ("seed", getattr(args, "seed", None))) if v is not None}
    return spec.replace(**changes) if changes else spec


def _is_campaign(path) -> bool:
    from flatpilot.world.files import read_text

    return any(line.strip() == "[sweep]" for line in read_text(path, "campaign or scenario file").splitlines())


def _checkpoint_spec(path):
    from flatpilot.campaigns.spec import CampaignSpec
    from flatpilot.errors import FileFormatError
    from flatpilot.world.files import read_text

    try:
        key = json.loads(read_text(path, "checkpoint"))["key"]
        return CampaignSpec.from_dict(key["campaign"], str(path)), key["chunk"]
    except (json.JSONDecodeError, KeyError, TypeError):
        raise FileFormatError(str(path), "not a campaign checkpoint") from None


def _sweep(args):
    from flatpilot.campaigns.report import campaign_summary, write_campaign_contents
    from flatpilot.campaigns.runner import PlanningFailed, prepare_campaign, run_campaign
    from flatpilot.output import check_name, check_output_folder, claim_output_folder, record_outputs
    from flatpilot.tuning.executors import check_executor_spec

    check_executor_spec(args.executor)
    spec = _spec(args)
    chunk = args.chunk
    if isinstance(spec, tuple):
        spec, chunk = spec
    name = Path(spec.scenario).stem if spec.scenario.endswith(".toml") else spec.scenario
    default = Path(args.resume).parent if args.resume else Path("flatpilot-out") / f"sweep-{check_name(name, 'scenario name')}"
    target = check_output_folder(getattr(args, "out", None) or default, "--out")
    quiet = getattr(args, "quiet", False) or getattr(args, "json", False)
    try:
        plan = prepare_campaign(spec)
    except PlanningFailed as exc:
        print(f"flatpilot sweep: mission failed: {exc}", file=sys.stderr)
        return EXIT_MISSION_FAILED
    out = claim_output_folder(target, "--out")
    if not args.resume:
        _clear_own_files(out)
    checkpoint = Path(args.resume) if args.resume else out / "checkpoint.json"
    record_outputs(out, [checkpoint.name])
    if not quiet:
        print(f"sweep {spec.scenario}: {spec.runs} runs, varying {', '.join(spec.vary) or 'nothing'}")
    start = time.perf_counter()
    try:
        runs = run_campaign(spec, executor=args.executor, chunk=chunk, checkpoint=checkpoint, progress=not quiet,
                            plan=plan)
    except KeyboardInterrupt:
        print(f"flatpilot sweep: interrupted; continue with: flatpilot sweep --resume {checkpoint}", file=sys.stderr)
        return EXIT_INTERRUPTED
    summary = campaign_summary(plan, runs, time.perf_counter() - start)
    record_outputs(out, ["summary.json", "runs.csv", "distributions.png", "success.png", "index.html", "worst"])
    write_campaign_contents(plan, runs, summary, out)
    low, high = summary["success_rate_95"]
    if getattr(args, "json", False):
        print(json.dumps({"success_rate": summary["success_rate"], "success_rate_95": [low, high],
                          "failure_modes": summary["failure_modes"], "runs": spec.runs, "out": str(out)}))
    elif not quiet:
        modes = ", ".join(f"{k} {v}" for k, v in summary["failure_modes"].items())
        print(f"success {100 * summary['success_rate']:.1f} % of {spec.runs} runs (95 % interval "
              f"{100 * low:.1f}-{100 * high:.1f} %); {modes}; flown in {summary['seconds']:.1f} s")
        print(f"report: {out}  (open {out / 'index.html'}; replay a run: flatpilot fly --replay {out} RUN)")
    return EXIT_OK


def _clear_own_files(folder: Path) -> None:
    """Remove what flatpilot wrote into ``folder`` before (the files its marker lists), nothing else."""
    import shutil

    from flatpilot.output import owned_files, write_marker

    for name in owned_files(folder) or ():
        path = folder / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()
    write_marker(folder, ())


def run_replay(args) -> int:
    """``flatpilot fly --replay REPORT_DIR RUN``: one run of a campaign, flown and reported in full.

    Parameters
    ----------
    args : argparse.Namespace
        ``replay`` holds ``[REPORT_DIR, RUN]``.
    """
    from flatpilot.campaigns.runner import prepare_campaign, replay_run
    from flatpilot.campaigns.spec import CampaignSpec
    from flatpilot.errors import FileFormatError, InvalidInput
    from flatpilot.scenario.pipeline import judge_flight
    from flatpilot.scenario.report import write_report
    from flatpilot.world.files import read_text

    folder, run = args.replay
    try:
        run = non_negative_int(run)
    except argparse.ArgumentTypeError:
        raise InvalidInput(f"--replay: RUN must be a run number, got {run!r}") from None
    summary_path = Path(folder) / "summary.json"
    try:
        spec = CampaignSpec.from_dict(json.loads(read_text(summary_path, "campaign summary"))["campaign"], str(summary_path))
    except (json.JSONDecodeError, KeyError, TypeError):
        raise FileFormatError(str(summary_path), "not a campaign report's summary") from None
    if run >= spec.runs:
        raise InvalidInput(f"--replay: the campaign has runs 0..{spec.runs - 1}, got {run}")
    name = Path(spec.scenario).stem if spec.scenario.endswith(".toml") else spec.scenario
    from flatpilot.output import check_output_folder

    target = check_output_folder(getattr(args, "out", None) or Path("flatpilot-out") / f"{name}-run-{run}", "--out")
    plan = prepare_campaign(spec)
    report = plan.report
    report.result = replay_run(plan, run)
    with _timed(report, "simulate"):
        judge_flight(report)
    out = write_report(report, target, animation=getattr(args, "animation", False))
    quiet = getattr(args, "quiet", False) or getattr(args, "json", False)
    if not quiet:
        verdict = "success" if report.status else f"mission failed ({report.status.value})"
        print(f"run {run} of {spec.scenario}: {verdict}: {report.message}")
        print(f"report: {out}")
    return EXIT_OK if report.status else EXIT_MISSION_FAILED


class _timed:
    def __init__(self, report, stage):
        self.report, self.stage = report, stage

    def __enter__(self):
        self.start = time.perf_counter()

    def __exit__(self, *exc):
        self.report.timings[self.stage] = round(time.perf_counter() - self.start, 4)
        return False
