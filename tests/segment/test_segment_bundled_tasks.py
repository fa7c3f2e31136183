"""Every bundled task (``demos/<task>``, each in its object's frame) segmented with
``auto`` against the simulator's ``truth.json``.

How phases count (docs/segment.md, "How phases count"): a phase in which the hand holds
still and no event happens is not a segment of its own — it has no motion to learn a
constraint from, and nothing in the recording marks where it starts except the motion
stopping, which the segmentation deliberately ignores (pauses never split). So:

* ``release`` (drawer, cabinet) counts: it is opened by the gripper opening;
* ``hold`` at the end of pick_cup is part of ``lift`` (3 segments for 4 truth phases);
* the pour's ``pour`` phase — holding the bottle tilted between tilt and untilt, 0–2.2 s and
  of zero length in ``pour_03`` — is split between ``tilt`` and ``untilt`` by the reversal
  boundary, which must lie inside that hold (3 segments for 4 truth phases).

Every boundary that exists in the truth is checked within ±3 % of each demo's duration,
except the drawer's push_down start (see ``tests/test_pipeline_bundled.py``: that boundary is
the contact edge, before the truth's start of the press).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from sctlearn.io import load_demonstration
from sctlearn.segment.candidates import FAMILY
from sctlearn.segment.pipeline import segment_demonstrations

DEMOS = Path(__file__).resolve().parents[2] / "demos"
TOL = 0.03

#: task -> (object, expected events, truth phase index each boundary starts)
EXPECTED = {
    "open_drawer": (
        "drawer_handle$0",
        ["start", "curvature", "contact_on", "gripper_close", "gripper_open"],
        [1, None, 3, 4],  # push_down: the contact edge (test_pipeline_bundled)
    ),
    "pour": ("bottle$0", ["start", "turn", "turn"], [1, "hold"]),
    "pick_cup": ("red_mug$0", ["start", "turn", "gripper_close"], [1, 2]),
    "open_cabinet": (
        "cabinet_door$0",
        ["start", "turn", "gripper_close", "gripper_open"],
        [1, 2, 3],
    ),
}


@pytest.fixture(scope="module", params=sorted(EXPECTED))
def task(request):
    name = request.param
    truth = json.loads((DEMOS / name / "truth.json").read_text())
    obj = EXPECTED[name][0]
    demos = [
        load_demonstration(DEMOS / name / d["file"]).to_object_frame(obj) for d in truth["demos"]
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning on a clean task
        doc = segment_demonstrations(demos, method="auto", explain=True)
    return name, truth, doc


def test_segment_count_and_events(task):
    name, truth, doc = task
    expected = EXPECTED[name][1]
    events = [s.event for s in doc.segments]
    assert len(events) == len(expected), events
    for ev, want in zip(events, expected, strict=True):
        assert ev == want or (want == "turn" and FAMILY.get(ev) == "turn"), events


def test_boundaries_within_3_percent(task):
    name, truth, doc = task
    errors = []
    for k, phase in enumerate(EXPECTED[name][2]):
        if phase is None:
            continue
        b = doc.boundaries[k]
        for i, demo in enumerate(truth["demos"]):
            dur = demo["duration_s"]
            if phase == "hold":  # inside the hold between tilt and untilt
                p = demo["phases"][2]
                lo, hi = p["t_start"] - TOL * dur, p["t_end"] + TOL * dur
                errors.append(0.0 if lo <= b.times[i] <= hi else 1.0)
            else:
                true_t = demo["phases"][phase]["t_start"]
                errors.append(abs(b.times[i] - true_t) / dur)
    assert max(errors) <= TOL, np.round(100 * np.array(errors), 2)


def test_explanation_lists_every_candidate(task):
    name, _, doc = task
    ex = doc.explanation
    assert len(ex["demos"]) == doc.n_demos
    for rec in ex["demos"]:
        kept = [c for c in rec["candidates"] if c["status"] == "kept"]
        # one kept candidate per boundary, and every dropped one says why
        assert sorted(c["boundary"] for c in kept) == list(range(len(doc.boundaries)))
        assert all(c["reason"] for c in rec["candidates"])
