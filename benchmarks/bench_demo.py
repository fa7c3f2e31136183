"""Wall time, CPU time and peak memory of the main job (``sctlearn demo``), per stage.

Runs :func:`sctlearn.demo.run_demo` at the command's defaults (M = 20 restarts, 200 ranked
displacements, 10 trials) into a temporary folder and prints, per task and stage, the wall
time, then the totals: wall time, CPU time of this process and of its (joined) worker
processes, the peak resident memory of this process and of the largest worker, and the load
average before and after (other jobs on the machine make wall times pessimistic; CPU time is
much less affected).

Usage::

    python benchmarks/bench_demo.py                 # all four tasks, all cores
    python benchmarks/bench_demo.py open-drawer --trials 4 --jobs 2 --json out.json

Per stage it reports the wall time and the CPU time of the process that ran the stage
(``summary.json``'s ``stage_seconds`` / ``stage_cpu_seconds``: the stages of different tasks
overlap on the worker processes, so the wall times do not add up to the run's). A sampler
thread (psutil, every 0.5 s) records the CPU time of the whole process tree (this process and
its live worker processes) and the peak of the tree's summed resident memory, the figure the
< 2 GB goal is about; ``/usr/bin/time -v`` gives the largest single process.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tasks", nargs="*", default=["all"])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", type=Path, default=None, help="keep the report here")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args(argv)

    import psutil

    from sctlearn.demo import run_demo

    me = psutil.Process()
    cpu_of: dict[int, float] = {}  # pid -> last seen CPU s (a finished worker keeps its last)
    peak = [0]
    stop = threading.Event()

    def sample() -> None:
        rss = 0
        for p in [me, *me.children(recursive=True)]:
            try:
                t = p.cpu_times()
                cpu_of[p.pid] = t.user + t.system
                rss += p.memory_info().rss
            except psutil.Error:
                continue
        peak[0] = max(peak[0], rss)

    def sampler() -> None:
        while not stop.wait(0.5):
            sample()

    load0 = os.getloadavg()
    lines: list[dict] = []

    def progress(ev) -> None:
        if ev.seconds is not None:
            lines.append({"task": ev.task, "stage": ev.stage, "seconds": round(ev.seconds, 2)})
            print(f"{ev.task:<13} {ev.stage:<9} {ev.seconds:8.1f} s", flush=True)

    thread = threading.Thread(target=sampler, daemon=True)
    thread.start()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "sctlearn-demo"
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            summary = run_demo(
                args.tasks, out=out, trials=args.trials, jobs=args.jobs, progress=progress
            )
        wall = time.perf_counter() - t0
        sample()
    stop.set()
    me_ru = resource.getrusage(resource.RUSAGE_SELF)
    stages: dict[str, dict[str, float]] = {}
    for t in summary.tasks:
        for k, v in t.stage_seconds.items():
            row = stages.setdefault(k, {"wall_s": 0.0, "cpu_s": 0.0})
            row["wall_s"] = round(row["wall_s"] + v, 1)
            row["cpu_s"] = round(row["cpu_s"] + t.stage_cpu_seconds.get(k, 0.0), 1)
    fig = {
        "tasks": summary.settings["tasks"],
        "trials": args.trials,
        "jobs": args.jobs,
        "cpus": os.cpu_count(),
        "wall_s": round(wall, 1),
        "cpu_tree_s": round(sum(cpu_of.values()), 1),
        "cpu_self_s": round(me_ru.ru_utime + me_ru.ru_stime, 1),
        "peak_rss_tree_mb": round(peak[0] / 2**20, 1),
        "peak_rss_self_mb": round(me_ru.ru_maxrss / 1024, 1),
        "load_before": [round(x, 2) for x in load0],
        "load_after": [round(x, 2) for x in os.getloadavg()],
        "stage_totals": stages,
        "per_task": {
            t.task: {"wall_s": t.stage_seconds, "cpu_s": t.stage_cpu_seconds} for t in summary.tasks
        },
        "stages": lines,
        "success": {
            t.task: {k: v["success_rate"] for k, v in t.trials.items()} for t in summary.tasks
        },
        "segments": {t.task: t.segments for t in summary.tasks},
    }
    print(json.dumps({k: v for k, v in fig.items() if k != "stages"}, indent=1))
    if args.json is not None:
        args.json.write_text(json.dumps(fig, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
