"""Every bundled task (``demos/<task>``, each in its object's frame) segmented with
``auto`` against the simulator's ``truth.json``: the segment count is truth.json's phase
count for all four tasks, and every boundary is within ±3 % of each demo's duration.

How phases count (docs/segment.md, "How phases count"): truth.json's definition — every
phase of the simulated user's script is a segment, including the holds:

* ``release`` (drawer, cabinet) is opened by the gripper opening;
* pick_cup's final ``hold`` (the cup held up, 0.8-1.5 s, until the recording ends) and the
  pour's ``pour`` (the bottle held tilted, 0-2.2 s; zero length in ``pour_03``) are hold
  phases (:mod:`sctlearn.segment.holds`): a rest every demo shares, median length at least
  the minimum segment length. In ``pour_03`` the hold has the minimum length (0.5 s),
  centred on the reversal; both of its boundaries are within ±3 % of the zero-length
  truth phase.

The one boundary checked under a different definition is the drawer's push_down start (see
``tests/test_pipeline_bundled.py``: that boundary is the contact edge, before the truth's
start of the press).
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
    "pour": ("bottle$0", ["start", "turn", "hold", "hold_end"], [1, 2, 3]),
    "pick_cup": ("red_mug$0", ["start", "turn", "gripper_close", "hold"], [1, 2, 3]),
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
    assert doc.n_segments == len(truth["demos"][0]["phases"])  # the truth's phase count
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
