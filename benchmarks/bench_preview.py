"""Batched look-ahead: ``SkillInstance.preview_batch`` against K calls of ``preview``.

Usage: ``python benchmarks/bench_preview.py [--K 64] [--repeats 200] [--seed 0]``

For each library state listed in ``CASES`` (bound in the bundled kitchen world, starting at the
object's pre-grasp frame) it scores K random commands from one pose, the way one generation of
the command search of Algorithm 3 is scored, (a) with a Python loop over ``preview`` and (b) with
one ``preview_batch`` call, and prints the median thread CPU time (``time.thread_time``, which
excludes time descheduled on a loaded machine) per generation and the ratio (a)/(b). It also
checks that both give the same poses (max abs difference).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from sctlearn.sct import SkillInstance, WorldModel, library_dir, load_skill

#: (skill, state, bindings) — DoF fixes, explicit models (line, cone, circle, sphere with
#: inside projection), feature frames on a grasped tip, the pour mapping and tilt_towards.
CASES = [
    ("open_drawer", "approach", {"target": "drawer_handle$0"}),
    ("open_drawer", "push_forward", {"target": "drawer_handle$0"}),
    ("open_drawer", "pull_open", {"target": "drawer_handle$0"}),
    ("open_cabinet", "pull_open", {"target": "cabinet_door$0"}),
    ("pour", "translational", {"grasped": "thermos$0", "target": "red_mug$0"}),
    ("pour", "tilt_towards_target", {"grasped": "thermos$0", "target": "red_mug$0"}),
    ("pour", "pour", {"grasped": "thermos$0", "target": "red_mug$0"}),
    ("drink", "sip", {"grasped": "red_mug$0", "mouth": "mouth$0"}),
]


def _median_cpu(fn, repeats: int) -> float:
    ts = np.empty(repeats)
    for i in range(repeats):
        c0 = time.thread_time()
        fn()
        ts[i] = time.thread_time() - c0
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--K", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    world = WorldModel.from_yaml(library_dir() / "worlds" / "kitchen.yaml")
    rng = np.random.default_rng(args.seed)
    print(f"# {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print(f"# K = {args.K}, {args.repeats} generations, median thread CPU time per generation")
    print(f"{'skill.state':34s} {'loop ms':>9s} {'batch ms':>9s} {'ratio':>7s} {'max |d|':>9s}")
    for name, state, bindings in CASES:
        ent = next(iter(bindings.values()))
        H0 = world.pose(ent) @ world.get(ent).cls.frames["pre_grasp_frame"]
        inst = SkillInstance(load_skill(name), world, bindings, H0)
        u = rng.uniform(-1, 1, (args.K, 3))

        def loop(inst=inst, u=u, state=state) -> np.ndarray:
            return np.stack([inst.preview(c, state=state) for c in u])

        def batch(inst=inst, u=u, state=state) -> np.ndarray:
            return inst.preview_batch(u, state=state)

        diff = float(np.abs(loop() - batch()).max())
        t_loop = _median_cpu(loop, max(1, args.repeats // 4))
        t_batch = _median_cpu(batch, args.repeats)
        print(
            f"{name + '.' + state:34s} {t_loop * 1e3:9.3f} {t_batch * 1e3:9.3f} "
            f"{t_loop / t_batch:7.1f} {diff:9.1e}"
        )


if __name__ == "__main__":
    main()
