"""Accuracy of the fitter at its DEFAULT settings (M = 20, ``inside`` projection of volumes,
BIC suggestion) on synthetic ground truth with 2 mm / 1° noise.

Limits are the accuracy goals: axis / normal < 1° (cylinder < 2°), position < 3 mm, radius
< 3 mm, cone apex < 5 mm, aperture < 2°, orientation < 1°; the funnel's mouth radius within
1 cm (not among the goals). Cases: ``make_segment`` (5 demonstrations per segment;
volumes followed along the wall) and ``make_approach`` (one recording of approach strokes
filling the solid). The default suite runs one case per generator and class; the slow test
runs the 102-case study.
"""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn.constraints import FIT_SURFACES, FIT_VOLUMES
from sctlearn.fit.fitting import fit_model
from sctlearn.fit.pipeline import SegmentInput, fit_segments
from sctlearn.fit.synthetic import (
    GENERATED,
    make_case,
    make_segment,
    out_of_limits,
    parameter_errors,
)

CASES = [(m, "segment") for m in GENERATED] + [(m, "approach") for m in FIT_VOLUMES]


@pytest.mark.parametrize(("model", "generator"), CASES)
def test_default_fit_recovers_generator(model, generator):
    seg = make_case(model, generator, 0)
    # default settings but M = 5 (the slow study runs M = 20)
    fit = fit_model(model, seg.poses, restarts=5, random_state=0)
    errors = parameter_errors(seg.truth, fit.model)
    assert not out_of_limits(model, errors), f"{model}/{generator}: {errors}"


def test_noise_free_fit_is_exact():
    seg = make_segment("AxialRotation", noise_pos=0.0, noise_rot_deg=0.0, random_state=3)
    fit = fit_model("AxialRotation", seg.poses, restarts=2, random_state=0)
    e = parameter_errors(seg.truth, fit.model)
    assert e["axis_deg"] < 0.01 and e["position_m"] < 1e-4 and e["radius_m"] < 1e-4
    assert fit.cost < 1e-4


@pytest.mark.parametrize("kind", ["surface", "volume"])
def test_true_model_is_suggested(kind):
    """One make_segment case per model, fitted with the models of its class (the suggestion is
    made within a class; the slow study fits all nine)."""
    models = FIT_SURFACES if kind == "surface" else FIT_VOLUMES
    segs, truths = [], []
    for i, model in enumerate(models):
        seg = make_segment(model, random_state=10 + GENERATED.index(model))
        segs.append(SegmentInput(i, seg.poses))
        truths.append(seg.truth)
    rep = fit_segments(segs, models=",".join(models), restarts=2, seed=0, jobs=2)
    got = [s["suggested"][kind] for s in rep.segments]
    assert got == list(models)
    for s in rep.segments:  # Table 6.1-like: rows sorted by cost within the class
        costs = [r["cost"] for r in s[f"{kind}s"]]
        assert costs == sorted(costs)
        assert all(np.isfinite(r["bic"]) for r in s[f"{kind}s"])


def test_prismatic_pull_suggested_over_lower_cost_plane():
    """§6.5: the plane has the lowest cost on a drawer pull, yet prismatic is suggested."""
    seg = make_segment("Prismatic", random_state=5)
    rep = fit_segments(
        [SegmentInput(0, seg.poses)], restarts=2, seed=0, models="Plane,Line,Prismatic"
    )
    s = rep.segments[0]
    assert s["surfaces"][0]["model"] == "Plane"
    assert s["suggested"]["surface"] == "Prismatic"
    bic = {r["model"]: r["bic"] for r in s["surfaces"]}
    assert bic["Prismatic"] < bic["Line"] < bic["Plane"]
    pr = next(r for r in s["surfaces"] if r["model"] == "Prismatic")
    assert np.isclose(pr["params"]["range"][0], 0.0) and pr["params"]["range"][1] > 0.15
    assert 0.0015 < s["noise"]["position_m"] < 0.0025  # the generator's 2 mm


@pytest.mark.slow
def test_accuracy_study_at_default_settings():
    """102 seeded cases (8 per class from make_segment, 10 per solid from make_approach) for
    the suggestion rate; for the accuracy per class, 24 more make_segment cases per class."""
    plan = [(m, "segment", 1000 + i) for m in GENERATED for i in range(8)]
    plan += [(m, "approach", 2000 + i) for m in FIT_VOLUMES for i in range(10)]
    segs, truths, bad = [], [], []
    for j, (m, g, sd) in enumerate(plan):
        seg = make_case(m, g, sd)
        segs.append(SegmentInput(j, seg.poses))
        truths.append(seg.truth)
    rep = fit_segments(segs, seed=7, jobs=2)
    per: dict[str, list[tuple[bool, bool]]] = {}
    for (m, g, sd), truth, s in zip(plan, truths, rep.segments, strict=True):
        ok_s = s["suggested"][truth.kind] == m
        err = out_of_limits(m, parameter_errors(truth, rep.fits[(s["index"], m)].model))
        per.setdefault(m, []).append((ok_s, not err))
        if not (ok_s and not err):
            bad.append((m, g, sd, s["suggested"][truth.kind], err))
    # 24 more make_segment cases per class (seeds 1008-1031), each fitted with its own
    # model at the defaults: with 8 cases a class could not afford one miss (87.5 %)
    for m in GENERATED:
        for sd in range(1008, 1032):
            seg = make_case(m, "segment", sd)
            fit = fit_model(m, seg.poses, random_state=sd)
            err = out_of_limits(m, parameter_errors(seg.truth, fit.model))
            per[m].append((True, not err))
            if err:
                bad.append((m, "segment", sd, m, err))
    assert len(plan) >= 100
    total_s = sum(a for v in per.values() for a, _ in v[:-24]) / len(plan)
    assert total_s >= 0.95, bad
    for m, v in per.items():
        assert sum(b for _, b in v) / len(v) >= 0.95, (m, bad)
