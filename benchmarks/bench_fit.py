"""Benchmarks of constraint fitting. Run by hand:

    python benchmarks/bench_fit.py speed [BASELINE [JOBS]]  # 9 models, M=20, 4 seg x 400 poses
    python benchmarks/bench_fit.py vector             # vectorised cost vs per-pose loop
    python benchmarks/bench_fit.py study [K] [M]      # 9K + 3(K+2) cases (K=8: 102), M=20
    python benchmarks/bench_fit.py ransac             # Plane / Line / Cylinder vs pyransac3d
    python benchmarks/bench_fit.py same BASELINE [K]  # the study: BASELINE's fits, today's rule

``speed BASELINE`` also runs the same fit with an older sctlearn (a folder holding its
``sctlearn/`` package, e.g. ``git archive fbcb714 sctlearn | tar -x -C /tmp/base``) in a
subprocess, and compares suggestions and costs side by side. ``same BASELINE`` fits the
accuracy study's segments (K per class, default 8) with BASELINE's defaults in a subprocess,
scores BASELINE's fitted models with today's suggestion rule and compares them with today's
fits: whether the faster fitting changed any suggestion, and by how much the costs differ.
Results go into docs/benchmarks.md by hand.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from sctlearn import se3
from sctlearn.fit.fitting import model_cost, population_cost
from sctlearn.fit.pipeline import SegmentInput, fit_segments
from sctlearn.fit.specs import FitData, get_spec
from sctlearn.fit.synthetic import GENERATED, make_segment, parameter_errors


def drawer_segments(seed: int = 0) -> list[SegmentInput]:
    """An open-drawer-like task: approach (cone), push forward (prismatic), push down (short
    line), pull (prismatic); 5 demonstrations of 80 poses per segment."""
    kinds = ["Cone", "Prismatic", "Line", "Prismatic"]
    return [
        SegmentInput(k, make_segment(kind, n_demos=5, random_state=seed + k).poses)
        for k, kind in enumerate(kinds)
    ]


def speed(jobs: int = 2, restarts: int = 20, quiet: bool = False) -> dict:
    segs = drawer_segments()
    t0 = time.perf_counter()
    c0 = time.process_time()
    rep = fit_segments(segs, restarts=restarts, jobs=jobs, seed=0)
    wall = time.perf_counter() - t0
    per_seg = [s["fit_seconds"] for s in rep.segments]
    out = {
        "wall_s": round(wall, 2),
        "cpu_s_main_process": round(time.process_time() - c0, 2),
        "cpu_s_per_segment": per_seg,
        "n_poses": [s["n_poses"] for s in rep.segments],
        "suggested": [s["suggested"] for s in rep.segments],
        "costs": [
            {r["model"]: r["cost"] for r in s["surfaces"] + s["volumes"]} for s in rep.segments
        ],
        "jobs": jobs,
        "restarts": restarts,
    }
    if not quiet:
        print(json.dumps(out, indent=1))
    return out


def speed_side_by_side(baseline: str, jobs: int = 2, restarts: int = 20) -> dict:
    """This checkout and ``baseline`` (a folder with an older ``sctlearn/``) on the same
    four segments, one after the other in this run."""
    import os
    import subprocess
    from pathlib import Path

    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); sys.path.insert(1, sys.argv[2]);"
        "import bench_fit; print(json.dumps(bench_fit.speed(int(sys.argv[3]), int(sys.argv[4]),"
        " quiet=True)))"
    )
    here = str(Path(__file__).resolve().parent)
    env = {**os.environ, "PYTHONPATH": baseline}
    res = subprocess.run(
        [sys.executable, "-c", code, baseline, here, str(jobs), str(restarts)],
        capture_output=True,
        text=True,
        check=True,
        env=env,
        cwd=baseline,
    )
    base = json.loads(res.stdout.strip().splitlines()[-1])
    new = speed(jobs, restarts, quiet=True)
    rel = [
        abs(new["costs"][k][m] - base["costs"][k][m]) / max(abs(base["costs"][k][m]), 1e-12)
        for k in range(len(new["costs"]))
        for m in new["costs"][k]
    ]
    out = {
        "baseline_wall_s": base["wall_s"],
        "new_wall_s": new["wall_s"],
        "speed_up": round(base["wall_s"] / new["wall_s"], 2),
        # with jobs=1 the main process does all the work: CPU seconds, the figure that does
        # not depend on the machine's load
        "baseline_cpu_s": base["cpu_s_main_process"],
        "new_cpu_s": new["cpu_s_main_process"],
        "cpu_speed_up": round(base["cpu_s_main_process"] / new["cpu_s_main_process"], 2),
        "baseline_suggested": base["suggested"],
        "new_suggested": new["suggested"],
        "cost_rel_diff_max": round(max(rel), 4),
        "cost_rel_diff_surfaces_max": round(
            max(
                abs(new["costs"][k][m] - base["costs"][k][m]) / base["costs"][k][m]
                for k in range(len(new["costs"]))
                for m in ("Plane", "Planar", "Line", "Prismatic", "ArcCircle", "AxialRotation")
            ),
            4,
        ),
        "new_minus_baseline_costs": [
            {m: round(new["costs"][k][m] - base["costs"][k][m], 6) for m in new["costs"][k]}
            for k in range(len(new["costs"]))
        ],
    }
    print(json.dumps(out, indent=1))
    return out


def ransac(n_cases: int = 10, restarts: int = 20) -> dict:
    """Single noisy shapes (make_segment, 400 poses): our fit_model (M restarts) vs
    pyransac3d (RANSAC, 1000 iterations, inlier threshold 3σ = 6 mm)."""
    import pyransac3d as pyrsc

    from sctlearn.fit.fitting import fit_model

    rows: dict[str, dict[str, list[float]]] = {}
    for name, cls in (("Plane", pyrsc.Plane), ("Line", pyrsc.Line), ("Cylinder", pyrsc.Cylinder)):
        acc: dict[str, list[float]] = {
            k: []
            for k in (
                "ours_s",
                "ransac_s",
                "ours_cpu_s",
                "ransac_cpu_s",
                "ours_axis_deg",
                "ransac_axis_deg",
                "ours_offset_mm",
                "ransac_offset_mm",
                "ours_radius_mm",
                "ransac_radius_mm",
            )
        }
        for i in range(n_cases):
            seg = make_segment(name, n_demos=5, n_per_demo=80, random_state=500 + i)
            H = seg.poses
            P = H[:, :3, 3]
            t0, c0 = time.perf_counter(), time.process_time()
            fit = fit_model(name, H, restarts=restarts, random_state=0)
            acc["ours_s"].append(time.perf_counter() - t0)
            acc["ours_cpu_s"].append(time.process_time() - c0)
            e = parameter_errors(seg.truth, fit.model)
            acc["ours_axis_deg"].append(e["axis_deg"])
            acc["ours_offset_mm"].append(1000 * e["position_m"])
            if "radius_m" in e:
                acc["ours_radius_mm"].append(1000 * e["radius_m"])
            est = cls()
            t0, c0 = time.perf_counter(), time.process_time()
            res = est.fit(P, thresh=0.006, maxIteration=1000)
            acc["ransac_s"].append(time.perf_counter() - t0)
            acc["ransac_cpu_s"].append(time.process_time() - c0)
            t = seg.truth.get_params()
            if name == "Plane":
                a, b, c, d = res[0]
                nrm = np.array([a, b, c]) / np.linalg.norm([a, b, c])
                ang = np.degrees(np.arccos(min(1.0, abs(nrm @ t["normal"]))))
                off = abs(nrm @ t["point"] + d / np.linalg.norm([a, b, c]))
            else:
                if name == "Line":
                    axis, pt = np.asarray(res[0]), np.asarray(res[1])
                else:
                    pt, axis, rad = np.asarray(res[0]), np.asarray(res[1]), float(res[2])
                    acc["ransac_radius_mm"].append(1000 * abs(rad - t["radius"]))
                axis = axis / np.linalg.norm(axis)
                ang = np.degrees(np.arccos(min(1.0, abs(axis @ t["direction"]))))
                v = np.asarray(t["point"]) - pt
                off = np.linalg.norm(v - (v @ axis) * axis)
            acc["ransac_axis_deg"].append(float(ang))
            acc["ransac_offset_mm"].append(1000 * float(off))
        rows[name] = {k: round(float(np.median(v)), 3) for k, v in acc.items() if v}
        rows[name]["time_ratio_ours_over_ransac"] = round(
            float(np.median(acc["ours_s"]) / np.median(acc["ransac_s"])), 2
        )
        rows[name]["cpu_ratio_ours_over_ransac"] = round(
            float(np.median(acc["ours_cpu_s"]) / np.median(acc["ransac_cpu_s"])), 2
        )
    print(json.dumps(rows, indent=1))
    return rows


def vector() -> dict:
    seg = make_segment("AxialRotation", random_state=0)
    data = FitData.from_poses(seg.poses)
    rng = np.random.default_rng(0)
    out = {}
    for name in ("Prismatic", "AxialRotation", "Cone"):
        spec = get_spec(name)
        x0, stds = spec.start(data, rng, 0)
        X = x0 + 0.05 * rng.standard_normal((10, len(x0))) * stds
        t0 = time.perf_counter()
        for _ in range(20):
            population_cost(spec, X, data)
        t_vec = (time.perf_counter() - t0) / 20
        # reference: one model and one pose at a time
        from sctlearn.fit.fitting import build_model

        models = [build_model(name, spec.finalize(spec.kwargs(x, data), data)) for x in X]
        H = seg.poses
        t0 = time.perf_counter()
        ref = [np.mean([float(se3.dist(h, m.project(h))) for h in H]) for m in models]
        t_loop = time.perf_counter() - t0
        np.testing.assert_allclose([model_cost(m, H, beta=0.0) for m in models], ref, rtol=1e-9)
        out[name] = {
            "population": len(X),
            "poses": len(H),
            "vectorised_ms": round(1000 * t_vec, 2),
            "loop_ms": round(1000 * t_loop, 1),
            "ratio": round(t_loop / t_vec, 1),
        }
    print(json.dumps(out, indent=1))
    return out


def study(per_class: int = 8, restarts: int = 20, jobs: int = 2) -> dict:
    """The accuracy study at the DEFAULT settings (``inside`` volumes, BIC suggestion):
    ``per_class`` make_segment cases per class plus ``per_class + 2`` make_approach cases
    per solid (8 → 102 cases, as tests/fit/test_fit_accuracy.py's slow test)."""
    from sctlearn.constraints import FIT_VOLUMES
    from sctlearn.fit.synthetic import make_case, out_of_limits  # (not in old baselines)

    plan = [(m, "segment", 1000 + i) for m in GENERATED for i in range(per_class)]
    plan += [(m, "approach", 2000 + i) for m in FIT_VOLUMES for i in range(per_class + 2)]
    segs, truths = [], []
    for j, (m, g, sd) in enumerate(plan):
        seg = make_case(m, g, sd)
        segs.append(SegmentInput(j, seg.poses))
        truths.append(seg.truth)
    t0 = time.perf_counter()
    rep = fit_segments(segs, restarts=restarts, seed=7, jobs=jobs)
    hits: dict[str, list[bool]] = {}
    ok: dict[str, list[bool]] = {}
    worst: dict[str, dict[str, float]] = {}
    for (m, _g, _sd), truth, s in zip(plan, truths, rep.segments, strict=True):
        hits.setdefault(m, []).append(s["suggested"][truth.kind] == m)
        e = parameter_errors(truth, rep.fits[(s["index"], m)].model)
        ok.setdefault(m, []).append(not out_of_limits(m, e))
        w = worst.setdefault(m, {})  # (the right side of an assignment runs first)
        for k, v in e.items():
            w[k] = max(w.get(k, 0.0), v)
    n_ok = sum(sum(v) for v in hits.values())
    out = {
        "cases": len(plan),
        "restarts": restarts,
        "suggested_rate": round(n_ok / len(plan), 3),
        "per_model_suggested": {m: f"{sum(v)}/{len(v)}" for m, v in hits.items()},
        "per_model_within_limits": {m: f"{sum(v)}/{len(v)}" for m, v in ok.items()},
        "worst_errors": {
            m: {k: round(v * 1000, 2) if k.endswith("_m") else round(v, 3) for k, v in d.items()}
            for m, d in worst.items()
        },
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(out, indent=1))
    return out


_SAME_CODE = """
import json, sys
import numpy as np
from sctlearn.fit.pipeline import SegmentInput, fit_segments
z = np.load(sys.argv[1])
segs = [SegmentInput(i, z[f"p{i}"]) for i in range(int(z["n"]))]
rep = fit_segments(segs, restarts=int(z["restarts"]), seed=7, jobs=int(z["jobs"]))
out = [{r["model"]: [r["cost"], r["params"]] for r in s["surfaces"] + s["volumes"]}
       for s in rep.segments]
print(json.dumps(out))
"""


def same_results(baseline: str, per_class: int = 8, restarts: int = 20, jobs: int = 2) -> dict:
    """The accuracy study's segments fitted by ``baseline`` (its defaults, in a subprocess) and
    by this checkout; both sets of fitted models are scored with *this* checkout's
    suggestion rule, so the comparison isolates what the fitting (search, subsample,
    polish) changed: the suggestions per class, and the relative cost differences."""
    import os
    import subprocess
    import tempfile
    from pathlib import Path

    from sctlearn.constraints import FIT_VOLUMES, get_model_class
    from sctlearn.fit.ranking import information, nested_deviation, suggest
    from sctlearn.fit.synthetic import make_case

    plan = [(m, "segment", 1000 + i) for m in GENERATED for i in range(per_class)]
    plan += [(m, "approach", 2000 + i) for m in FIT_VOLUMES for i in range(per_class + 2)]
    poses = [make_case(m, g, sd).poses for m, g, sd in plan]
    with tempfile.TemporaryDirectory() as tmp:
        npz = Path(tmp) / "segs.npz"
        np.savez(
            npz,
            n=len(poses),
            restarts=restarts,
            jobs=jobs,
            **{f"p{i}": p for i, p in enumerate(poses)},
        )
        t0 = time.perf_counter()
        res = subprocess.run(
            [sys.executable, "-c", _SAME_CODE, str(npz)],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "PYTHONPATH": baseline},
            cwd=baseline,
        )
        base_wall = time.perf_counter() - t0
    base = json.loads(res.stdout.strip().splitlines()[-1])
    t0 = time.perf_counter()
    rep = fit_segments(
        [SegmentInput(i, p) for i, p in enumerate(poses)], restarts=restarts, seed=7, jobs=jobs
    )
    new_wall = time.perf_counter() - t0
    differ, rel, true_rel = [], {}, {}
    for (m, _g, sd), H, seg, b in zip(plan, poses, rep.segments, base, strict=True):
        sp, sr = seg["noise"]["position_m"], seg["noise"]["rotation_rad"]
        scale = (seg["noise"]["selection_position_m"], seg["noise"]["selection_rotation_rad"])
        for kind in ("surface", "volume"):
            rows = []
            for r in seg[f"{kind}s"]:
                cls = get_model_class(r["model"])
                model = cls(**b[r["model"]][1])
                row = {
                    "model": r["model"],
                    "cost": b[r["model"]][0],
                    "bic": information(model, H, sp, sr, scale=scale)["bic"],
                }
                if kind == "volume":
                    row["nested"] = nested_deviation(model, H)
                rows.append(row)
                d = (r["cost"] - b[r["model"]][0]) / max(abs(b[r["model"]][0]), 1e-12)
                rel.setdefault(r["model"], []).append(d)
                if r["model"] == m:
                    true_rel.setdefault(m, []).append(d)
            if kind != get_model_class(m).kind:
                continue  # the study judges the class of the truth only
            theirs = suggest(rows, sp if kind == "volume" else None)
            if theirs != seg["suggested"][kind]:
                differ.append(
                    {
                        "case": f"{m} {sd}",
                        "class": kind,
                        "baseline_fit": theirs,
                        "today": seg["suggested"][kind],
                    }
                )
    out = {
        "cases": len(plan),
        "baseline_wall_s": round(base_wall, 1),
        "new_wall_s": round(new_wall, 1),
        "suggestions_differ": differ,
        "true_model_cost_rel_diff": {
            m: {
                "median": round(float(np.median(v)), 5),
                "max_abs": round(float(np.max(np.abs(v))), 4),
                "within_1_percent": f"{int(np.sum(np.abs(v) <= 0.01))}/{len(v)}",
            }
            for m, v in true_rel.items()
        },
        "all_rows_cost_rel_diff_median": {m: round(float(np.median(v)), 5) for m, v in rel.items()},
        "all_rows_within_1_percent": {
            m: f"{int(np.sum(np.abs(v) <= 0.01))}/{len(v)}" for m, v in rel.items()
        },
    }
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "speed"
    if what == "speed":
        if len(sys.argv) > 3:
            speed_side_by_side(sys.argv[2], jobs=int(sys.argv[3]))
        elif len(sys.argv) > 2:
            speed_side_by_side(sys.argv[2])
        else:
            speed()
    elif what == "ransac":
        ransac()
    elif what == "same":
        same_results(sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 8)
    elif what == "vector":
        vector()
    elif what == "study":
        study(
            int(sys.argv[2]) if len(sys.argv) > 2 else 8,
            int(sys.argv[3]) if len(sys.argv) > 3 else 20,
        )
    else:
        raise SystemExit(f"unknown benchmark {what!r} (speed, vector, study, ransac, same)")
