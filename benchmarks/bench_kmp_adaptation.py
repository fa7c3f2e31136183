"""Latency of adaptation mode in the SCT runtime (thesis §7.3.2; goal: one update < 10 ms at
N = 100, P = 9, inside the 30 Hz loop).

One update is one :meth:`sctlearn.sct.SkillInstance.step` in adaptation mode: the command
turned into a directrix velocity in the model's frame, split u∥/u⊥ on the original directrix,
the decorrelated null-space action of the ``smooth`` pattern (P = 9 actions, eq. 7.8) with
its centre modulation solved from the mean's response, and E_SCT moved to the adapted
directrix point at ŝ under the velocity limits. Also timed: leaving the mode (writing the new
``*.adapted-1.kmp.npz`` and rebuilding the state's cylinder).

Model: N = 100 reference points along a 0.35 m approach in the red mug's frame (std 2–4 mm,
the size of the bundled pick_cup model), kitchen world.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_kmp_adaptation.py [--steps 300]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from sctlearn import se3
from sctlearn.kmp import KMP
from sctlearn.kmp.io import KMPModel, save_model
from sctlearn.sct import ObjectDatabase, SkillInstance, WorldModel, load_skill
from sctlearn.sim.world import resolve_world


def make_model(folder: Path, n: int) -> Path:
    s = np.linspace(0.0, 1.0, n)
    mu = np.column_stack([-0.46 + 0.32 * s, -0.16 + 0.17 * s, 0.05 + 0.0 * s])
    std = 0.004 - 0.002 * s
    sigma = np.einsum("n,ij->nij", std**2, np.eye(3))
    path = folder / "approach.kmp.npz"
    save_model(path, KMPModel(KMP().fit_reference(s, mu, sigma), "red_mug$0", "red_mug"))
    return path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--pattern", default="smooth")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        make_model(folder, args.n)
        skill = {
            "schema_version": 1,
            "name": "bench_adapt",
            "entities": {"target": {"class": "red_mug"}},
            "start": "approach",
            "states": {
                "approach": {
                    "input_mapping": [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}],
                    "active_constraints": [
                        {"kmp": {"model": "approach.kmp.npz", "reference": "target"}}
                    ],
                    "adaptation": {"trigger": "api", "pattern": args.pattern},
                    "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
                }
            },
        }
        (folder / "s.yaml").write_text(yaml.safe_dump(skill), encoding="utf-8")
        odb = ObjectDatabase.load()
        wm = WorldModel.from_yaml(resolve_world("kitchen"), odb)
        mug = wm.pose("red_mug$0")
        H0 = mug @ se3.make_pose(np.eye(3), np.array([-0.30, -0.075, 0.05]))
        inst = SkillInstance(load_skill(folder / "s.yaml", odb), wm, {"target": "red_mug$0"}, H0)
        inst.start_adaptation()
        p = inst.adaptation.pattern.size
        cpu, wall = [], []
        for k in range(args.steps):
            u = [0.0, 0.0, 1.0 if k % 60 < 30 else -1.0]  # across the directrix, up and down
            c0, w0 = time.process_time(), time.perf_counter()
            inst.step(u, dt=1 / 30)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
        c0, w0 = time.process_time(), time.perf_counter()
        out = inst.stop_adaptation()
        c_stop, w_stop = time.process_time() - c0, time.perf_counter() - w0
        print(f"N={args.n}, P={p} ({args.pattern}), {args.steps} updates, wrote {Path(out).name}")
        med_w, med_c = 1e3 * statistics.median(wall), 1e3 * statistics.median(cpu)
        p95_w, p95_c = (1e3 * float(np.percentile(x, 95)) for x in (wall, cpu))
        print(
            f"- one update (SkillInstance.step in adaptation mode): median {med_w:.2f} ms wall, "
            f"{med_c:.2f} ms CPU; 95th percentile {p95_w:.2f} ms wall, {p95_c:.2f} ms CPU "
            "(goal < 10 ms)"
        )
        print(
            f"- leaving (write the new file + rebuild the cylinder): {1e3 * w_stop:.1f} ms wall, "
            f"{1e3 * c_stop:.1f} ms CPU"
        )
        print(f"# load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
