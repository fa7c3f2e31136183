"""Benchmark: vectorised ``se3.dist`` (eq. 6.1) vs. a per-pose Python loop.

Goal: the vectorised version is at least 50x faster on 10^6 pose pairs.

Run: python benchmarks/bench_dist.py [--n 1000000] [--loop-n 20000]
The loop is timed on ``--loop-n`` pairs and scaled to ``--n`` (a full 10^6-pair Python loop
takes minutes and measures nothing more).
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import numpy as np

from sctlearn import se3


def dist_loop(HA: np.ndarray, HB: np.ndarray, alpha: float = se3.ALPHA) -> np.ndarray:
    """Reference: one pose pair at a time, plain Python + NumPy on 4x4 matrices."""
    out = np.empty(HA.shape[0])
    for i in range(HA.shape[0]):
        A, B = HA[i], HB[i]
        dp = math.dist(A[:3, 3], B[:3, 3])
        R = A[:3, :3] @ B[:3, :3].T
        c = max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))
        out[i] = dp + alpha * math.acos(c)
    return out


def dist_loop_api(HA: np.ndarray, HB: np.ndarray) -> np.ndarray:
    """Baseline 2: the library's own one-pose call, once per pair."""
    return np.array([se3.dist(a, b) for a, b in zip(HA, HB, strict=True)])


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    return se3.make_pose(se3.so3_exp(rng.normal(size=(n, 3))), rng.normal(size=(n, 3)))


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--loop-n", type=int, default=20_000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    HA, HB = random_poses(rng, args.n), random_poses(rng, args.n)

    t_vec = best_of(lambda: se3.dist(HA, HB), repeat=3)
    m = args.loop_n
    t_loop_part = best_of(lambda: dist_loop(HA[:m], HB[:m]), repeat=1)
    t_loop = t_loop_part * args.n / m
    t_api_part = best_of(lambda: dist_loop_api(HA[:m], HB[:m]), repeat=1)
    t_api = t_api_part * args.n / m
    # the two agree (acos loses precision near 0 and π; compare away from those)
    ref = dist_loop(HA[:1000], HB[:1000])
    err = np.max(np.abs(ref - se3.dist(HA[:1000], HB[:1000])))

    print(
        f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}"
    )
    print(f"n = {args.n} pose pairs")
    print(f"vectorised se3.dist: {t_vec:.3f} s  ({t_vec / args.n * 1e9:.0f} ns/pair)")
    print(f"hand-written scalar loop (math.acos; timed on {m}, scaled): {t_loop:.1f} s")
    print(f"  speed-up: {t_loop / t_vec:.0f}x")
    print(f"loop calling se3.dist per pair (timed on {m}, scaled): {t_api:.1f} s")
    print(f"  speed-up: {t_api / t_vec:.0f}x (goal >= 50x)")
    print(f"max |loop - vectorised| on 1000 pairs: {err:.2e}")


if __name__ == "__main__":
    main()
