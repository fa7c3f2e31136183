"""Accuracy of the fitter on synthetic ground truth (5 demonstrations, 2 mm / 1° noise).

Tolerances are those of issue 5: axis / normal direction < 1°, axis position < 3 mm, radius
< 3 mm, cone apex < 5 mm, aperture < 2°. The default suite runs two seeds per model with 3
restarts; ``benchmarks/bench_fit.py`` runs the 100-case study with M = 20.
"""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn.fit.fitting import fit_model
from sctlearn.fit.pipeline import SegmentInput, fit_segments
from sctlearn.fit.synthetic import GENERATED, make_segment, parameter_errors

LIMITS = {
    "axis_deg": 1.0,
    "position_m": 0.003,
    "radius_m": 0.003,
    "apex_m": 0.005,
    "aperture_deg": 2.0,
    "orientation_deg": 1.0,
}
# the funnel's mouth radius is not among the figures; its wall is fitted within 1 cm
FUNNEL_LIMITS = {**LIMITS, "radius_m": 0.01}


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("model", GENERATED)
def test_fit_recovers_generator(model, seed):
    seg = make_segment(model, n_demos=5, noise_pos=0.002, noise_rot_deg=1.0, random_state=seed)
    # volumes: the demonstrations follow the wall, so they are fitted with surface projection
    proj = "surface" if seg.truth.kind == "volume" else "inside"
    fit = fit_model(model, seg.poses, restarts=3, random_state=seed, projection=proj)
    errors = parameter_errors(seg.truth, fit.model)
    limits = FUNNEL_LIMITS if model == "CurvedFunnel" else LIMITS
    bad = {k: v for k, v in errors.items() if v > limits[k]}
    assert not bad, f"{model} seed {seed}: {errors}"


def test_noise_free_fit_is_exact():
    seg = make_segment("AxialRotation", noise_pos=0.0, noise_rot_deg=0.0, random_state=3)
    fit = fit_model("AxialRotation", seg.poses, restarts=2, random_state=0)
    e = parameter_errors(seg.truth, fit.model)
    assert e["axis_deg"] < 0.01 and e["position_m"] < 1e-4 and e["radius_m"] < 1e-4
    assert fit.cost < 1e-4


def test_true_model_is_suggested():
    segs, truths = [], []
    for i, model in enumerate(GENERATED):
        seg = make_segment(model, random_state=10 + i)
        segs.append(SegmentInput(i, seg.poses))
        truths.append(seg.truth)
    surf = fit_segments(segs[:6], restarts=2, seed=0, jobs=2, models=GENERATED[:6])
    vol = fit_segments(
        segs[6:], restarts=2, seed=0, jobs=2, models=GENERATED[6:], projection="surface"
    )
    got = [s["suggested"]["surface"] for s in surf.segments]
    got += [s["suggested"]["volume"] for s in vol.segments]
    assert got == list(GENERATED)
    # Table 6.1-like: rows sorted by cost within each class
    for s in surf.segments:
        costs = [r["cost"] for r in s["surfaces"]]
        assert costs == sorted(costs)
        assert s["volumes"] == []


def test_prismatic_pull_suggested_over_lower_cost_plane():
    """§6.5: the plane has the lowest cost on a drawer pull, yet prismatic is suggested."""
    seg = make_segment("Prismatic", random_state=5)
    rep = fit_segments(
        [SegmentInput(0, seg.poses)], restarts=2, seed=0, models="Plane,Line,Prismatic"
    )
    s = rep.segments[0]
    assert s["surfaces"][0]["model"] == "Plane"
    assert s["suggested"]["surface"] == "Prismatic"
    pr = next(r for r in s["surfaces"] if r["model"] == "Prismatic")
    assert np.isclose(pr["params"]["range"][0], 0.0) and pr["params"]["range"][1] > 0.15
