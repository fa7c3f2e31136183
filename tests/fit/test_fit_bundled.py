"""Suggestions on the bundled demos, per phase of their truth.json (so the tests do not depend
on the segmenter's latest boundaries): the phase's poses concatenated over the six demos."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sctlearn.constraints import FIT_SURFACES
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
    # the approach is judged on both classes, the other phases on their surfaces only
    approach = fit_segments(segs[:1], restarts=3, seed=0, jobs=2).segments
    rest = fit_segments(segs[1:], models=",".join(FIT_SURFACES), restarts=3, seed=0, jobs=2)
    return {k: s for k, s in zip(cases, approach + rest.segments, strict=True)}


def test_bundled_pull_door_lift(suggested):
    assert suggested["pull_open"]["suggested"]["surface"] == "Prismatic"
    assert suggested["door"]["suggested"]["surface"] in ("ArcCircle", "AxialRotation")
    assert suggested["lift"]["suggested"]["surface"] in ("Line", "Prismatic")
    # the noise estimate is the simulator's 1 mm
    for s in suggested.values():
        assert 0.0007 < s["noise"]["position_m"] < 0.0013


def test_bundled_drawer_approach_is_a_cone_not_a_prismatic_surface(suggested):
    """The regenerated drawer demos start from spread poses and converge on the handle: the
    approach fills a cone (thesis §6.3.3), so its volume is the Cone and its surface is not
    Prismatic."""
    assert suggested["approach"]["suggested"]["volume"] == "Cone"
    assert suggested["approach"]["suggested"]["surface"] != "Prismatic"
