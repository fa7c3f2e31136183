"""Segmentation speed: 10 demonstrations x 3000 samples (target: < 5 s on
2 cores with every signal on).

Run by hand from the repository root::

    .venv/bin/python benchmarks/bench_segment.py

Prints the wall time of ``segment_demonstrations`` (method ``auto``: DTW alignment,
curvature + orientation + contact + in-contact change point + event candidates, consensus)
on synthetic demos that exercise every signal (``--task mixed``, default: an approach, a pure
rotation, a press with in-contact changes and a retreat, 2 mm / 1° / 1 N noise; ``--task
drawer`` is the first segmentation study's case), per DTW backend, as the median of
``--repeat`` runs after one warm-up run, plus the first (cold) run of each backend: the
tslearn backend compiles its numba kernels in every new process.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "segment"))

from segment_generator import (  # noqa: E402
    drawer_task,
    make_demos,
    random_mixed_task,
    random_task,
    score,
)

from sctlearn.segment.pipeline import segment_demonstrations  # noqa: E402


def make(n_demos: int, n_samples: int, seed: int, task: str = "mixed") -> list:
    rng = np.random.default_rng(seed)
    if task == "mixed":
        spec = random_mixed_task(rng)
        sd = make_demos(spec, n_demos, rng, rot_noise=np.deg2rad(1) / np.sqrt(3), force_noise=1.0)
    else:
        sd = make_demos(drawer_task(), n_demos, rng)
    # resample every demo to n_samples samples (the synthetic demos are recorded at 100 Hz)
    out = []
    for d in sd.demos:
        r = d.resample((n_samples - 1) / d.duration)
        out.append(r.slice(0, min(n_samples, r.n)))
    return out


def accuracy(n_seeds: int, n_demos: int = 6, rate: float = 100.0) -> None:
    """Boundary hit / spurious rates (±3 % of the duration) over seeded synthetic cases:
    even seeds open-drawer tasks, odd seeds random 5-stroke tasks, ``n_demos`` each."""
    for method in ("curvature", "contact", "auto"):
        tot = np.zeros(4, dtype=int)
        four = 0
        for seed in range(n_seeds):
            rng = np.random.default_rng(5000 + seed)
            drawer = seed % 2 == 0
            if method == "contact" and drawer:
                continue  # the drawer's turns are not contact edges
            sd = make_demos(drawer_task() if drawer else random_task(rng), n_demos, rng, rate=rate)
            doc = segment_demonstrations(sd.demos, method=method)
            found = [np.array([b.times[i] for b in doc.boundaries]) for i in range(n_demos)]
            tot += score(found, sd.boundaries, [d.duration for d in sd.demos])
            four += drawer and doc.n_segments == 4
        n_true, n_hit, n_found, n_spur = tot
        print(
            f"{method:9s} true {n_true:4d}  found {n_found:4d}  hit {100 * n_hit / n_true:5.1f} %"
            f"  spurious {100 * n_spur / max(n_found, 1):4.1f} %"
            + ("" if method == "contact" else f"  drawer 4 segments {four}/{(n_seeds + 1) // 2}")
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--demos", type=int, default=10)
    ap.add_argument("--samples", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--backends", default="numpy,tslearn")
    ap.add_argument("--task", choices=("mixed", "drawer"), default="mixed")
    ap.add_argument(
        "--accuracy",
        type=int,
        default=0,
        metavar="SEEDS",
        help="instead, print accuracy figures over this many seeded cases",
    )
    ap.add_argument("--acc-demos", type=int, default=6, help="demos per accuracy case")
    ap.add_argument("--rate", type=float, default=100.0, help="sample rate of accuracy cases")
    args = ap.parse_args()
    if args.accuracy:
        accuracy(args.accuracy, args.acc_demos, args.rate)
        return
    demos = make(args.demos, args.samples, 1, args.task)
    print(f"{len(demos)} demos x {[d.n for d in demos][0]} samples, task {args.task}")
    for backend in args.backends.split(","):
        t0 = time.perf_counter()
        doc = segment_demonstrations(demos, method="auto", backend=backend)
        cold = time.perf_counter() - t0
        runs, cpu = [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            doc = segment_demonstrations(demos, method="auto", backend=backend)
            runs.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        med = statistics.median(runs)
        print(f"  CPU time per run (all threads): median {statistics.median(cpu):.2f} s")
        print(
            f"backend {backend:8s} cold {cold:6.2f} s   warm median {med:6.2f} s "
            f"(runs {', '.join(f'{r:.2f}' for r in runs)})   {doc.n_segments} segments "
            f"{[s.event for s in doc.segments]}   "
            f"target 5 s: {5.0 / med:.1f}x faster"
        )


if __name__ == "__main__":
    main()
