"""Accuracy of the segmentation on seeded synthetic demonstrations with known boundaries.

Goal: >= 95 % of the true boundaries within +-3 % of the demo duration, <= 5 % spurious,
under +-30 % speed variation, pauses and 2 mm noise; open drawer gives its four segments.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from segment_generator import drawer_task, make_demos, random_task, score

from sctlearn.segment.candidates import FAMILY
from sctlearn.segment.pipeline import segment_demonstrations

SEEDS = range(8)


@functools.cache
def _case(seed: int):
    rng = np.random.default_rng(1000 + seed)
    spec = random_task(rng) if seed % 2 else drawer_task()
    return make_demos(spec, 6, rng)


@functools.cache
def _doc(seed: int, method: str):
    """One segmentation per case and method for the whole module (the drawer cases of
    ``test_boundary_accuracy[auto]`` are checked again in ``test_open_drawer_four_segments``)."""
    return segment_demonstrations(_case(seed).demos, method=method)


def _found(doc, h):
    return [np.array([b.times[i] for b in doc.boundaries]) for i in range(h)]


@pytest.mark.parametrize("method", ["curvature", "auto"])
def test_boundary_accuracy(method):
    tot = np.zeros(4, dtype=int)
    for seed in SEEDS:
        sd = _case(seed)
        doc = _doc(seed, method)
        tot += score(_found(doc, 6), sd.boundaries, [d.duration for d in sd.demos], tol=0.03)
    n_true, n_hit, n_found, n_spur = tot
    assert n_hit / n_true >= 0.95, tot
    assert n_spur / n_found <= 0.05, tot


def test_contact_accuracy():
    tot = np.zeros(4, dtype=int)
    for seed in range(1, 8, 2):  # random tasks: contact in every other stroke
        sd = _case(seed)
        doc = _doc(seed, "contact")
        tot += score(_found(doc, 6), sd.boundaries, [d.duration for d in sd.demos], tol=0.03)
        assert [b.signal for b in doc.boundaries] == ["contact_on", "contact_off"] * 2
    assert tot[1] / tot[0] >= 0.95, tot
    assert tot[3] / tot[2] <= 0.05, tot


@pytest.mark.parametrize("seed", [0, 2, 4])
def test_open_drawer_four_segments(seed):
    sd = _case(seed)
    doc = _doc(seed, "auto")
    assert doc.n_segments == 4
    # approach -> push forward at the pre-grasp turn, contact with the handle, pull turn
    # (the push down -> pull turn happens in contact: a path turn or an in-contact change,
    # one consensus family, see FAMILY)
    ev = [s.event for s in doc.segments]
    assert ev[:3] == ["start", "curvature", "contact_on"]
    assert FAMILY[ev[3]] == "turn"
    found = _found(doc, 6)
    for f, tr, d in zip(found, sd.boundaries, sd.demos, strict=True):
        np.testing.assert_allclose(f, tr, atol=0.03 * d.duration)
    # every boundary reports which demo and signal produced it, with one member per demo
    for b in doc.boundaries:
        assert 0 <= b.demo < 6 and len(b.members) == 6
        assert {FAMILY[m["signal"]] for m in b.members} == {FAMILY[b.signal]}
