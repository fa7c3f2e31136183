"""Benchmarks of constraint fitting (issue 5). Run by hand:

    .venv/bin/python benchmarks/bench_fit.py speed      # 9 models, M=20, 5 demos x 4 segments
    .venv/bin/python benchmarks/bench_fit.py vector     # vectorised cost vs per-pose loop
    .venv/bin/python benchmarks/bench_fit.py study [N] [M]   # N seeded cases (default 100, M=5)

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

LIMITS = {
    "axis_deg": 1.0,
    "position_m": 0.003,
    "radius_m": 0.003,
    "apex_m": 0.005,
    "aperture_deg": 2.0,
    "orientation_deg": 1.0,
}


def drawer_segments(seed: int = 0) -> list[SegmentInput]:
    """An open-drawer-like task: approach (cone), push forward (prismatic), push down (short
    line), pull (prismatic); 5 demonstrations of 80 poses per segment."""
    kinds = ["Cone", "Prismatic", "Line", "Prismatic"]
    return [
        SegmentInput(k, make_segment(kind, n_demos=5, random_state=seed + k).poses)
        for k, kind in enumerate(kinds)
    ]


def speed(jobs: int = 2, restarts: int = 20) -> dict:
    segs = drawer_segments()
    t0 = time.perf_counter()
    rep = fit_segments(segs, restarts=restarts, jobs=jobs, seed=0)
    wall = time.perf_counter() - t0
    per_seg = [s["fit_seconds"] for s in rep.segments]
    out = {
        "wall_s": round(wall, 1),
        "cpu_s_per_segment": per_seg,
        "n_poses": [s["n_poses"] for s in rep.segments],
        "suggested": [s["suggested"] for s in rep.segments],
        "jobs": jobs,
        "restarts": restarts,
    }
    print(json.dumps(out, indent=1))
    return out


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


def study(n: int = 100, restarts: int = 5, jobs: int = 2) -> dict:
    """n seeded cases cycling through the nine classes: true model suggested? parameter errors
    of the true model's fit within the issue's limits?"""
    hits: dict[str, list[bool]] = {m: [] for m in GENERATED}
    within: dict[str, list[bool]] = {m: [] for m in GENERATED}
    worst: dict[str, dict[str, float]] = {m: {} for m in GENERATED}
    t0 = time.perf_counter()
    cases = [(i, GENERATED[i % len(GENERATED)]) for i in range(n)]
    for kind_set, proj in ((GENERATED[:6], "inside"), (GENERATED[6:], "surface")):
        segs, truths = [], []
        for i, m in cases:
            if m not in kind_set:
                continue
            seg = make_segment(m, random_state=1000 + i)
            segs.append(SegmentInput(i, seg.poses))
            truths.append(seg.truth)
        rep = fit_segments(
            segs, models=kind_set, restarts=restarts, seed=7, jobs=jobs, projection=proj
        )
        for truth, s in zip(truths, rep.segments, strict=True):
            cls = "surface" if truth.kind == "surface" else "volume"
            hits[truth.name].append(s["suggested"][cls] == truth.name)
            fit = rep.fits[(s["index"], truth.name)]
            e = parameter_errors(truth, fit.model)
            lim = dict(LIMITS)
            if truth.name == "CurvedFunnel":
                lim["radius_m"] = 0.01
            within[truth.name].append(all(v <= lim[k] for k, v in e.items()))
            for k, v in e.items():
                worst[truth.name][k] = max(worst[truth.name].get(k, 0.0), v)
    total = sum(len(v) for v in hits.values())
    ok = sum(sum(v) for v in hits.values())
    out = {
        "cases": total,
        "restarts": restarts,
        "suggested_rate": round(ok / total, 3),
        "per_model_suggested": {m: f"{sum(v)}/{len(v)}" for m, v in hits.items()},
        "per_model_within_limits": {m: f"{sum(v)}/{len(v)}" for m, v in within.items()},
        "worst_errors": {
            m: {k: round(v * 1000, 2) if k.endswith("_m") else round(v, 3) for k, v in d.items()}
            for m, d in worst.items()
        },
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "speed"
    if what == "speed":
        speed()
    elif what == "vector":
        vector()
    elif what == "study":
        study(
            int(sys.argv[2]) if len(sys.argv) > 2 else 100,
            int(sys.argv[3]) if len(sys.argv) > 3 else 5,
        )
    else:
        raise SystemExit(f"unknown benchmark {what!r} (speed, vector, study)")
