"""Latency of ``SkillInstance.step`` (thesis §4.5) for one input mapping + cone + DoF fix.

Usage: ``python benchmarks/bench_step.py [--steps 10000] [--seed 0] [--sim]``

Two variants: (a) the open_drawer 'approach' state with its transition replaced by a trigger
(one mapping, DoF fix, cone: the target case); (b) the real 'approach' state, which also
evaluates its distance predicate every step. Commands are random in [-1, 1]³ (seeded); the
interpolator frame E_FRAME is set to E_SCT. Prints median, p95, p99 and max wall time in
milliseconds, the ratio to the 30 Hz budget (33.3 ms), and the thread CPU time
(``time.thread_time``), which excludes time the process spent descheduled on a loaded machine.

``--sim`` also times one period of the simulated EDAN (:meth:`EdanSim.step_shared`, 30 Hz
controller, the kitchen world) on a slow figure-eight of E_SCT (as ``bench_sim.py``'s chain
run), and its two largest parts by themselves on the same targets: the 1 kHz frame interpolator
(:meth:`FrameInterpolator.period`, 33/34 samples) and one whole-body controller step
(:meth:`WholeBodyController.track`). Median thread CPU per call.
"""

from __future__ import annotations

import argparse
import copy
import platform
import time

import numpy as np

from sctlearn import se3
from sctlearn.sct import ObjectDatabase, RobotStatus, SkillInstance, WorldModel, load_skill

WORLD = {
    "objects": [
        {
            "id": "drawer_handle$0",
            "class": "kitchen_drawer",
            "xyz": [0.7, -0.3, 0.55],
            "yaw": 3.14159265,
        }
    ]
}


def run(skill, world, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    H0 = se3.make_pose(se3.matrices_from_euler_xyz(rng.uniform(-1, 1, 3)), [0.35, -0.3, 0.7])
    inst = SkillInstance(skill, world, {"target": "drawer_handle$0"}, H0)
    us = rng.uniform(-1, 1, (n, 3))
    times = np.empty(n)
    cpu = np.empty(n)
    for _ in range(200):  # warm-up (caches, constraint pull-in)
        inst.step(rng.uniform(-1, 1, 3), status=RobotStatus(ee_frame=inst.H))
    for i in range(n):
        status = RobotStatus(ee_frame=inst.H)
        c0 = time.thread_time()
        t0 = time.perf_counter()
        inst.step(us[i], status=status)
        times[i] = time.perf_counter() - t0
        cpu[i] = time.thread_time() - c0
        if inst.state != "approach":  # keep measuring the same state
            inst = SkillInstance(skill, world, {"target": "drawer_handle$0"}, H0)
    return times * 1e3, cpu * 1e3


def run_sim(n: int) -> dict[str, float]:
    """Median thread CPU (ms) of ``step_shared``, ``period`` and ``track`` over ``n`` periods."""
    from sctlearn.sim.engine import EdanSim
    from sctlearn.sim.interpolator import FrameInterpolator
    from sctlearn.sim.world import SimWorld

    sim = EdanSim(SimWorld.from_yaml("kitchen"), seed=0)
    H0 = sim.status.ee_frame.copy()
    # the figure-eight of bench_sim.py's chain run, as arrays
    t = np.arange(n)[:, None] / 30.0
    offsets = np.sin(t * [0.4, 0.2, 0.3]) * [0.08, 0.1, 0.05]
    yaws = se3.so3_exp(np.sin(0.25 * t) * [0.0, 0.0, 0.3]) @ H0[:3, :3]
    targets = list(se3.make_pose(yaws, H0[:3, 3] + offsets))
    out = {}
    step = np.empty(n)
    frames = []
    for i, T in enumerate(targets):
        c0 = time.thread_time()
        _, _, frame = sim.step_shared(T)
        step[i] = time.thread_time() - c0
        frames.append(frame[-1])
    out["EdanSim.step_shared"] = float(np.median(step)) * 1e3
    fi = FrameInterpolator(H0)
    per = np.empty(n)
    for i, T in enumerate(targets):
        c0 = time.thread_time()
        fi.period(T)
        per[i] = time.thread_time() - c0
    out["FrameInterpolator.period"] = float(np.median(per)) * 1e3
    sim.reset(0)
    trk = np.empty(n)
    for i, F in enumerate(frames):
        c0 = time.thread_time()
        sim.ctrl.track(F, 1.0 / 30.0)
        trk[i] = time.thread_time() - c0
    out["WholeBodyController.track"] = float(np.median(trk)) * 1e3
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sim", action="store_true", help="also time the simulator's period")
    args = ap.parse_args()
    odb = ObjectDatabase.load()
    world = WorldModel.from_dict(WORLD, odb)
    full = load_skill("open_drawer", odb)
    raw = {
        "schema_version": 1,
        "name": "approach_only",
        "entities": {"target": {"class": "_drawer_handle"}},
        "parameters": dict(full.parameters),
        "states": {
            "approach": {
                "input_mapping": [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}],
                "active_constraints": [
                    copy.deepcopy(c.raw) for c in full.states["approach"].active_constraints
                ],
                "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
            }
        },
    }
    only = load_skill(raw, odb)
    print(f"python {platform.python_version()}, numpy {np.__version__}, {args.steps} steps")
    for label, sk in (
        ("mapping + DoF fix + cone", only),
        ("open_drawer approach (+ predicate)", full),
    ):
        ms, cpu = run(sk, world, args.steps, args.seed)
        med, p95, p99 = np.percentile(ms, [50, 95, 99])
        print(
            f"{label:38s} wall: median {med:.4f} ms  p95 {p95:.4f}  p99 {p99:.4f}  "
            f"max {ms.max():.3f} ms  (> 1 ms: {np.mean(ms > 1) * 100:.2f} %)  "
            f"budget ratio {33.333 / med:.0f}x (median), {33.333 / p99:.0f}x (p99)"
        )
        cmed, cp99 = np.percentile(cpu, [50, 99])
        print(f"{'':38s} thread CPU time: median {cmed:.4f} ms  p99 {cp99:.4f} ms")
    if args.sim:
        for label, ms in run_sim(min(args.steps, 3000)).items():
            print(f"{label:38s} thread CPU time: median {ms:.4f} ms")


if __name__ == "__main__":
    main()
