"""Segmentation of a set of demonstrations into task phases (thesis §6.3.2, Fig. 6.3.B).

:func:`segment_demonstrations` runs the whole stage: input checks, DTW alignment onto a
common phase, per-demo candidates (curvature, orientation, contact, in-contact change points,
events), per-demo minimum segment length, cross-demo consensus, and builds the
:class:`~sctlearn.segment.document.SegmentDocument` written as ``segments.json``.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sctlearn import se3
from sctlearn.errors import DataWarning, SegmentationError, UninformativeWrenchWarning
from sctlearn.io.demonstration import Demonstration
from sctlearn.segment.align import align
from sctlearn.segment.candidates import (
    FAMILY,
    Candidate,
    contact_candidates,
    contact_state,
    curvature_candidates,
    enforce_min_length,
    event_candidates,
    wrench_informative,
)
from sctlearn.segment.changepoints import contact_change_candidates
from sctlearn.segment.consensus import Decision, consensus, single_demo_boundaries
from sctlearn.segment.document import Segment, SegmentDocument, demo_record
from sctlearn.segment.holds import add_holds
from sctlearn.segment.orientation import orientation_candidates

__all__ = ["METHODS", "segment_demonstrations", "detect_candidates"]

log = logging.getLogger(__name__)

#: Segmentation methods: which candidate signals are used (``auto``: all of them).
METHODS = ("curvature", "orientation", "contact", "contact_change", "events", "auto")

#: Signal groups of :func:`detect_candidates`, in the order ``auto`` runs them.
GROUPS = ("curvature", "orientation", "contact", "contact_change", "events")

#: Families (consensus) each group can produce.
GROUP_FAMILIES = {
    "curvature": {"turn"},
    "orientation": {"turn"},
    "contact": {"contact_on", "contact_off"},
    "contact_change": {"turn"},
    "events": {"gripper_close", "gripper_open", "trigger"},
}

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
    if method in ("contact", "contact_change"):
        missing = [_name(d, i) for i, d in enumerate(demos) if d.wrench is None]
        if missing:
            raise SegmentationError(
                f"{method} needs a wrench (force/torque) in every demonstration; "
                f"none in: {', '.join(missing)}",
                param="method",
            )
        if not any(wrench_informative(d)[0] for d in demos):
            raise SegmentationError(
                f"{method} finds nothing: the wrench is zero or constant in every demonstration "
                "(no contact information); use auto, curvature or orientation",
                param="method",
            )
    if method == "orientation" and not any(d.has_orientation for d in demos):
        raise SegmentationError(
            "orientation needs orientations; every demonstration is position-only (use curvature)",
            param="method",
        )
    if method == "events":
        if not any(_has_events(d) for d in demos):
            raise SegmentationError(
                "events needs a gripper that opens or closes, or trigger presses; "
                "none in any "
                f"demonstration ({', '.join(_name(d, i) for i, d in enumerate(demos))}); "
                "use auto",
                param="method",
            )


def _has_events(d: Demonstration) -> bool:
    """A trigger press, or a gripper whose opening changes (a constant one has no event)."""
    if len(d.triggers) > 0:
        return True
    if d.gripper is None or not np.size(d.gripper):
        return False
    lo, hi = float(np.min(d.gripper)), float(np.max(d.gripper))
    return hi - lo > 0.05 * max(abs(hi), abs(lo), 1e-9)


def detect_candidates(
    demo: Demonstration,
    demo_index: int,
    signals: Sequence[str],
    *,
    curvature_options: dict[str, Any] | None = None,
    contact_options: dict[str, Any] | None = None,
    orientation_options: dict[str, Any] | None = None,
    min_length: float = 0.5,
) -> list[Candidate]:
    """All candidates of one demo for the signal groups of :data:`GROUPS`.

    ``contact`` and ``contact_change`` share one contact state (:func:`contact_state` with
    ``contact_options``; gaps shorter than ``min_length`` are filled: one physical contact).
    ``orientation`` options default to the curvature's ``min_turn_deg``.
    """
    out: list[Candidate] = []
    copts = dict(contact_options or {})
    copts.setdefault("min_gap", min_length)
    if "curvature" in signals:
        out += curvature_candidates(demo, demo_index, **(curvature_options or {}))
    if "orientation" in signals:
        oopts = dict(orientation_options or {})
        if curvature_options and "min_turn_deg" in curvature_options:
            oopts.setdefault("min_turn_deg", curvature_options["min_turn_deg"])
        out += orientation_candidates(demo, demo_index, **oopts)
    if "contact" in signals:
        out += contact_candidates(demo, demo_index, **copts)
    if "contact_change" in signals:
        state = contact_state(demo, **copts)[0]
        turn = (curvature_options or {}).get("min_turn_deg", 20.0)
        out += contact_change_candidates(
            demo, demo_index, min_length=min_length, min_turn_deg=turn, state=state
        )
    if "events" in signals:
        out += event_candidates(demo, demo_index)
    return out


def _demo_groups(
    demos: Sequence[Demonstration], method: str
) -> tuple[list[list[str]], dict[int, str]]:
    """Per demo, the signal groups to run; and per demo, why contact signals are off."""
    wanted = list(GROUPS) if method == "auto" else [method]
    groups: list[list[str]] = []
    off: dict[int, str] = {}
    for i, d in enumerate(demos):
        g = list(wanted)
        ok, why = wrench_informative(d)
        if not ok:
            off[i] = why
            g = [x for x in g if x not in ("contact", "contact_change")]
        if not d.has_orientation:
            g = [x for x in g if x != "orientation"]
        if not _has_events(d):
            g = [x for x in g if x != "events"]
        groups.append(g)
    return groups, off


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
    orientation_options: dict[str, Any] | None = None,
    explain: bool = False,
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
    method : {"curvature", "orientation", "contact", "contact_change", "events", "auto"}
        Candidate signals: sharp turns of the path, turns of the combined pose path
        (eq. 6.1; rotations), contact-force edges, in-contact change points of the force /
        motion direction, gripper / trigger events, or all of them (``auto``: per demo, every
        signal its data supports — no contact signals for a missing, zero or constant
        wrench, see ``params["signals_per_demo"]``).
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
        :func:`~sctlearn.segment.candidates.contact_state` (``min_turn_deg`` also sets the
        orientation and in-contact turn thresholds).
    orientation_options : dict, optional
        Keyword arguments of :func:`~sctlearn.segment.orientation.orientation_candidates`.
    explain : bool
        Record every candidate of every demo and why the consensus kept or dropped it in
        ``doc.explanation`` (``"explain"`` in the JSON; docs/segment.md §3).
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
        ``contact`` / ``contact_change`` without wrench or with a zero / constant wrench in
        every demo, ``orientation`` on position-only demos, ``events`` without a gripper
        that opens or closes or a trigger press (the demos are named).

    Warns
    -----
    DataWarning
        A single demo (consensus off), a demo unrelated to the others (DTW outlier), or
        ``auto`` skipping contact because some demos lack a wrench.
    UninformativeWrenchWarning
        A demo whose wrench is zero, constant or held (named): its contact signals are off.
    """
    demos = list(demos)
    _check_inputs(demos, method, min_length)
    h = len(demos)
    if records is not None and len(records) != h:
        raise SegmentationError(f"{len(records)} demo records for {h} demonstrations")

    groups, off = _demo_groups(demos, method)
    for i, why in off.items():
        if why != "no wrench" or method in ("contact", "contact_change"):
            warnings.warn(
                f"{_name(demos[i], i)}: wrench is {why} (no contact information); contact "
                "signals are off for this demo",
                UninformativeWrenchWarning,
                stacklevel=2,
            )
    if method == "auto":
        lacking = [_name(demos[i], i) for i, why in off.items() if why == "no wrench"]
        if lacking and len(lacking) < h:
            warnings.warn(
                f"contact candidates skipped: no wrench in {', '.join(lacking)}",
                DataWarning,
                stacklevel=2,
            )
    signals = [g for g in GROUPS if any(g in gr for gr in groups)]
    if method != "auto":
        signals = [method]
    if features is None:
        features = _default_features(demos, groups, contact_options, min_length)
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
    early: list[list[tuple[Candidate, str]]] = []
    for i, d in enumerate(demos):
        c = detect_candidates(
            d,
            i,
            groups[i],
            curvature_options=curvature_options,
            contact_options=contact_options,
            orientation_options=orientation_options,
            min_length=min_length,
        )
        dropped: list[tuple[Candidate, str]] = []
        cands.append(enforce_min_length(c, d.t, min_length, dropped))
        early.append(dropped)
        if progress is not None:
            progress("candidates", i + 1, h)
    times = [d.t for d in demos]
    available = [set().union(*(GROUP_FAMILIES[g] for g in gr)) if gr else set() for gr in groups]
    decisions: list[list[Decision]] = []
    if h == 1:
        boundaries = single_demo_boundaries(cands[0], al.phase[0], demos[0].t)
        decisions = [[Decision(c, float(al.phase[0][c.index])) for c in cands[0]]]
        for dd in decisions[0]:
            dd.status, dd.reason = "kept", "single demonstration: every candidate is kept"
    else:
        boundaries = consensus(
            cands,
            al.phase,
            times,
            window=win_phase,
            min_length=min_length,
            available=available,
            decisions=decisions,
        )
        if method == "auto":
            boundaries = add_holds(
                demos,
                boundaries,
                al.phase,
                reference=al.reference,
                window=win_phase,
                min_length=min_length,
                decisions=decisions,
            )
    explanation = None
    if explain:
        explanation = _explanation(demos, groups, off, early, decisions, boundaries, al.phase)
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
        "orientation_options": dict(orientation_options or {}),
        "signals_per_demo": [list(g) for g in groups],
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
        explanation=explanation,
        _demos=demos,
    )
    doc.validate("segmentation result")
    return doc


