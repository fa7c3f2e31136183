"""Benchmark: reading a 60 s, 100 Hz recording (6000 PoseStamped + 6000 WrenchStamped) into a
Demonstration vs. bare decoding of the same messages with mcap-ros2-support.

Run: ``python benchmarks/bench_io.py [--repeat 7]``. Goal: overhead <= 20 %.
The file is written with sctlearn's own writer to a temporary directory.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from sctlearn import se3
from sctlearn.io import Ros2McapWriter, load_demonstration


def make_file(path: Path, seconds: float = 60.0, rate: float = 100.0) -> int:
    rng = np.random.default_rng(0)
    n = int(seconds * rate)
    t = 1.7e9 + np.arange(n) / rate
    R = se3.so3_exp(np.cumsum(rng.normal(scale=0.01, size=(n, 3)), axis=0))
    p = np.cumsum(rng.normal(scale=1e-3, size=(n, 3)), axis=0)
    with Ros2McapWriter(path) as w:
        w.write_pose("/ee_pose", t, se3.make_pose(R, p), "world")
        w.write_wrench("/ee_wrench", t, rng.normal(size=(n, 6)), "world")
    return n


def bare_decode(path: Path, log_time_order: bool = True) -> int:
    """Decode every message with mcap-ros2-support's DecoderFactory (no array building)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    count = 0
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, _channel, _message, _decoded in reader.iter_decoded_messages(
            topics=["/ee_pose", "/ee_wrench"], log_time_order=log_time_order
        ):
            count += 1
    return count


def bare_decode_file_order(path: Path) -> int:
    """As :func:`bare_decode` without the log-time merge (the order sctlearn reads in)."""
    return bare_decode(path, log_time_order=False)


def ours(path: Path) -> int:
    d = load_demonstration(path, pose_topic="/ee_pose", wrench_topic="/ee_wrench")
    return d.n


def best_of(fns, path: Path, repeat: int) -> tuple[list[float], list[float]]:
    """Best wall time and best CPU time (``time.process_time``) of each function; runs are
    interleaved so that load from other processes on a shared machine hits all alike."""
    wall: list[list[float]] = [[] for _ in fns]
    cpu: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            c0, t0 = time.process_time(), time.perf_counter()
            fn(path)
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    return [min(ts) for ts in wall], [min(ts) for ts in cpu]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench_60s_100hz.mcap"
        t0 = time.perf_counter()
        n = make_file(path)
        t_write = time.perf_counter() - t0
        assert bare_decode(path) == 2 * n and ours(path) == n  # warm-up + sanity
        (t_bare, t_bare_fo, t_ours), (c_bare, c_bare_fo, c_ours) = best_of(
            (bare_decode, bare_decode_file_order, ours), path, args.repeat
        )
        size = path.stat().st_size
    print(
        f"file: {n} PoseStamped + {n} WrenchStamped, {size / 1e6:.2f} MB (zstd), "
        f"written in {t_write:.3f} s"
    )
    print(f"best of {args.repeat} (wall / CPU):")
    for name, tw, tc in (
        ("bare decode (mcap-ros2-support)", t_bare, c_bare),
        ("bare decode, file order", t_bare_fo, c_bare_fo),
        ("load_demonstration", t_ours, c_ours),
    ):
        print(f"  {name:32s} {tw * 1e3:7.1f} ms / {tc * 1e3:7.1f} ms")
    for name, tw, tc in (("bare", t_bare, c_bare), ("bare file order", t_bare_fo, c_bare_fo)):
        print(f"ratio ours / {name}: wall {t_ours / tw:.3f}, CPU {c_ours / tc:.3f}")


if __name__ == "__main__":
    main()
