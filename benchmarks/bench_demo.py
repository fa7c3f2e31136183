"""Wall time, CPU time and peak memory of the main job (``sctlearn demo``), per stage.

Runs :func:`sctlearn.demo.run_demo` at the command's defaults (M = 20 restarts, 200 ranked
displacements, 10 trials) into a temporary folder and prints, per task and stage, the wall
time, then the totals: wall time, CPU time of this process and of its (joined) worker
processes, the peak resident memory of this process and of the largest worker, and the load
average before and after (other jobs on the machine make wall times pessimistic; CPU time is
much less affected).

Usage::

    python benchmarks/bench_demo.py                 # all four tasks, 2 jobs
    python benchmarks/bench_demo.py open-drawer --trials 4 --jobs 2 --json out.json

For the peak memory of the whole process tree as the goal asks, run it under
``/usr/bin/time -v`` (its "Maximum resident set size" is the largest single process).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
import warnings
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tasks", nargs="*", default=["all"])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="keep the report here")
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args(argv)

    from sctlearn.demo import run_demo

    load0 = os.getloadavg()
    lines: list[dict] = []

    def progress(ev) -> None:
        if ev.seconds is not None:
            lines.append({"task": ev.task, "stage": ev.stage, "seconds": round(ev.seconds, 2)})
            print(f"{ev.task:<13} {ev.stage:<9} {ev.seconds:8.1f} s", flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "sctlearn-demo"
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            summary = run_demo(
                args.tasks, out=out, trials=args.trials, jobs=args.jobs, progress=progress
            )
        wall = time.perf_counter() - t0
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    per_stage: dict[str, float] = {}
    for ln in lines:
        per_stage[ln["stage"]] = per_stage.get(ln["stage"], 0.0) + ln["seconds"]
    fig = {
        "tasks": summary.settings["tasks"],
        "trials": args.trials,
        "jobs": args.jobs,
        "cpus": os.cpu_count(),
        "wall_s": round(wall, 1),
        "cpu_self_s": round(me.ru_utime + me.ru_stime, 1),
        "cpu_workers_s": round(kids.ru_utime + kids.ru_stime, 1),
        "peak_rss_self_mb": round(me.ru_maxrss / 1024, 1),
        "peak_rss_largest_worker_mb": round(kids.ru_maxrss / 1024, 1),
        "load_before": [round(x, 2) for x in load0],
        "load_after": [round(x, 2) for x in os.getloadavg()],
        "stage_totals_s": {k: round(v, 1) for k, v in per_stage.items()},
        "stages": lines,
        "success": {
            t.task: {k: v["success_rate"] for k, v in t.trials.items()} for t in summary.tasks
        },
    }
    print(json.dumps({k: v for k, v in fig.items() if k != "stages"}, indent=1))
    if args.json is not None:
        args.json.write_text(json.dumps(fig, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
