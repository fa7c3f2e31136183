"""The surface suggestion on real tracks and on correlated-noise data, per path-noise fraction.

    python benchmarks/bench_selection.py [--baseline DIR] [--out results.json]

Every set is fitted once (surface models only); the fitted models are then re-scored with the
BIC of :mod:`sctlearn.fit.ranking` at κ = 0 (one fixed σ: the jitter alone), 1, 2 (the
default), 3 and 4 % of the segment's extent, so these columns differ only in κ.
``--baseline DIR`` (a folder holding an older ``sctlearn/``, e.g.
``git archive b864cbd sctlearn | tar -x -C /tmp/base``) adds its suggestions on the same
segments (fitted by it, in a subprocess) as the column ``baseline``. A case counts
as right when the suggestion is the mechanism's class (prismatic: Line or Prismatic;
revolute: ArcCircle or AxialRotation; the synthetic sets: the generating model). Sets without
a documented truth (Sturm's ``cabinet_two`` and ``kitchen``) are listed with the suggestions
they get. Real sets are read from ``../shared/datasets`` (skipped when absent). Results go
into docs/fit.md and docs/benchmarks.md by hand.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from sctlearn import se3
from sctlearn.constraints import FIT_SURFACES
from sctlearn.fit.pipeline import SegmentInput, fit_segments
from sctlearn.fit.ranking import information
from sctlearn.fit.synthetic import make_segment, with_wobble
from sctlearn.io import load_demonstration

DATA = Path(__file__).resolve().parents[2] / "shared" / "datasets"
FRACTIONS = (0.0, 0.01, 0.02, 0.03, 0.04)
PRISMATIC, REVOLUTE = ("Line", "Prismatic"), ("ArcCircle", "AxialRotation")
#: Sturm et al.'s folders and the class of their mechanism (None: not documented)
STURM = {
    "mechanisms_iros_2010/drawer": PRISMATIC,
    "mechanisms_iros_2010/left_door": REVOLUTE,
    "mechanisms_iros_2010/right_door": REVOLUTE,
    "mechanisms_iros_2010/dishwasher": REVOLUTE,
    "drawer_one": PRISMATIC,
    "second_set/sliding_cabinet": PRISMATIC,
    "second_set/dishwasher": REVOLUTE,
    "cabinet_one": REVOLUTE,
    "microwave": REVOLUTE,
    "cabinet_two": None,
    "kitchen": None,
}


def _sturm_sets() -> list[tuple[str, list[SegmentInput], tuple[str, ...] | None]]:
    out = []
    for folder, truth in STURM.items():
        d = DATA / "sturm_articulation" / folder
        files = sorted(d.glob("*.log")) if d.is_dir() else []
        if files:
            segs = []
            for i, f in enumerate(files):
                demo = load_demonstration(f, format="sturm")
                segs.append(SegmentInput(i, demo.poses, demo.has_orientation, source=f.name))
            out.append((f"sturm/{folder}", segs, truth))
    d = DATA / "hrl_pr2_cabinet_door"
    if d.is_dir():
        segs = []
        for i, f in enumerate(sorted(d.glob("*.npz"))):
            demo = load_demonstration(f)
            segs.append(SegmentInput(i, demo.poses, demo.has_orientation, source=f.name))
        out.append(("hrl_pr2_cabinet_door", segs, REVOLUTE))
    return out


def _figueroa() -> list[SegmentInput]:
    f = DATA / "figueroa_wiping" / "circular_wiping_dataset.mat"
    if not f.is_file():
        return []
    from scipy.io import loadmat

    raw = loadmat(f, squeeze_me=True, struct_as_record=False)
    segs = []
    for i, (demo, labels) in enumerate(zip(raw["proc_data"], raw["True_states"], strict=True)):
        X = np.asarray(demo.X, dtype=float)
        wipe = np.asarray(labels).reshape(-1) == 2  # the wipe phase
        q = X[3:7, wipe].T
        R = se3.matrices_from_quaternions(q / np.linalg.norm(q, axis=1)[:, None])
        segs.append(SegmentInput(i, se3.make_pose(R, X[0:3, wipe].T), source=f"demo {i}"))
    return segs


def _synthetic(seeds: range, wobble: tuple[float, float, int, int] | None) -> list[SegmentInput]:
    segs = []
    for m in FIT_SURFACES:
        for sd in seeds:
            if wobble is None:
                g = make_segment(m, random_state=sd)
            else:
                scale, rho, n_demos, n_per = wobble
                g = make_segment(m, n_demos=n_demos, n_per_demo=n_per, random_state=sd)
                g = with_wobble(g, scale, rho, 0.0005, random_state=sd + 1)
            segs.append(SegmentInput(len(segs), g.poses, source=m))
    return segs


def _rescore(rep, segs: list[SegmentInput]) -> list[dict[float, str]]:
    """Per segment, the suggested surface at each κ of FRACTIONS."""
    out = []
    for s_in, seg in zip(segs, rep.segments, strict=True):
        sp, sr = seg["noise"]["position_m"], seg["noise"]["rotation_rad"]
        names = [r["model"] for r in seg["surfaces"]]
        by_k = {}
        for k in FRACTIONS:
            bic = {
                m: information(
                    rep.fits[(seg["index"], m)].model,
                    s_in.poses,
                    sp,
                    sr,
                    s_in.has_orientation,
                    path_noise_fraction=k,
                )["bic"]
                for m in names
            }
            by_k[k] = min(bic, key=lambda m: (bic[m], m))
        out.append(by_k)
    return out


_BASELINE_CODE = """
import json, sys
import numpy as np
from sctlearn.fit.pipeline import SegmentInput, fit_segments
z = np.load(sys.argv[1])
segs = [SegmentInput(i, z[f"p{i}"], bool(z[f"q{i}"])) for i in range(int(z["n"]))]
rep = fit_segments(segs, models=str(z["models"]), restarts=int(z["restarts"]), seed=0, jobs=2)
print(json.dumps([s["suggested"]["surface"] for s in rep.segments]))
"""


def _baseline(baseline: Path, segs: list[SegmentInput], models: str, restarts: int) -> list[str]:
    """The suggested surfaces of an older sctlearn (``baseline/sctlearn``) on ``segs``."""
    import os
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        arrays = {f"p{i}": s.poses for i, s in enumerate(segs)}
        arrays |= {f"q{i}": np.array(s.has_orientation) for i, s in enumerate(segs)}
        np.savez(Path(tmp) / "segs.npz", n=len(segs), models=models, restarts=restarts, **arrays)
        res = subprocess.run(
            [sys.executable, "-c", _BASELINE_CODE, str(Path(tmp) / "segs.npz")],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "PYTHONPATH": str(baseline)},
            cwd=baseline,
        )
    return json.loads(res.stdout.strip().splitlines()[-1])


def run(baseline: Path | None = None) -> dict:
    t0 = time.perf_counter()
    plans = []  # (name, segments, truth per segment or None, models, restarts)
    for name, segs, truth in _sturm_sets():
        models = "Plane,Line,ArcCircle" if not segs[0].has_orientation else ",".join(FIT_SURFACES)
        plans.append((name, segs, [truth] * len(segs) if truth else None, models, 1))
    fig = _figueroa()
    if fig:
        plans.append(
            (
                "figueroa_wiping (Plane)",
                fig,
                [("Plane",)] * len(fig),
                "Plane,Planar,Line,ArcCircle",
                2,
            )
        )
    white = _synthetic(range(1000, 1032), None)
    plans.append(
        (
            "synthetic, 2 mm white (make_segment 1000-1031)",
            white,
            [(s.source,) for s in white],
            ",".join(FIT_SURFACES),
            20,
        )
    )
    for label, seeds, wob in (
        (
            "synthetic, AR(1) 1.5 mm rho 0.9, 5 x 80 (5000-5007)",
            range(5000, 5008),
            (0.0015, 0.9, 5, 80),
        ),
        (
            "synthetic, AR(1) 3 mm rho 0.95, 3 x 120 (7000-7007)",
            range(7000, 7008),
            (0.003, 0.95, 3, 120),
        ),
    ):
        segs = _synthetic(seeds, wob)
        plans.append((label, segs, [(s.source,) for s in segs], ",".join(FIT_SURFACES), 5))
    rows = []
    for name, segs, truths, models, restarts in plans:
        rep = fit_segments(segs, models=models, restarts=restarts, seed=0, jobs=2)
        got = _rescore(rep, segs)
        row: dict = {"set": name, "n": len(segs)}
        columns = {f"{100 * k:g}%": [g[k] for g in got] for k in FRACTIONS}
        if baseline is not None:
            columns = {"baseline": _baseline(baseline, segs, models, restarts)} | columns
        for col, picks in columns.items():
            if truths is None:
                row[col] = dict(Counter(picks))
            else:
                row[col] = sum(p in t for p, t in zip(picks, truths, strict=True))
        rows.append(row)
        print(json.dumps(row), flush=True)
    return {"rows": rows, "wall_s": round(time.perf_counter() - t0, 1)}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="folder holding an older sctlearn/")
    ap.add_argument("--out", type=Path, help="write the results as JSON")
    args = ap.parse_args()
    res = run(args.baseline)
    if args.out:
        args.out.write_text(json.dumps(res, indent=1), encoding="utf-8")
