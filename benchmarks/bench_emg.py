"""Success rates of skills per simulated user (the EMG user model, docs/sim.md "The EMG person").

Runs ``sctlearn.sim.run_trials`` for every (skill, user) cell — library skill names or skill
files (learned skills) — and prints the success rate, the median time of the successful trials
and the failure reasons, plus the CPU time. Cells run in parallel worker processes.

Example (the figures of docs/benchmarks.md "The EMG person: trained and novice profiles")::

    nice -n 10 python benchmarks/bench_emg.py --trials 20 \\
        --skills open_drawer open_cabinet pick pour --users spacemouse emg emg_novice
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def cell(skill: str, user: str, trials: int, seed: int, max_time: float) -> dict:
    """One (skill, user) cell: success rate, median time, failures, CPU time."""
    from sctlearn.sim import run_trials

    t0 = time.process_time()
    rep = run_trials(skill, "kitchen", user, trials=trials, seed=seed, max_time=max_time)
    fails = Counter(t.outcome.get("failure") for t in rep.trials if not t.success)
    return {
        "skill": Path(skill).stem if skill.endswith(".yaml") else skill,
        "user": user,
        "n": trials,
        "success": sum(t.success for t in rep.trials),
        "success_rate": rep.success_rate,
        "median_time_s": rep.median_time_s,
        "failures": dict(fails),
        "verdicts": "".join("1" if t.success else "0" for t in rep.trials),
        "cpu_s": round(time.process_time() - t0, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skills", nargs="+", default=["open_drawer", "open_cabinet", "pick", "pour"])
    ap.add_argument("--users", nargs="+", default=["spacemouse", "emg", "emg_novice"])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-time", type=float, default=120.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path, help="write the cells as JSON")
    a = ap.parse_args()
    jobs = [(s, u) for s in a.skills for u in a.users]
    with ProcessPoolExecutor(a.jobs) as ex:
        futs = [ex.submit(cell, s, u, a.trials, a.seed, a.max_time) for s, u in jobs]
        rows = [f.result() for f in futs]
    print(f"{'skill':28s} {'user':11s} {'success':>9s} {'median s':>9s} {'cpu s':>6s}  failures")
    for r in rows:
        med = "-" if r["median_time_s"] is None else f"{r['median_time_s']:.1f}"
        fails = ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items(), key=str))
        print(
            f"{r['skill']:28s} {r['user']:11s} {r['success']:>3d}/{r['n']:<3d} "
            f"{100 * r['success_rate']:3.0f}% {med:>6s} {r['cpu_s']:6.1f}  {fails}"
        )
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
