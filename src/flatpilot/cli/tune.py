"""``flatpilot tune``: particle-swarm gain tuning from the command line.

::

    flatpilot tune [SCENARIO] --controller {pd,so3,se3} --particles N --iterations K
                   [--executor local|process|dask|dask://HOST:PORT] [--resume CHECKPOINT]
                   [--out DIR] [--seed S]

``SCENARIO`` is a tuning set (``mixed``, ``tracking``, ``attitude``) or a trajectory JSON file.
Writes ``gains.toml`` (read by ``flatpilot fly``; format in :mod:`flatpilot.tuning.gains`),
``convergence.csv``, ``convergence.png``, ``comparison.png`` (held-out flights, default against
tuned gains) and ``checkpoint.json`` (rewritten every iteration) to ``DIR`` (default
``flatpilot-out/tune-<controller>``; with ``--resume``, the checkpoint's folder). ``DIR`` follows
:mod:`flatpilot.output` and is checked before any work. A progress bar shows the best
cost. Exit codes (:mod:`flatpilot.cli.common`): 0 done, 2 bad input (one line on stderr),
130 interrupted (the checkpoint is kept; the message says how to resume).

Examples
--------
>>> import argparse
>>> from flatpilot.cli.tune import add_tune_parser
>>> sub = argparse.ArgumentParser(prog="flatpilot").add_subparsers(dest="command")
>>> args = add_tune_parser(sub).parse_args(["--controller", "se3", "--particles", "8"])
>>> args.controller, args.particles, args.scenario
('se3', 8, 'mixed')
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flatpilot.cli.common import EXIT_INTERRUPTED, EXIT_OK, add_shared_options, guarded, positive_float, positive_int

__all__ = ["add_tune_parser", "run_tune"]

#: Problem options and their defaults (None on the parser, so that ``--resume`` can tell them apart).
_PROBLEM_DEFAULTS = {"controller": "pd", "particles": 32, "iterations": 50, "vehicle": "crazyflie",
                     "scenarios": 4, "flight_time": 10.0, "dt": 0.002, "gains": None, "seed": 0}


def add_tune_parser(subparsers, parents=()) -> argparse.ArgumentParser:
    """Add the ``tune`` subcommand to an ``argparse`` subparsers object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``parser.add_subparsers()``.
    parents : sequence of argparse.ArgumentParser
        Shared option parsers; the options of :func:`flatpilot.cli.common.add_shared_options` are
        added here only when no parent defines them.

    Returns
    -------
    argparse.ArgumentParser
        The ``tune`` parser; its ``func`` default is :func:`run_tune`.
    """
    p = subparsers.add_parser("tune", parents=list(parents), help="tune controller gains by particle swarm",
                              description="Tune controller gains by particle swarm over batched simulations.")
    p.add_argument("scenario", nargs="?", default="mixed",
                   help="tuning set (mixed, tracking, attitude) or a trajectory .json file (default: mixed)")
    p.add_argument("--controller", choices=("pd", "so3", "se3"), help="controller to tune (default: pd)")
    p.add_argument("--particles", type=positive_int, metavar="N", help="swarm size (default: 32)")
    p.add_argument("--iterations", type=positive_int, metavar="K", help="swarm iterations (default: 50)")
    p.add_argument("--executor", default="local", metavar="WHERE",
                   help="local (default), process, dask (a local cluster) or dask://HOST:PORT")
    p.add_argument("--workers", type=positive_int, metavar="N", help="processes of a process pool or local Dask cluster")
    p.add_argument("--resume", metavar="CHECKPOINT", help="continue the run saved in CHECKPOINT")
    p.add_argument("--vehicle", help="vehicle preset or parameter .toml (default: crazyflie)")
    p.add_argument("--scenarios", type=positive_int, metavar="N", help="random flights in the tuning set (default: 4)")
    p.add_argument("--flight-time", type=positive_float, metavar="S", help="duration of each flight, s (default: 10)")
    p.add_argument("--dt", type=positive_float, metavar="S", help="control and integration step, s (default: 0.002)")
    p.add_argument("--gains", metavar="NAMES", help="comma-separated gains to tune (default: all)")
    add_shared_options(p)
    p.set_defaults(func=run_tune)
    return p


def run_tune(args) -> int:
    """Run ``flatpilot tune`` from parsed arguments; returns the exit code (see the module docstring).

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_tune_parser`.
    """
    return guarded(_tune, args, "flatpilot tune")


def _tune(args):
    from flatpilot.output import claim_output_folder, record_outputs
    from flatpilot.tuning.executors import check_executor_spec

    check_executor_spec(args.executor)
    problem, checkpoint, done = _resumed(args) if args.resume else _fresh(args)
    default = Path(args.resume).parent if args.resume else Path("flatpilot-out") / f"tune-{problem.controller}"
    out = claim_output_folder(getattr(args, "out", None) or default, "--out")
    checkpoint = checkpoint or out / "checkpoint.json"
    if Path(checkpoint).parent == out:
        record_outputs(out, [checkpoint])
    try:
        result = _run_with_progress(args, problem, checkpoint, done)
    except KeyboardInterrupt:
        print(f"flatpilot tune: interrupted; continue with: flatpilot tune --resume {checkpoint}", file=sys.stderr)
        return EXIT_INTERRUPTED
    _report(args, result, out, checkpoint)
    return EXIT_OK


def _given(args):
    return {k: getattr(args, k, None) for k in _PROBLEM_DEFAULTS}


def _resumed(args):
    """Problem, checkpoint path and iterations done of ``--resume``; problem options are refused."""
    from flatpilot.errors import InvalidInput
    from flatpilot.tuning.tune import load_checkpoint

    extra = [k for k, v in _given(args).items() if v is not None]
    if extra or args.scenario != "mixed":
        what = f"--{extra[0].replace('_', '-')}" if extra else "SCENARIO"
        raise InvalidInput(f"--resume takes the problem from the checkpoint; drop {what}")
    problem, swarm, _ = load_checkpoint(args.resume)
    return problem, Path(args.resume), swarm.iteration


def _fresh(args):
    """A new problem from the options, every setting checked before any output."""
    from flatpilot.tuning.tune import TuningProblem

    s = {k: (v if v is not None else _PROBLEM_DEFAULTS[k]) for k, v in _given(args).items()}
    problem = TuningProblem(controller=s["controller"], vehicle=s["vehicle"], scenario=args.scenario,
                            scenario_count=s["scenarios"], flight_time=s["flight_time"], dt=s["dt"],
                            particles=s["particles"], iterations=s["iterations"], seed=s["seed"],
                            gains=None if s["gains"] is None else _names(s["gains"]))
    problem.space(), problem.evaluator()
    return problem, None, 0


def _names(text):
    return tuple(n.strip() for n in text.split(",") if n.strip())


def _run_with_progress(args, problem, checkpoint, done):
    from tqdm import tqdm

    from flatpilot.tuning.tune import resume, tune

    quiet = getattr(args, "quiet", False) or getattr(args, "json", False)
    with tqdm(total=problem.iterations, initial=done, desc=f"tune {problem.controller}", unit="it",
              disable=True if quiet else None) as bar:
        def progress(iteration, best):
            bar.set_postfix_str(f"best cost {best:.4g}")
            bar.update(iteration - bar.n)

        if args.resume:
            return resume(checkpoint, executor=args.executor, workers=args.workers, progress=progress)
        return tune(problem, executor=args.executor, workers=args.workers, checkpoint=checkpoint, progress=progress)


def _report(args, result, out, checkpoint):
    from flatpilot.output import record_outputs
    from flatpilot.viz.tuning import plot_comparison, plot_convergence

    record_outputs(out, ["gains.toml", "convergence.csv", "convergence.png", "comparison.png"])
    paths = result.write(out)
    paths["convergence_plot"] = out / "convergence.png"
    paths["comparison_plot"] = out / "comparison.png"
    record_outputs(out, [p for p in paths.values() if Path(p).parent == out])
    paths["checkpoint"] = Path(checkpoint)
    plot_convergence(result.history, result.median_costs, result.default_cost, paths["convergence_plot"])
    plot_comparison(result.validation, paths["comparison_plot"])
    v = result.validation
    if getattr(args, "json", False):
        print(json.dumps({"controller": result.problem.controller, "best_cost": result.best_cost,
                          "default_cost": result.default_cost, "held_out_default_rmse": v.default_rmse.tolist(),
                          "held_out_tuned_rmse": v.tuned_rmse.tolist(), "held_out_improvement": v.improvement,
                          "files": {k: str(p) for k, p in paths.items()}}))
    elif not getattr(args, "quiet", False):
        print(f"cost {result.best_cost:.4g} (default gains {result.default_cost:.4g}); held-out mean RMSE "
              f"{v.tuned_rmse.mean():.4g} m (default {v.default_rmse.mean():.4g} m, {-100 * v.improvement:+.0f} %)")
        print(f"gains: {paths['gains']}  plots: {paths['convergence_plot']}, {paths['comparison_plot']}")
