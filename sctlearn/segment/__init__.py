"""Segmentation of demonstrations into task phases (thesis §6.3.2).

DTW alignment (:mod:`~sctlearn.segment.align`), per-demo boundary candidates
(:mod:`~sctlearn.segment.candidates`), cross-demo consensus
(:mod:`~sctlearn.segment.consensus`) and the ``segments.json`` document
(:mod:`~sctlearn.segment.document`) read by the fitting, KMP and transfer stages.
"""

from sctlearn.segment.document import (
    Boundary,
    Segment,
    SegmentDocument,
    demo_record,
    read_segments,
    write_segments,
)

__all__ = [
    "Boundary",
    "Segment",
    "SegmentDocument",
    "demo_record",
    "read_segments",
    "write_segments",
]