def _default_features(
    demos: Sequence[Demonstration],
    groups: Sequence[Sequence[str]],
    contact_options: dict[str, Any] | None,
    min_length: float,
) -> tuple[str, ...]:
    """DTW features: position; orientation when orientation candidates run on demos that
    rotate (a pure rotation is invisible to position DTW); wrench when every demo is in
    contact at some point (contact phases then align on the force too)."""
    feats = ["position"]
    if all("orientation" in g for g in groups):
        turned = [
            float(np.max(se3.relative_angle(d.poses[:1, :3, :3], d.poses[:, :3, :3])))
            for d in demos
        ]
        if min(turned) > np.deg2rad(20.0):
            feats.append("orientation")
    if all(("contact" in g or "contact_change" in g) for g in groups):
        copts = dict(contact_options or {})
        copts.setdefault("min_gap", min_length)
        if all(contact_state(d, **copts)[0].any() for d in demos):
            feats.append("wrench")
    return tuple(feats)


def _explanation(
    demos: Sequence[Demonstration],
    groups: Sequence[Sequence[str]],
    off: dict[int, str],
    early: Sequence[Sequence[tuple[Candidate, str]]],
    decisions: Sequence[Sequence[Decision]],
    boundaries: Sequence[Any],
    phase: Sequence[Any],
) -> dict[str, Any]:
    """Every candidate of every demo, kept or dropped and why (``--explain``)."""
    where = {}
    for k, b in enumerate(boundaries):
        for m in b.members:
            where[(m["demo"], m["index"], m["signal"])] = k
    per_demo = []
    for i, d in enumerate(demos):
        rows = []
        for c, why in early[i]:
            r = c.to_dict()
            r.update(phase=round(float(phase[i][c.index]), 6), status="dropped", reason=why)
            rows.append(r)
        for dd in decisions[i] if i < len(decisions) else []:
            r = dd.to_dict()
            k = where.get((i, dd.candidate.index, dd.candidate.signal))
            if r["status"] == "kept" and k is not None:
                r["boundary"] = k
                r["reason"] = f"boundary {k}: " + (
                    "a rest every demo shares, median length ≥ the minimum length (hold)"
                    if FAMILY[dd.candidate.signal] == "hold"
                    else "a matching candidate in every demo"
                )
            rows.append(r)
        rows.sort(key=lambda r: r["index"])
        per_demo.append(
            {
                "demo": i,
                "path": d.source.path,
                "signals": list(groups[i]),
                "signals_off": off.get(i, ""),
                "candidates": rows,
            }
        )
    return {"families": dict(FAMILY), "demos": per_demo}
