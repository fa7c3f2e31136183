"""Suggestions on the bundled demos, per phase of their truth.json (so the tests do not depend
on the segmenter's latest boundaries): the phase's poses concatenated over the six demos."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sctlearn.fit.pipeline import SegmentInput, fit_segments
from sctlearn.io import load_demonstration

DEMOS = Path(__file__).resolve().parents[2] / "demos"


def phase(folder: str, name: str, object_frame: bool) -> np.ndarray:
    truth = json.loads((DEMOS / folder / "truth.json").read_text(encoding="utf-8"))
    parts = []
    for d in truth["demos"]:
        demo = load_demonstration(DEMOS / folder / d["file"])
        if object_frame:
            demo = demo.to_object_frame(d["object"])
        ph = next(p for p in d["phases"] if p["name"] == name)
        parts.append(demo.poses[ph["i_start"] : ph["i_end"]])
    return np.concatenate(parts)


@pytest.fixture(scope="module")
def suggested():
    cases = {
        "approach": ("open_drawer", "approach", True),
        "pull_open": ("open_drawer", "pull_open", False),
        "door": ("open_cabinet", "open", False),
        "lift": ("pick_cup", "lift", False),
    }
    segs = [SegmentInput(i, phase(*c)) for i, c in enumerate(cases.values())]
    rep = fit_segments(segs, restarts=3, seed=0, jobs=2)
    return {k: s for k, s in zip(cases, rep.segments, strict=True)}


def test_bundled_pull_door_lift(suggested):
    assert suggested["pull_open"]["suggested"]["surface"] == "Prismatic"
    assert suggested["door"]["suggested"]["surface"] in ("ArcCircle", "AxialRotation")
    assert suggested["lift"]["suggested"]["surface"] in ("Line", "Prismatic")
    # the noise estimate is the simulator's 1 mm
    for s in suggested.values():
        assert 0.0007 < s["noise"]["position_m"] < 0.0013


@pytest.mark.xfail(
    strict=True,
    reason="the six approaches share one orientation (identical in every demo) along paths "
    "within 2.6 cm of a straight line over 30 cm: Prismatic is what the recordings show "
    "(see docs/fit.md); the demo generator would have to vary the approach (goal not met)",
)
def test_bundled_drawer_approach_surface_is_not_prismatic(suggested):
    assert suggested["approach"]["suggested"]["surface"] != "Prismatic"


@pytest.mark.xfail(
    strict=True,
    reason="the recordings are not a cone: the six simulated approaches leave one home pose, "
    "end within 1.5 cm of each other and bow apart by up to 2.6 cm in between (a spindle, "
    "see docs/fit.md); the demo generator would have to spread the start poses",
)
def test_bundled_drawer_approach_volume_is_the_cone(suggested):
    assert suggested["approach"]["suggested"]["volume"] == "Cone"
