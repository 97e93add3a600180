"""What a first run of ``flatpilot fly`` waits for: numba compile time per kernel, stage times cold and warm.

Every measurement runs in a fresh Python process. The numba cache is pointed at an empty
temporary folder (``NUMBA_CACHE_DIR``), so the first ``fly`` compiles every kernel it reaches, as
on a fresh install; the second ``fly`` with the same folder loads them from the cache, as every
later run does. In the cold process numba's ``numba:compile`` events are recorded: each kernel's
compile time is its own (exclusive) time, without the kernels it called that were compiled
inside it. ``flatpilot --help`` is timed as a process.

Run: ``python benchmarks/bench_compile.py [scenario] [--fly-args ...]``; e.g.
``python benchmarks/bench_compile.py rubble --fly-args --animation``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict


def _child(scenario: str, out: str, fly_args: list[str]) -> None:
    """Fly ``scenario`` through the command line's ``fly`` and print stage and compile times as JSON."""
    t_start = time.perf_counter()
    from numba.core import event

    recorder = event.RecordingListener()
    event.register("numba:compile", recorder)
    import contextlib
    import io

    from flatpilot.cli import main

    t_import = time.perf_counter() - t_start
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(["fly", scenario, "--json", "--out", out, *fly_args])
    summary = json.loads(buffer.getvalue().strip().splitlines()[-1])
    print(json.dumps({"code": code, "import": t_import, "run": time.perf_counter() - t_start,
                      "timings": summary["timings"], "status": summary["status"],
                      "compiles": _exclusive_compile_times(recorder.buffer)}), flush=True)
    os._exit(0)  # as the flatpilot command ends (flatpilot.cli.console): without the interpreter's teardown


def _exclusive_compile_times(buffer) -> list:
    """``[(module.function, signature, seconds)]`` from recorded start/end events (nested compiles removed)."""
    from numba.core.event import EventStatus

    stack, rows = [], []
    for stamp, ev in buffer:
        if ev.status == EventStatus.START:
            stack.append([ev, stamp, 0.0])
            continue
        start_ev, t0, children = stack.pop()
        total = stamp - t0
        if stack:
            stack[-1][2] += total
        fn = start_ev.data["dispatcher"].py_func
        sig = ", ".join(str(a) for a in start_ev.data["args"])
        rows.append((f"{fn.__module__}.{fn.__qualname__}", sig, total - children))
    return rows


def _run(cache: str, scenario: str, fly_args: list[str]) -> tuple[dict, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    with tempfile.TemporaryDirectory() as out_root:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, __file__, "--child", scenario, "--out", os.path.join(out_root, "r"),
                               "--fly-args", *fly_args], env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"child failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    assert data["code"] == 0 and data["status"] == "SUCCESS", f"the flight did not succeed: {data['status']}"
    return data, wall


def _help_time() -> float:
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "flatpilot.cli", "--help"], capture_output=True, check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def _print_compiles(rows) -> None:
    per_fn = defaultdict(lambda: [0, 0.0])
    for name, _, seconds in rows:
        per_fn[name][0] += 1
        per_fn[name][1] += seconds
    per_module = defaultdict(float)
    for name, (_, seconds) in per_fn.items():
        per_module[name.rsplit(".", 1)[0] if "<locals>" not in name else name.split(".<locals>")[0].rsplit(".", 1)[0]] += seconds
    print(f"\ncompile time per module (cold, exclusive), total {sum(per_module.values()):.1f} s")
    print("| module | compile s |\n|---|---|")
    for mod, seconds in sorted(per_module.items(), key=lambda kv: -kv[1]):
        print(f"| {mod} | {seconds:.2f} |")
    print("\ncompile time per kernel (cold, exclusive; 'sigs' = specializations compiled)")
    print("| kernel | sigs | compile s |\n|---|---|---|")
    for name, (count, seconds) in sorted(per_fn.items(), key=lambda kv: -kv[1][1]):
        print(f"| {name} | {count} | {seconds:.2f} |")
    multi = {name for name, (count, _) in per_fn.items() if count > 1}
    for name, sig, seconds in rows:
        if name in multi:
            print(f"  {name}({sig}): {seconds:.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="rubble")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    parser.add_argument("--fly-args", nargs=argparse.REMAINDER, default=[], help="extra arguments for fly")
    args = parser.parse_args()
    if args.child:
        _child(args.scenario, args.out, args.fly_args)
        return
    print(f"load average at start: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as cache:
        cold, cold_wall = _run(cache, args.scenario, args.fly_args)
        print(f"cold: {cold_wall:.2f} s {cold['timings']}", flush=True)
        warm, warm_wall = _run(cache, args.scenario, args.fly_args)
        print(f"warm: {warm_wall:.2f} s {warm['timings']}", flush=True)
    help_wall = _help_time()
    print(f"load average at end: {os.getloadavg()}")
    stages = list(cold["timings"])
    print(f"\nflatpilot fly {args.scenario} {' '.join(args.fly_args)}".rstrip())
    print("| run | process wall s | import s | " + " | ".join(stages) + " |")
    print("|---|---|---|" + "---|" * len(stages))
    for label, data, wall in (("cold (empty numba cache)", cold, cold_wall), ("warm (cached)", warm, warm_wall)):
        print(f"| {label} | {wall:.2f} | {data['import']:.2f} | " + " | ".join(f"{data['timings'][s]:.2f}" for s in stages) + " |")
    print(f"| flatpilot --help | {help_wall:.3f} | | " + " | " * len(stages))
    print(f"cold/warm wall ratio: {cold_wall / warm_wall:.1f}x; warm run compiled {len(warm['compiles'])} kernels "
          f"(0 means the cache served all)")
    _print_compiles(cold["compiles"])


if __name__ == "__main__":
    main()
