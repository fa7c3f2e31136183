"""Alignment properties and the bad inputs of segmentation (type and message of each)."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from segment_generator import drawer_task, make_demos, random_task

from sctlearn.errors import DataWarning, SegmentationError
from sctlearn.io.demonstration import Provenance
from sctlearn.segment.align import align, dtw_numpy, dtw_tslearn
from sctlearn.segment.candidates import _hysteresis, curvature_candidates
from sctlearn.segment.pipeline import segment_demonstrations


@pytest.fixture(scope="module")
def drawer():
    return make_demos(drawer_task(), 5, np.random.default_rng(7))


def _named(demos):
    return [
        replace(d, source=Provenance(path=f"demo{i}.mcap", time_base="header"))
        for i, d in enumerate(demos)
    ]


@pytest.mark.slow  # tslearn compiles its numba kernels first (~30 s here)
@pytest.mark.parametrize("shape", [(5, 7), (40, 33), (1, 4), (120, 120)])
def test_dtw_numpy_matches_tslearn(rng, shape):
    a = rng.normal(size=(shape[0], 3))
    b = rng.normal(size=(shape[1], 3))
    pytest.importorskip("tslearn")  # optional extra sctlearn[tslearn]
    p1, c1 = dtw_numpy(a, b)
    p2, c2 = dtw_tslearn(a, b)
    assert c1 == pytest.approx(c2, rel=1e-12)
    np.testing.assert_array_equal(p1, p2)


def test_phase_is_monotone_and_aligns_boundaries(drawer):
    al = align(drawer.demos)
    for i, s in enumerate(al.phase):
        assert s.shape == (drawer.demos[i].n,)
        assert np.all(np.diff(s) >= 0) and 0 <= s[0] and s[-1] <= 1
        p = al.paths[i]
        assert np.all(np.diff(p, axis=0) >= 0)
    # the same true boundary lands at nearby phases in every demo
    for k in range(3):
        s_k = [
            al.phase[i][np.searchsorted(d.t, drawer.boundaries[i][k])]
            for i, d in enumerate(drawer.demos)
        ]
        assert np.ptp(s_k) < 0.15
    assert np.allclose(np.diag(al.costs), 0)
    assert al.reference == int(np.argmin(al.costs.sum(axis=1)))


def test_time_warp_recovered(drawer):
    # a demo and its copy played 1.5x slower align onto the identity phase
    d = drawer.demos[0]
    slow = replace(d, t=d.t * 1.5)
    # an exact time-warped copy has DTW cost 0, which align() rightly reports as a duplicate
    with pytest.warns(DataWarning, match="aligns exactly onto demo 0"):
        al = align([d, slow], time_weight=0.0)
    np.testing.assert_allclose(al.phase[1], al.phase[0], atol=0.02)


def test_hysteresis_switches_only_past_thresholds():
    x = np.array([0, 2, 4, 6, 4, 2.5, 6, 2, 1, 4])
    np.testing.assert_array_equal(_hysteresis(x, on=5, off=3), [0, 0, 0, 1, 1, 0, 1, 0, 0, 0])


def test_pause_does_not_create_turns(rng):
    sd = make_demos(random_task(rng, n_segments=1, contact=False), 1, rng, pause_prob=1.0)
    assert curvature_candidates(sd.demos[0]) == []


def test_contact_without_wrench_names_demos(drawer):
    demos = _named(drawer.demos)
    demos[1] = replace(demos[1], wrench=None)
    demos[3] = replace(demos[3], wrench=None)
    with pytest.raises(
        SegmentationError, match=r"contact needs a wrench.*demo1\.mcap.*demo3\.mcap"
    ):
        segment_demonstrations(demos, method="contact")


def test_auto_without_some_wrench_warns(drawer):
    demos = _named(drawer.demos)
    demos[2] = replace(demos[2], wrench=None)
    with pytest.warns(DataWarning, match=r"contact candidates skipped: no wrench in demo 2"):
        segment_demonstrations(demos, method="auto")


def test_unrelated_demo_is_named(drawer):
    other = make_demos(random_task(np.random.default_rng(3)), 1, np.random.default_rng(4))
    demos = _named(drawer.demos[:4] + other.demos)
    with pytest.warns(DataWarning, match=r"demo 4 \(demo4\.mcap\) looks unrelated"):
        al = align(demos)
    assert al.outliers == [4]
    assert al.reference != 4


def test_related_demos_have_no_outlier(drawer):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        assert align(drawer.demos).outliers == []


def test_single_demo_warns_consensus_off(drawer):
    with pytest.warns(DataWarning, match="only one demonstration: consensus is off"):
        doc = segment_demonstrations(drawer.demos[:1], method="auto")
    # its own candidates: the three true boundaries are among them
    found = np.array(doc.boundaries[0].times + [b.times[0] for b in doc.boundaries[1:]])
    for t in drawer.boundaries[0]:
        assert np.min(np.abs(found - t)) <= 0.03 * drawer.demos[0].duration
    assert doc.params["consensus"] is False


def test_too_short_demos(drawer):
    demos = _named(drawer.demos)
    demos[2] = demos[2].slice(0, 80)  # 0.8 s
    with pytest.raises(
        SegmentationError,
        match=r"shorter than two minimum segment lengths.*"
        r"demo 2 \(demo2\.mcap\): 0\.79 s",
    ):
        segment_demonstrations(demos, min_length=0.5)


def test_different_frames(drawer):
    demos = _named(drawer.demos)
    demos[1] = replace(demos[1], frame="world")
    with pytest.raises(
        SegmentationError,
        match=r"different frames.*demo 1 \(demo1\.mcap\) in "
        r"'world'.*--object",
    ):
        segment_demonstrations(demos)


def test_unknown_method(drawer):
    with pytest.raises(SegmentationError, match="unknown method 'magic'"):
        segment_demonstrations(drawer.demos, method="magic")


def test_events_become_boundaries(drawer):
    demos = []
    for i, d in enumerate(drawer.demos):
        g = np.where(d.t < drawer.boundaries[i][2], 0.08, 0.0)  # close when pulling starts
        trig = np.array([drawer.boundaries[i][0]])
        demos.append(replace(d, gripper=g, triggers=trig))
    doc = segment_demonstrations(demos, method="events")
    assert [s.event for s in doc.segments] == ["start", "trigger", "gripper_close"]
    for i, d in enumerate(demos):
        b = doc.boundaries[1]
        assert d.t[b.indices[i]] == pytest.approx(drawer.boundaries[i][2], abs=0.011)


def test_pipeline_warns_about_unrelated_demo(drawer):
    other = make_demos(random_task(np.random.default_rng(3)), 1, np.random.default_rng(4))
    demos = _named(drawer.demos[:4] + [replace(other.demos[0], frame="drawer")])
    with pytest.warns(DataWarning) as rec:
        doc = segment_demonstrations(demos, method="curvature")
    messages = [str(w.message) for w in rec]
    assert any("demo 4 (demo4.mcap) looks unrelated" in m for m in messages)
    assert doc.alignment["outliers"] == [4]


def test_orientation_features_and_unknown_feature(drawer):
    al = align(drawer.demos, features=("position", "orientation"))
    assert al.features == ("position", "orientation")
    with pytest.raises(SegmentationError, match=r"unknown alignment feature\(s\) \['speed'\]"):
        align(drawer.demos, features=("speed",))
    demos = list(drawer.demos)
    demos[0] = replace(demos[0], wrench=None)
    with pytest.raises(SegmentationError, match="alignment on wrench needs a wrench.*demo 0"):
        align(demos, features=("position", "wrench"))


def test_window_controls_consensus(drawer):
    wide = segment_demonstrations(drawer.demos, method="curvature")
    with pytest.warns(DataWarning, match="no boundary found"):
        narrow = segment_demonstrations(drawer.demos, method="curvature", window=0.005)
    assert len(narrow.boundaries) < len(wide.boundaries)
    # the synthetic drawer has no gripper and no trigger: the events method is named an error
    with pytest.raises(SegmentationError, match="method: events needs a gripper that opens"):
        segment_demonstrations(drawer.demos, method="events")
    with pytest.raises(SegmentationError, match="window must be positive"):
        segment_demonstrations(drawer.demos, window=-1.0)


def test_contact_thresholds(drawer):
    from sctlearn.segment.candidates import contact_candidates, contact_state

    d = drawer.demos[0]
    state, f, on, off = contact_state(d, on=6.0, off=4.0)
    assert (on, off) == (6.0, 4.0)
    assert np.all(f[state] >= 4.0)  # in contact the force never dropped below "off"
    edges = contact_candidates(d, on=6.0, off=4.0)
    assert [c.signal for c in edges] == ["contact_on"]
    assert edges[0].time == pytest.approx(drawer.boundaries[0][1], abs=0.03 * d.duration)
    with pytest.raises(SegmentationError, match=r"off \(7.0\) must not exceed on \(6.0\)"):
        contact_state(d, on=6.0, off=7.0)
    # no contact at all when the force never rises 2 N above its baseline
    quiet = replace(d, wrench=d.wrench * 0.01)
    assert contact_candidates(quiet) == []


def test_document_phase_matches_alignment(drawer):
    doc = segment_demonstrations(drawer.demos, method="auto")
    al = align(drawer.demos, features=doc.params["features"])
    for i in range(len(drawer.demos)):
        np.testing.assert_allclose(doc.phase(i), al.phase[i], atol=1e-6)
        # index_at inverts the phase: the first sample reaching s
        idx = al.index_at(i, np.array([0.25, 0.5, 0.75]))
        assert np.all(al.phase[i][idx] >= [0.25, 0.5, 0.75])
        assert np.all(al.phase[i][np.maximum(idx - 1, 0)] < [0.25, 0.5, 0.75])
    # boundary phases are the mean member phase, increasing along the task
    assert np.all(np.diff([b.phase for b in doc.boundaries]) > 0)
