"""Segmentation of demonstrations into task phases (thesis §6.3.2).

DTW alignment (:mod:`~sctlearn.segment.align`), per-demo boundary candidates
(:mod:`~sctlearn.segment.candidates`: path curvature, contact edges, gripper / trigger
events; :mod:`~sctlearn.segment.orientation`: turns of the combined pose path of eq. 6.1;
:mod:`~sctlearn.segment.changepoints`: in-contact change points), cross-demo consensus
(:mod:`~sctlearn.segment.consensus`) and the ``segments.json`` document
(:mod:`~sctlearn.segment.document`) read by the fitting, KMP and transfer stages.
"""

from sctlearn.segment.align import Alignment, align
from sctlearn.segment.candidates import (
    Candidate,
    contact_candidates,
    curvature_candidates,
    event_candidates,
    wrench_informative,
)
from sctlearn.segment.changepoints import contact_change_candidates
from sctlearn.segment.document import (
    Boundary,
    Segment,
    SegmentDocument,
    demo_record,
    read_segments,
    write_segments,
)
from sctlearn.segment.orientation import orientation_candidates, pose_path
from sctlearn.segment.pipeline import METHODS, segment_demonstrations

__all__ = [
    "Alignment",
    "align",
    "Candidate",
    "contact_candidates",
    "curvature_candidates",
    "event_candidates",
    "orientation_candidates",
    "pose_path",
    "contact_change_candidates",
    "wrench_informative",
    "METHODS",
    "segment_demonstrations",
    "Boundary",
    "Segment",
    "SegmentDocument",
    "demo_record",
    "read_segments",
    "write_segments",
]
