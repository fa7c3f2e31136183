"""Speed of the transfer metrics (thesis §6.3.5).

Usage: ``python benchmarks/bench_transfer.py [--part all|im|es|rank] [--seed 0]``

* ``im``: L_IM+AC (eq. 6.5) of a 500-displacement segment (the bundled ``open_drawer_00``
  recording, first 501 poses, drawer-handle frame) against one state (``open_drawer.approach``:
  mapping, DoF fix, cone) — goal < 2 s.
* ``es``: the same evolution strategy (Algorithm 3) with one batched look-ahead per generation
  vs one ``SkillInstance.preview`` per candidate, on 100 displacements of that segment; same
  seed, so both do exactly the same evaluations — goal ≥ 10×.
* ``rank``: ``rank_segments`` of the 4 first segments of the bundled ``open_cabinet_00``
  recording against the whole bundled library (``library/skills``), with 1 and 2 local
  processes (loky) and through a 2-worker ``dask.distributed.LocalCluster``.

Prints wall and process CPU times; record ``uptime`` alongside (the machine is shared).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from sctlearn.io import load_demonstration
from sctlearn.sct import library_dir, load_skill
from sctlearn.transfer import ESConfig, SegmentData, SegmentFrame, bind_skill, score_state

REPO = Path(__file__).resolve().parents[1]


def _drawer_segment(n: int) -> SegmentData:
    d = load_demonstration(REPO / "demos" / "open_drawer" / "open_drawer_00.mcap")
    d = d.to_object_frame("drawer_handle$0")
    return SegmentData(0, [d.poses[:n]], [d.t[:n]])


def bench_im(seed: int, popsize: int) -> None:
    sk = load_skill("open_drawer")
    b = bind_skill(sk, SegmentFrame("drawer_handle$0"))
    seg = _drawer_segment(501)
    for state in ("approach", "pull_open"):
        t0, c0 = time.perf_counter(), time.process_time()
        s = score_state(sk, state, b, seg, seed, ESConfig(popsize=popsize), baseline=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(
            f"L_IM+AC {state}: {s.n_displacements} displacements, {s.evaluations} look-ahead "
            f"evaluations ({s.evaluations / s.n_displacements:.0f}/displacement): "
            f"{wall:.2f} s wall, {cpu:.2f} s CPU (goal < 2 s); L_AC {s.l_ac:.4f}, "
            f"L_IM+AC {s.l_im_ac:.4f}"
        )
        c0 = time.process_time()
        s = score_state(sk, state, b, seg, seed, ESConfig(popsize=popsize))
        print(
            f"  with the free-motion baseline ({8 * 240} negatives): "
            f"{time.process_time() - c0:.2f} s CPU; restriction {s.restriction:.2f}, "
            f"relative {s.relative:.3f}"
        )


def bench_es(seed: int) -> None:
    sk = load_skill("open_drawer")
    b = bind_skill(sk, SegmentFrame("drawer_handle$0"))
    seg = _drawer_segment(101)
    for popsize in (16, 32, 64):
        cfg = ESConfig(popsize=popsize)
        times = {}
        for batched in (True, False):
            t0 = time.process_time()
            s = score_state(sk, "approach", b, seg, seed, cfg, batched=batched, baseline=False)
            times[batched] = (time.process_time() - t0, s.l_im_ac, s.evaluations)
        (tb, lb, eb), (tl, ll, el) = times[True], times[False]
        assert eb == el and abs(lb - ll) < 1e-12
        print(
            f"ES popsize {popsize}: batched {tb:.2f} s CPU, per-candidate loop {tl:.2f} s CPU "
            f"({eb} evaluations each, same result): {tl / tb:.1f}x (goal >= 10x at the default)"
        )


def bench_rank(seed: int) -> None:
    import subprocess
    import tempfile

    from dask.distributed import LocalCluster

    from sctlearn.segment.document import read_segments
    from sctlearn.transfer.rank import load_library, rank_segments, segments_from_document

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cabinet_segs.json"
        cabinet = REPO / "demos" / "open_cabinet" / "open_cabinet_00.mcap"
        subprocess.run(
            ["sctlearn", "segment", str(cabinet), "--object", "cabinet_door$0", "--force-on",
             "8", "--out", str(out)],
            check=True, capture_output=True,
        )  # fmt: skip
        segs, frame = segments_from_document(read_segments(out))
    segs = segs[:4]
    skills, skipped = load_library(library_dir() / "skills")
    n_states = sum(len(s.states) for s in skills)
    print(f"rank: {len(segs)} segments x {n_states} states of {len(skills)} skills")
    ref = None
    for jobs in (1, 2):
        t0, c0 = time.perf_counter(), time.process_time()
        r = rank_segments(
            segs, frame, skills, skipped=skipped, jobs=jobs, seed=seed, max_displacements=200
        )
        cpu = f", {time.process_time() - c0:.1f} s CPU (in this process)" if jobs == 1 else ""
        print(f"  loky jobs={jobs}: {time.perf_counter() - t0:.1f} s wall{cpu}")
        ref = r if ref is None else ref
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        t0 = time.perf_counter()
        r = rank_segments(
            segs,
            frame,
            skills,
            skipped=skipped,
            backend="dask",
            scheduler=cluster.scheduler_address,
            seed=seed,
            max_displacements=200,
        )
        print(
            f"  dask LocalCluster 2 workers: {time.perf_counter() - t0:.1f} s wall "
            "(cluster start not counted)"
        )
    assert np.allclose(r.l_im_ac, ref.l_im_ac, rtol=0, atol=1e-12)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", default="all", choices=("all", "im", "es", "rank"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--popsize", type=int, default=ESConfig().popsize)
    a = ap.parse_args()
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f}"
    )
    if a.part in ("all", "im"):
        bench_im(a.seed, a.popsize)
    if a.part in ("all", "es"):
        bench_es(a.seed)
    if a.part in ("all", "rank"):
        bench_rank(a.seed)


if __name__ == "__main__":
    main()
