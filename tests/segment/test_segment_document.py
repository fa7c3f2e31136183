"""Round trip and validation of the segments.json document."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.errors import InputFileError, SegmentationError
from sctlearn.io.demonstration import Demonstration, Provenance
from sctlearn.segment import read_segments, write_segments
from sctlearn.segment.document import Boundary, Segment, SegmentDocument, demo_record


def _demo(n: int, rng: np.random.Generator, path: str = "") -> Demonstration:
    t = np.arange(n) * 0.01
    p = np.cumsum(rng.normal(scale=1e-3, size=(n, 3)), axis=0)
    return Demonstration(
        t=t, poses=se3.make_pose(np.eye(3), p), source=Provenance(path=path, time_base="file")
    )


def _doc(demos: list[Demonstration]) -> SegmentDocument:
    cuts = [[0, d.n // 3, 2 * d.n // 3, d.n] for d in demos]
    segments = []
    for k in range(3):
        ranges = [(c[k], c[k + 1]) for c in cuts]
        times = [(d.t[a], d.t[b - 1]) for d, (a, b) in zip(demos, ranges, strict=True)]
        segments.append(Segment(k, "start" if k == 0 else "curvature", ranges, times))
    boundaries = [
        Boundary(
            "curvature",
            0,
            [c[k] for c in cuts],
            [d.t[c[k]] for d, c in zip(demos, cuts, strict=True)],
            k / 3,
        )
        for k in (1, 2)
    ]
    return SegmentDocument(
        demo_records=[demo_record(d, object=None) for d in demos],
        segments=segments,
        boundaries=boundaries,
        method="curvature",
        params={"window": 0.5},
        alignment={
            "reference": 0,
            "phase": [{"index": [0, d.n - 1], "s": [0.0, 1.0]} for d in demos],
        },
        _demos=demos,
    )


def test_round_trip_ranges_and_poses(tmp_path, rng):
    demos = [_demo(n, rng) for n in (90, 120, 101)]
    doc = _doc(demos)
    out = tmp_path / "segments.json"
    write_segments(doc, out)
    data = json.loads(out.read_text())
    assert set(data) >= {"demos", "segments", "schema_version"}
    assert data["segments"][1]["ranges"][1] == [40, 80]
    back = read_segments(out, demos=demos)
    assert back.to_dict() == doc.to_dict()
    for k in range(3):
        for a, b in zip(back.segment_poses(k), doc.segment_poses(k), strict=True):
            np.testing.assert_array_equal(a, b)
    # phases interpolate the knots
    np.testing.assert_allclose(back.phase(1), np.linspace(0, 1, 120))
    # the segments cover every pose exactly once
    assert sum(P.shape[0] for k in range(3) for P in back.segment_poses(k)) == 90 + 120 + 101


def test_in_memory_demos_cannot_be_reloaded(tmp_path, rng):
    doc = _doc([_demo(50, rng)])
    write_segments(doc, tmp_path / "s.json")
    back = read_segments(tmp_path / "s.json")
    with pytest.raises(SegmentationError, match="in-memory data"):
        _ = back.demos


def test_pose_count_mismatch(tmp_path, rng):
    doc = _doc([_demo(50, rng), _demo(60, rng)])
    write_segments(doc, tmp_path / "s.json")
    with pytest.raises(SegmentationError, match="demo 1 .*has 61 poses but .* expects 60"):
        read_segments(tmp_path / "s.json", demos=[_demo(50, rng), _demo(61, rng)])


def test_invalid_documents(tmp_path, rng):
    p = tmp_path / "bad.json"
    p.write_text("{nope")
    with pytest.raises(InputFileError, match="bad.json: not JSON"):
        read_segments(p)
    with pytest.raises(InputFileError, match="no such file"):
        read_segments(tmp_path / "missing.json")
    d = _doc([_demo(50, rng)]).to_dict()
    d["segments"][1]["ranges"][0] = [17, 33]  # gap after segment 0
    p.write_text(json.dumps(d))
    with pytest.raises(SegmentationError, match="segment 1, demo 0: range \\[17, 33\\)"):
        read_segments(p)
    d = _doc([_demo(50, rng)]).to_dict()
    del d["segments"]
    p.write_text(json.dumps(d))
    with pytest.raises(SegmentationError, match="'segments'"):
        read_segments(p)


def test_segment_index_error(rng):
    doc = _doc([_demo(50, rng)])
    with pytest.raises(SegmentationError, match="segment 5 does not exist"):
        doc.segment_poses(5)
