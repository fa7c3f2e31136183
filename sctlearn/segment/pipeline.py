"""Segmentation of a set of demonstrations into task phases (thesis §6.3.2, Fig. 6.3.B).

:func:`segment_demonstrations` runs the whole stage: input checks, DTW alignment onto a
common phase, per-demo candidates (curvature, contact, events), per-demo minimum segment
length, cross-demo consensus, and builds the :class:`~sctlearn.segment.document.SegmentDocument`
written as ``segments.json``.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from sctlearn.errors import DataWarning, SegmentationError
from sctlearn.io.demonstration import Demonstration
from sctlearn.segment.align import align
from sctlearn.segment.candidates import (
    Candidate,
    contact_candidates,
    curvature_candidates,
    enforce_min_length,
    event_candidates,
)
from sctlearn.segment.consensus import consensus, single_demo_boundaries
from sctlearn.segment.document import Segment, SegmentDocument, demo_record

__all__ = ["METHODS", "segment_demonstrations", "detect_candidates"]

log = logging.getLogger(__name__)

#: Segmentation methods: which candidate signals are used.
METHODS = ("curvature", "contact", "events", "auto")

#: Default consensus window, as a fraction of the reference demo's duration.
DEFAULT_WINDOW_FRACTION = 0.10


def _name(d: Demonstration, i: int) -> str:
    return f"demo {i} ({d.source.path})" if d.source.path else f"demo {i}"


def _check_inputs(demos: Sequence[Demonstration], method: str, min_length: float) -> None:
    if method not in METHODS:
        raise SegmentationError(f"unknown method {method!r} (choose from {', '.join(METHODS)})")
    if not demos:
        raise SegmentationError("no demonstrations to segment")
    if not min_length > 0:
        raise SegmentationError(f"min_length must be positive, got {min_length}")
    frames = {d.frame for d in demos}
    if len(frames) > 1:
        parts = ", ".join(f"{_name(d, i)} in {d.frame!r}" for i, d in enumerate(demos))
        raise SegmentationError(
            f"demonstrations are in different frames ({parts}); express them all in one "
            "object frame (--object NAME)"
        )
    short = [
        f"{_name(d, i)}: {d.duration:.3g} s"
        for i, d in enumerate(demos)
        if d.duration < 2 * min_length
    ]
    if short:
        raise SegmentationError(
            f"demonstrations shorter than two minimum segment lengths (2 x {min_length:g} s): "
            + ", ".join(short)
        )
    if method == "contact":
        missing = [_name(d, i) for i, d in enumerate(demos) if d.wrench is None]
        if missing:
            raise SegmentationError(
                "--method contact needs a wrench (force/torque) in every demonstration; "
                f"none in: {', '.join(missing)}"
            )


def detect_candidates(
    demo: Demonstration,
    demo_index: int,
    signals: Sequence[str],
    *,
    curvature_options: dict[str, Any] | None = None,
    contact_options: dict[str, Any] | None = None,
) -> list[Candidate]:
    """All candidates of one demo for the signal groups ``curvature``, ``contact``, ``events``."""
    out: list[Candidate] = []
    if "curvature" in signals:
        out += curvature_candidates(demo, demo_index, **(curvature_options or {}))
    if "contact" in signals:
        out += contact_candidates(demo, demo_index, **(contact_options or {}))
    if "events" in signals:
        out += event_candidates(demo, demo_index)
    return out


def segment_demonstrations(
    demos: Sequence[Demonstration],
    *,
    method: str = "auto",
    min_length: float = 0.5,
    window: float | None = None,
    features: Sequence[str] | None = None,
    records: Sequence[dict[str, Any]] | None = None,
    curvature_options: dict[str, Any] | None = None,
    contact_options: dict[str, Any] | None = None,
    max_samples: int = 300,
    sakoe_chiba_radius: float | None = None,
    backend: str = "numpy",
    progress: Callable[[str, int, int], None] | None = None,
) -> SegmentDocument:
    """Segment demonstrations of one task into phases common to all of them (§6.3.2).

    Parameters
    ----------
    demos : sequence of Demonstration
        H ≥ 1 demonstrations of one task, all in the same frame (ideally the object's).
    method : {"curvature", "contact", "events", "auto"}
        Candidate signals: sharp turns of the path, contact-force edges, gripper / trigger
        events, or all of them (``auto``; contact only if every demo has a wrench).
    min_length : float
        Minimum segment duration (s) in every demo, default 0.5 s.
    window : float, optional
        Consensus window (s of the reference demo): corresponding candidates must lie within
        this after alignment. Default: 10 % of the reference duration.
    features : sequence of str, optional
        DTW features (``position``, ``orientation``, ``wrench``). Default: position, plus
        wrench when contact candidates are used (contact phases then align on the force
        too, which matters for repetitive motions such as wiping).
    records : sequence of dict, optional
        Per demo, the load options to store (see :func:`~sctlearn.segment.document.demo_record`).
    curvature_options, contact_options : dict, optional
        Keyword arguments of :func:`~sctlearn.segment.candidates.curvature_candidates` and
        :func:`~sctlearn.segment.candidates.contact_state`.
    max_samples, sakoe_chiba_radius, backend
        DTW settings (see :func:`~sctlearn.segment.align.align`).
    progress : callable, optional
        ``progress(stage, done, total)``.

    Returns
    -------
    SegmentDocument
        Bound to ``demos``; ``boundaries`` record the signal and demo that produced each.

    Raises
    ------
    SegmentationError
        Unknown method, demos in different frames, demos shorter than ``2 · min_length``,
        ``contact`` without wrench (the demos are named).

    Warns
    -----
    DataWarning
        A single demo (consensus off), a demo unrelated to the others (DTW outlier), or
        ``auto`` skipping contact because some demos lack a wrench.
    """
    demos = list(demos)
    _check_inputs(demos, method, min_length)
    h = len(demos)
    if records is not None and len(records) != h:
        raise SegmentationError(f"{len(records)} demo records for {h} demonstrations")

    signals: list[str]
    if method == "auto":
        signals = ["curvature", "events"]
        lacking = [_name(d, i) for i, d in enumerate(demos) if d.wrench is None]
        if not lacking:
            signals.insert(1, "contact")
        elif len(lacking) < h:
            warnings.warn(
                f"contact candidates skipped: no wrench in {', '.join(lacking)}",
                DataWarning,
                stacklevel=2,
            )
    else:
        signals = [method]
    if features is None:
        features = ("position", "wrench") if "contact" in signals else ("position",)
    if h == 1:
        warnings.warn(
            "only one demonstration: consensus is off, every candidate becomes a boundary "
            "(record 5-10 demonstrations for a robust segmentation)",
            DataWarning,
            stacklevel=2,
        )

    def on_dtw(done: int, total: int) -> None:
        if progress is not None:
            progress("aligning (DTW)", done, total)

    with warnings.catch_warnings():
        warnings.simplefilter("always", DataWarning)
        al = align(
            demos,
            features=features,
            max_samples=max_samples,
            sakoe_chiba_radius=sakoe_chiba_radius,
            backend=backend,
            callback=on_dtw,
        )
    ref = demos[al.reference]
    win_s = window if window is not None else DEFAULT_WINDOW_FRACTION * ref.duration
    if not win_s > 0:
        raise SegmentationError(f"window must be positive, got {win_s}")
    win_phase = win_s / ref.duration

    cands = []
    for i, d in enumerate(demos):
        c = detect_candidates(
            d, i, signals, curvature_options=curvature_options, contact_options=contact_options
        )
        cands.append(enforce_min_length(c, d.t, min_length))
        if progress is not None:
            progress("candidates", i + 1, h)
    times = [d.t for d in demos]
    if h == 1:
        boundaries = single_demo_boundaries(cands[0], al.phase[0], demos[0].t)
    else:
        boundaries = consensus(cands, al.phase, times, window=win_phase, min_length=min_length)
    if not boundaries:
        counts = ", ".join(str(len(c)) for c in cands)
        warnings.warn(
            f"no boundary found (candidates per demo: {counts}); the result is one segment. "
            + (
                "Try a larger --window, a smaller --min-length or another --method"
                if any(cands)
                else f"No {'/'.join(signals)} candidates at all: try another --method"
            ),
            DataWarning,
            stacklevel=2,
        )
    log.info(
        "%d candidates -> %d boundaries (window %.3g s)",
        sum(len(c) for c in cands),
        len(boundaries),
        win_s,
    )

    cuts = [[0] + [b.indices[i] for b in boundaries] + [d.n] for i, d in enumerate(demos)]
    segments = []
    for k in range(len(boundaries) + 1):
        ranges = [(c[k], c[k + 1]) for c in cuts]
        segments.append(
            Segment(
                index=k,
                event="start" if k == 0 else boundaries[k - 1].signal,
                ranges=ranges,
                times=[
                    (float(d.t[a]), float(d.t[b - 1]))
                    for d, (a, b) in zip(demos, ranges, strict=True)
                ],
            )
        )
    recs = [
        demo_record(d, **dict(records[i] if records is not None else {}))
        for i, d in enumerate(demos)
    ]
    params = {
        "min_length": min_length,
        "window_s": win_s,
        "window_phase": win_phase,
        "signals": signals,
        "consensus": h > 1,
        "n_candidates": [len(c) for c in cands],
        "curvature_options": dict(curvature_options or {}),
        "contact_options": dict(contact_options or {}),
        "features": list(features),
        "max_samples": max_samples,
        "sakoe_chiba_radius": sakoe_chiba_radius,
    }
    doc = SegmentDocument(
        demo_records=recs,
        segments=segments,
        boundaries=boundaries,
        method=method,
        params=params,
        alignment=al.to_dict(),
        _demos=demos,
    )
    doc.validate("segmentation result")
    return doc
