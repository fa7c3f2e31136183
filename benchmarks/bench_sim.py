"""Simulated EDAN benchmarks (run by hand; results go to docs/benchmarks.md).

1. Real-time factor (simulated s per wall s, and per CPU s of this process — the CPU
   figure is the one to compare on a shared machine) of the full chain (30 Hz SCT → 1 kHz
   interpolator → whole-body controller → world) for 60 s of open-drawer trials on one
   core, with the controller at 30 Hz (default) and at 1 kHz, with and without the
   simulated user / SCT runtime.
2. The thesis' Table 5.1-style comparison: pour and open_drawer with the spacemouse and EMG
   users, N seeded trials each, shared control (library skills) vs direct control.

Usage::

    .venv/bin/python benchmarks/bench_sim.py            # both parts, 30 trials per cell
    .venv/bin/python benchmarks/bench_sim.py --rtf      # only the real-time factor
    .venv/bin/python benchmarks/bench_sim.py --trials 10 --json /tmp/bench_sim.json
    .venv/bin/python benchmarks/bench_sim.py --no-rtf --sweep   # comparison + notice sweep
    .venv/bin/python benchmarks/bench_sim.py --battery --trials 30  # every library skill
    python benchmarks/bench_sim.py --battery --trials 8 --physics mujoco --users spacemouse

3. ``--sweep``: direct-control open_drawer with the user noticing a lateral strain at
   10 N, 20 N (default), 30 N or never (``DirectUser.notice_force``), the sensitivity of the
   drawer baseline to that one behavioural assumption.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from sctlearn import se3
from sctlearn.sim.engine import EdanSim
from sctlearn.sim.runner import run_trials
from sctlearn.sim.world import SimWorld


def rtf_session(controller_hz: float, seconds: float = 60.0, physics: str = "kinematic") -> dict:
    """Open-drawer trials back to back until ``seconds`` of simulated time."""
    sim_t, wall, cpu, k = 0.0, 0.0, 0.0, 0
    while sim_t < seconds:
        t0, c0 = time.perf_counter(), time.process_time()
        rep = run_trials(
            "open_drawer",
            "kitchen",
            "spacemouse",
            1,
            seed=k,
            controller_hz=controller_hz,
            physics=physics,
            max_time=40.0,
        )
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
        sim_t += rep.trials[0].time_s
        k += 1
    return {
        "physics": physics,
        "controller_hz": controller_hz,
        "sim_s": sim_t,
        "wall_s": wall,
        "rtf": sim_t / wall,
        "cpu_s": cpu,
        "rtf_cpu": sim_t / cpu,
        "trials": k,
    }


def rtf_chain(controller_hz: float, seconds: float = 60.0) -> dict:
    """The chain alone (no user, no SCT): E_SCT moves the hand on a slow figure-eight."""
    w = SimWorld.from_yaml("kitchen")
    sim = EdanSim(w, seed=0, controller_hz=controller_hz)
    H0 = sim.status.ee_frame
    n = int(seconds * 30)
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n):
        s = k / 30.0
        T = H0.copy()
        T[:3, 3] += [0.08 * np.sin(0.4 * s), 0.1 * np.sin(0.2 * s), 0.05 * np.sin(0.3 * s)]
        T[:3, :3] = se3.so3_exp([0.0, 0.0, 0.3 * np.sin(0.25 * s)]) @ H0[:3, :3]
        sim.step_shared(T)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {
        "controller_hz": controller_hz,
        "sim_s": n / 30.0,
        "wall_s": wall,
        "rtf": n / 30.0 / wall,
        "cpu_s": cpu,
        "rtf_cpu": n / 30.0 / cpu,
    }


def comparison(trials: int, seed: int = 100) -> list[dict]:
    rows = []
    for skill in ("pour", "open_drawer"):
        for user in ("spacemouse", "emg"):
            for control in ("shared", "direct"):
                t0 = time.perf_counter()
                rep = run_trials(skill, "kitchen", user, trials, seed=seed, control=control)
                ok = [t for t in rep.trials if t.success]
                rows.append(
                    {
                        "skill": skill,
                        "user": user,
                        "control": control,
                        "trials": trials,
                        "success_rate": rep.success_rate,
                        "median_time_s": rep.median_time_s,
                        "spill_trials": sum(t.spill_ml > 0 for t in rep.trials),
                        "median_spill_ml": float(np.median([t.spill_ml for t in rep.trials])),
                        "median_switches": float(np.median([t.mode_switches for t in rep.trials])),
                        "safety_stops": int(sum(t.safety_stops for t in rep.trials)),
                        "safety_mode_trials": int(
                            sum(bool(t.outcome.get("safety_mode")) for t in rep.trials)
                        ),
                        "median_max_force_n": float(np.median([t.max_force_n for t in rep.trials])),
                        "max_force_n": float(max(t.max_force_n for t in rep.trials)),
                        "median_time_all_s": float(np.median([t.time_s for t in rep.trials])),
                        "n_success": len(ok),
                        "wall_s": time.perf_counter() - t0,
                    }
                )
                print(json.dumps(rows[-1]), flush=True)
    return rows


LIBRARY_SKILLS = ("open_drawer", "open_cabinet", "pick", "pour", "release", "drink")


def backends(trials: int = 5, seed: int = 100) -> list[dict]:
    """The same open-drawer trials (same seeds: person, start, perception) on both backends."""
    rows = []
    for physics in ("kinematic", "mujoco"):
        for vary in (False, True):
            rep = run_trials(
                "open_drawer",
                "kitchen",
                "spacemouse",
                1 if not vary else trials,
                seed=seed,
                physics=physics,
                vary=vary,
                max_time=60.0,
            )
            for t in rep.trials:
                rows.append(
                    {
                        "physics": physics,
                        "nominal": not vary,
                        "trial": t.trial,
                        "success": t.success,
                        "time_s": t.time_s,
                        "drawer_opening_m": t.outcome.get("drawer_opening_m"),
                        "max_force_n": t.max_force_n,
                        "safety_stops": t.safety_stops,
                        "failure": t.outcome.get("failure"),
                    }
                )
                print(json.dumps(rows[-1]), flush=True)
    return rows


def battery(
    trials: int,
    seed: int = 100,
    max_time: float = 120.0,
    physics: str = "kinematic",
    users: tuple[str, ...] = ("spacemouse", "emg"),
) -> list[dict]:
    """Every library skill with the spacemouse and EMG users: success, median / IQR of the
    time of successful trials, failure reasons counted."""
    from collections import Counter

    rows = []
    for skill in LIBRARY_SKILLS:
        for user in users:
            t0, c0 = time.perf_counter(), time.process_time()
            rep = run_trials(
                skill, "kitchen", user, trials, seed=seed, max_time=max_time, physics=physics
            )
            ok = np.array([t.time_s for t in rep.trials if t.success])
            q1, med, q3 = np.percentile(ok, [25, 50, 75]) if ok.size else (None,) * 3
            rows.append(
                {
                    "skill": skill,
                    "user": user,
                    "trials": trials,
                    "success_rate": rep.success_rate,
                    "median_time_s": None if med is None else float(med),
                    "iqr_time_s": None if q1 is None else [float(q1), float(q3)],
                    "failures": dict(
                        Counter(t.outcome["failure"] for t in rep.trials if not t.success)
                    ),
                    "safety_stops": int(sum(t.safety_stops for t in rep.trials)),
                    "target_corrections": int(
                        sum(t.outcome.get("target_corrections", 0) for t in rep.trials)
                    ),
                    "physics": physics,
                    "verdicts": [bool(t.success) for t in rep.trials],
                    "cpu_s": time.process_time() - c0,
                    "wall_s": time.perf_counter() - t0,
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    return rows


def notice_sweep(trials: int, seed: int = 100) -> list[dict]:
    """Direct-control open_drawer vs the force at which the user notices a lateral strain."""
    rows = []
    for user in ("spacemouse", "emg"):
        for nf in (10.0, 20.0, 30.0, float("inf")):
            rep = run_trials(
                "open_drawer",
                "kitchen",
                user,
                trials,
                seed=seed,
                control="direct",
                notice_force=nf,
            )
            rows.append(
                {
                    "user": user,
                    "notice_force_n": nf if np.isfinite(nf) else "never",
                    "success_rate": rep.success_rate,
                    "median_time_s": rep.median_time_s,
                    "safety_mode_trials": int(
                        sum(bool(t.outcome.get("safety_mode")) for t in rep.trials)
                    ),
                    "median_max_force_n": float(np.median([t.max_force_n for t in rep.trials])),
                    "max_force_n": float(max(t.max_force_n for t in rep.trials)),
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--rtf", action="store_true", help="only the real-time factor")
    ap.add_argument("--no-rtf", action="store_true", help="skip the real-time factor")
    ap.add_argument("--sweep", action="store_true", help="also the direct notice-force sweep")
    ap.add_argument("--battery", action="store_true", help="only the library-skill battery")
    ap.add_argument("--mujoco", action="store_true", help="only: MuJoCo RTF + both backends")
    ap.add_argument("--physics", default="kinematic", help="backend of --battery")
    ap.add_argument("--users", default="spacemouse,emg", help="user models of --battery")
    ap.add_argument("--json", default=None, help="write all figures to this file")
    args = ap.parse_args()
    out: dict = {"rtf": []}
    if args.mujoco:
        out["rtf"].append(rtf_session(1000.0, physics="mujoco"))
        print(json.dumps(out["rtf"][-1]), flush=True)
        out["backends"] = backends(args.trials)
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(out, fh, indent=2)
        return
    if args.battery:
        out["battery"] = battery(
            args.trials, physics=args.physics, users=tuple(args.users.split(","))
        )
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(out, fh, indent=2)
        return
    for hz in () if args.no_rtf else (30.0, 1000.0):
        r = rtf_chain(hz)
        r["what"] = "chain only"
        out["rtf"].append(r)
        print(json.dumps(r), flush=True)
        r = rtf_session(hz)
        r["what"] = "open_drawer trials (user + SCT + chain)"
        out["rtf"].append(r)
        print(json.dumps(r), flush=True)
    if not args.rtf:
        out["comparison"] = comparison(args.trials)
    if args.sweep:
        out["notice_sweep"] = notice_sweep(args.trials)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
