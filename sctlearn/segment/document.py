"""The ``segments.json`` document: segment index ranges per demonstration plus provenance.

A :class:`SegmentDocument` is what ``sctlearn segment`` writes and what the fitting, KMP and
transfer stages read (thesis §6.3.2, Fig. 6.3.B). It holds, per segment, each demonstration's
sample index range (end exclusive) and times, the event that opened the segment, and enough
provenance (file path plus the load options) to reload the demonstrations. The format is
documented in ``docs/segment.md``.

Examples
--------
>>> doc = read_segments("segments.json")            # doctest: +SKIP
>>> [P.shape for P in doc.segment_poses(1)]         # doctest: +SKIP
[(412, 4, 4), (388, 4, 4), ...]
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import SegmentationError
from sctlearn.io.atomic import write_json
from sctlearn.io.demonstration import Demonstration
from sctlearn.textfiles import read_json

__all__ = [
    "SCHEMA_VERSION",
    "LOAD_OPTION_KEYS",
    "Segment",
    "Boundary",
    "SegmentDocument",
    "read_segments",
    "write_segments",
    "demo_record",
]

log = logging.getLogger(__name__)

#: Version of the ``segments.json`` layout; bumped on incompatible changes.
SCHEMA_VERSION = 1

#: Keys of a demo record that are passed back to :func:`sctlearn.io.load_demonstration`.
LOAD_OPTION_KEYS = (
    "pose_topic",
    "wrench_topic",
    "trigger_topic",
    "gripper_topic",
    "frame",
    "objects",
    "time_base",
    "rate",
    "columns",
    "format",
    "allow_truncated",
)

#: Loaders a demo record may name. A fixed table: a file never chooses which code is imported.
LOADERS = ("sctlearn.io", "memory")


@dataclass(frozen=True)
class Segment:
    """One segment: a phase of the task, present in every demonstration.

    Attributes
    ----------
    index : int
        Position of the segment in the task (0-based).
    event : str
        Signal of the boundary that opened it: ``"start"`` for the first segment, else e.g.
        ``"curvature"``, ``"orientation"``, ``"contact_on"``, ``"contact_off"``,
        ``"contact_change"``, ``"gripper_close"``, ``"gripper_open"``, ``"trigger"``,
        ``"hold"`` (the hand comes to rest: a hold phase) or ``"hold_end"`` (it moves again).
    ranges : list of (int, int)
        Per demonstration, sample indices ``[start, end)``.
    times : list of (float, float)
        Per demonstration, times (s) of the first and the last sample of the segment.
    """

    index: int
    event: str
    ranges: list[tuple[int, int]]
    times: list[tuple[float, float]]

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "event": self.event,
            "ranges": [[int(a), int(b)] for a, b in self.ranges],
            "times": [[float(a), float(b)] for a, b in self.times],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Segment:
        return cls(
            index=int(d["index"]),
            event=str(d["event"]),
            ranges=[(int(a), int(b)) for a, b in d["ranges"]],
            times=[(float(a), float(b)) for a, b in d["times"]],
        )


@dataclass(frozen=True)
class Boundary:
    """A boundary kept by the cross-demonstration consensus (§6.3.2).

    Attributes
    ----------
    signal : str
        Signal of the candidate that produced it (see :class:`Segment`).
    demo : int
        Demonstration whose candidate produced it (the strongest member).
    indices : list of int
        Per demonstration, the sample index where the next segment starts.
    times : list of float
        Per demonstration, the time (s) of that sample.
    phase : float
        Mean aligned phase ``s`` of the members, in [0, 1].
    members : list of dict
        The matched candidates, ``{"demo", "signal", "index", "time", "strength"}``.
    """

    signal: str
    demo: int
    indices: list[int]
    times: list[float]
    phase: float
    members: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "signal": self.signal,
            "demo": int(self.demo),
            "indices": [int(i) for i in self.indices],
            "times": [float(t) for t in self.times],
            "phase": float(self.phase),
            "members": list(self.members),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Boundary:
        return cls(
            signal=str(d["signal"]),
            demo=int(d["demo"]),
            indices=[int(i) for i in d["indices"]],
            times=[float(t) for t in d["times"]],
            phase=float(d["phase"]),
            members=list(d.get("members", [])),
        )


def demo_record(demo: Demonstration, **load_options: Any) -> dict[str, Any]:
    """The ``demos[i]`` record of a demonstration: path, size and the options to reload it.

    Parameters
    ----------
    demo : Demonstration
    **load_options
        Options it was loaded with (see :data:`LOAD_OPTION_KEYS`), plus optionally
        ``object`` (the object frame it was expressed in after loading), ``path`` (the file,
        when the demo's own path names an item inside it), ``loader`` (default
        ``"sctlearn.io"`` for a file, ``"memory"`` without a path) and ``item`` (index
        inside a multi-demonstration file).
    """
    rec: dict[str, Any] = {
        "path": demo.source.path,
        "n_poses": demo.n,
        "duration_s": demo.duration,
        "pose_frame": demo.frame,
        "has_wrench": demo.has_wrench,
    }
    if load_options.get("path"):
        rec["path"] = str(load_options.pop("path"))
    loader = load_options.pop("loader", None) or ("sctlearn.io" if rec["path"] else "memory")
    rec["loader"] = loader
    if "time_base" not in load_options:
        load_options["time_base"] = demo.source.time_base
    if "pose_topic" not in load_options and "pose" in demo.source.topics:
        load_options["pose_topic"] = demo.source.topics["pose"]
    if "wrench_topic" not in load_options and "wrench" in demo.source.topics:
        load_options["wrench_topic"] = demo.source.topics["wrench"]
    for key, value in load_options.items():
        if value is not None:
            rec[key] = value
    return rec


@dataclass
class SegmentDocument:
    """The content of ``segments.json``.

    Attributes
    ----------
    demo_records : list of dict
        One per demonstration: ``path``, ``n_poses``, ``duration_s``, ``pose_frame`` (frame
        the poses are expressed in), ``has_wrench``, ``loader`` and the load options.
    segments : list of Segment
    boundaries : list of Boundary
        The ``len(segments) - 1`` boundaries between consecutive segments.
    method : str
        ``curvature``, ``contact``, ``events`` or ``auto``.
    params : dict
        Segmentation parameters used (window, minimum length, thresholds).
    alignment : dict
        ``reference`` (medoid index), ``features``, ``costs`` (pairwise DTW cost matrix per
        aligned step), ``outliers`` and ``phase`` knots per demo (``{"index", "s"}``).
    explanation : dict, optional
        With ``segment_demonstrations(..., explain=True)`` (``sctlearn segment --explain``):
        every candidate of every demo, whether consensus kept or dropped it and why (stored
        as ``"explain"``; see ``docs/segment.md``).
    base_dir : Path, optional
        Directory the document was read from; relative demo paths are also tried there.
    """

    demo_records: list[dict[str, Any]]
    segments: list[Segment]
    boundaries: list[Boundary] = field(default_factory=list)
    method: str = "auto"
    params: dict[str, Any] = field(default_factory=dict)
    alignment: dict[str, Any] = field(default_factory=dict)
    explanation: dict[str, Any] | None = None
    base_dir: Path | None = None
    _demos: list[Demonstration] | None = field(default=None, repr=False)

    # ------------------------------------------------------------------ access
    @property
    def n_demos(self) -> int:
        return len(self.demo_records)

    @property
    def n_segments(self) -> int:
        return len(self.segments)

    @property
    def demos(self) -> list[Demonstration]:
        """The demonstrations, reloaded from their files on first access (then cached).

        Raises
        ------
        SegmentationError
            If a demo cannot be reloaded (in-memory data) or its sample count changed.
        """
        if self._demos is None:
            self._demos = [self._load(i) for i in range(self.n_demos)]
        return self._demos

    def with_demos(self, demos: list[Demonstration]) -> SegmentDocument:
        """A copy bound to already loaded demonstrations (checked against ``n_poses``)."""
        if len(demos) != self.n_demos:
            raise SegmentationError(
                f"segments document has {self.n_demos} demos, got {len(demos)} demonstrations"
            )
        for i, (rec, d) in enumerate(zip(self.demo_records, demos, strict=True)):
            _check_count(i, rec, d)
        return replace(self, _demos=list(demos))

    def relocated(self, out_dir: str | os.PathLike[str]) -> SegmentDocument:
        """A copy whose relative demo paths are relative to ``out_dir`` instead of the
        current directory, for a document written into ``out_dir`` (it then reloads its
        demos from wherever it is read: relative paths are tried from the current directory,
        then from the document's directory). Absolute and unresolvable paths are kept."""
        target = Path(out_dir).resolve()
        if target == Path.cwd().resolve():
            return self
        recs = []
        for rec in self.demo_records:
            rec = dict(rec)
            p = Path(rec["path"]) if rec.get("path") else None
            if p is not None and not p.is_absolute() and p.exists():
                try:
                    rec["path"] = Path(os.path.relpath(p.resolve(), target)).as_posix()
                except ValueError:  # another drive (Windows)
                    rec["path"] = str(p.resolve())
            recs.append(rec)
        return replace(self, demo_records=recs)

    def segment_poses(self, k: int) -> list[NDArray[np.float64]]:
        """Poses of segment ``k`` in every demonstration.

        Returns
        -------
        list of ndarray, shape (N_i, 4, 4)
            ``ee2frame`` poses (the frame of the demonstrations, see ``demos[i]["frame"]``).
        """
        seg = self._segment(k)
        return [d.poses[a:b] for d, (a, b) in zip(self.demos, seg.ranges, strict=True)]

    def segment_demos(self, k: int) -> list[Demonstration]:
        """Segment ``k`` of every demonstration as sliced :class:`Demonstration` objects."""
        seg = self._segment(k)
        return [d.slice(a, b) for d, (a, b) in zip(self.demos, seg.ranges, strict=True)]

    def phase(self, i: int) -> NDArray[np.float64]:
        """The aligned phase ``s`` in [0, 1] of every sample of demo ``i`` (shape ``(N_i,)``),
        interpolated from the stored knots (§7.3.1: DTW-aligned normalised time)."""
        knots = self.alignment.get("phase")
        n = int(self.demo_records[i]["n_poses"])
        if not knots:
            return np.linspace(0.0, 1.0, n)
        k = knots[i]
        return np.interp(np.arange(n), np.asarray(k["index"], float), np.asarray(k["s"], float))

    def _segment(self, k: int) -> Segment:
        if not -self.n_segments <= k < self.n_segments:
            raise SegmentationError(
                f"segment {k} does not exist (document has {self.n_segments} segments)"
            )
        return self.segments[k]

    def _load(self, i: int) -> Demonstration:
        rec = self.demo_records[i]
        loader = rec.get("loader", "sctlearn.io")
        if loader == "memory" or not rec.get("path"):
            raise SegmentationError(
                f"demo {i} was segmented from in-memory data and cannot be reloaded; "
                "use SegmentDocument.with_demos(demos)"
            )
        path = _resolve(rec["path"], self.base_dir)
        opts = {k: rec[k] for k in LOAD_OPTION_KEYS if k in rec}
        obj = rec.get("object")
        if loader == "sctlearn.io":
            from sctlearn.io import load_demonstration, load_demonstrations

            if obj:
                opts["object"] = obj
            if "item" in rec:  # one of several demonstrations in a table file
                opts.pop("object", None)
                demos = load_demonstrations([path], **opts)
                item = int(rec["item"])
                if not 0 <= item < len(demos):
                    raise SegmentationError(
                        f"demo {i}: {path} holds {len(demos)} demonstrations, no item {item}"
                    )
                demo = demos[item]
            else:
                demo = load_demonstration(path, **opts)
        else:
            raise SegmentationError(
                f"demo {i}: unknown loader {loader!r} (known: {', '.join(LOADERS)})"
            )
        target = obj or rec.get("pose_frame")
        if target and demo.frame != target:
            if target not in demo.objects:
                raise SegmentationError(
                    f"demo {i} ({path}): reloaded in frame {demo.frame!r}, but the segments "
                    f"were computed in {target!r}, which is not among its objects"
                )
            demo = demo.to_object_frame(target)
        _check_count(i, rec, demo)
        return demo

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready document (see ``docs/segment.md``)."""
        return {
            "schema_version": SCHEMA_VERSION,
            "method": self.method,
            "params": dict(self.params),
            "demos": [dict(r) for r in self.demo_records],
            "segments": [s.to_dict() for s in self.segments],
            "boundaries": [b.to_dict() for b in self.boundaries],
            "alignment": dict(self.alignment),
            **({"explain": self.explanation} if self.explanation is not None else {}),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, where: str = "segments") -> SegmentDocument:
        """Validate and build a document from its JSON form."""
        if not isinstance(d, dict):
            raise SegmentationError(f"{where}: expected a JSON object, got {type(d).__name__}")
        version = d.get("schema_version", SCHEMA_VERSION)
        if not isinstance(version, int) or version > SCHEMA_VERSION:
            raise SegmentationError(
                f"{where}: schema_version {version!r} is newer than supported ({SCHEMA_VERSION})"
            )
        for key in ("demos", "segments"):
            if not isinstance(d.get(key), list):
                raise SegmentationError(f"{where}: missing or invalid field {key!r}")
        records = d["demos"]
        for i, r in enumerate(records):
            if not isinstance(r, dict) or "n_poses" not in r or "path" not in r:
                raise SegmentationError(f"{where}: demos[{i}] needs 'path' and 'n_poses'")
            _check_record(r, f"{where}: demos[{i}]")
        for key in ("params", "alignment"):
            if not isinstance(d.get(key, {}), dict):
                raise SegmentationError(f"{where}: {key}: expected an object")
        try:
            segments = [Segment.from_dict(s) for s in d["segments"]]
            boundaries = [Boundary.from_dict(b) for b in d.get("boundaries", [])]
        except (KeyError, TypeError, ValueError) as exc:
            raise SegmentationError(f"{where}: invalid segment entry ({exc})") from None
        doc = cls(
            demo_records=[dict(r) for r in records],
            segments=segments,
            boundaries=boundaries,
            method=str(d.get("method", "auto")),
            params=dict(d.get("params", {})),
            alignment=dict(d.get("alignment", {})),
            explanation=d.get("explain"),
        )
        doc.validate(where)
        return doc

    def validate(self, where: str = "segments") -> None:
        """Check that the ranges of every demo partition its samples, in order.

        Raises
        ------
        SegmentationError
            Naming the segment and demo at fault.
        """
        n = [int(r["n_poses"]) for r in self.demo_records]
        prev_end = [0] * len(n)
        for k, seg in enumerate(self.segments):
            if len(seg.ranges) != len(n) or len(seg.times) != len(n):
                raise SegmentationError(
                    f"{where}: segment {k} has {len(seg.ranges)} ranges for {len(n)} demos"
                )
            for i, (a, b) in enumerate(seg.ranges):
                if a != prev_end[i] or not a < b <= n[i]:
                    raise SegmentationError(
                        f"{where}: segment {k}, demo {i}: range [{a}, {b}) does not continue "
                        f"at {prev_end[i]} within {n[i]} samples"
                    )
                prev_end[i] = b
        for i, (e, ni) in enumerate(zip(prev_end, n, strict=True)):
            if self.segments and e != ni:
                raise SegmentationError(f"{where}: demo {i}: segments end at {e}, not {ni}")


#: Types of the fields of a ``demos[i]`` record, checked before any is used (one path-qualified
#: error instead of a ``TypeError`` deep in a loader).
_RECORD_FIELDS: dict[str, tuple[type, ...]] = {
    "path": (str, type(None)),
    "pose_frame": (str, type(None)),
    "object": (str, type(None)),
    "loader": (str,),
    "pose_topic": (str,),
    "wrench_topic": (str,),
    "trigger_topic": (str,),
    "gripper_topic": (str,),
    "frame": (str,),
    "time_base": (str,),
    "format": (str,),
    "columns": (str, list),
    "objects": (list,),
    "allow_truncated": (bool,),
    "has_wrench": (bool,),
}

#: Largest resampling rate a record may ask for, Hz: what a pose sensor can deliver; a rate
#: far above it would allocate gigabytes of interpolated samples.
MAX_RATE_HZ = 10_000.0


def _check_record(r: dict[str, Any], where: str) -> None:
    """Types and ranges of a demo record's fields (``where`` prefixes every message)."""
    for key, types in _RECORD_FIELDS.items():
        if key in r and not isinstance(r[key], types):
            names = " or ".join("null" if t is type(None) else t.__name__ for t in types)
            raise SegmentationError(f"{where}.{key}: expected {names}, got {r[key]!r}"[:200])
    for key in ("objects", "columns"):
        if isinstance(r.get(key), list) and not all(isinstance(v, str) for v in r[key]):
            raise SegmentationError(f"{where}.{key}: expected a list of names")
    n = r["n_poses"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise SegmentationError(f"{where}.n_poses: expected a non-negative integer, got {n!r}")
    if "rate" in r:
        rate = r["rate"]
        ok = isinstance(rate, (int, float)) and not isinstance(rate, bool)
        if not (ok and math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
            raise SegmentationError(
                f"{where}.rate: expected a positive number of Hz up to {MAX_RATE_HZ:g}, "
                f"got {rate!r}"
            )
    if "item" in r and (isinstance(r["item"], bool) or not isinstance(r["item"], int)):
        raise SegmentationError(f"{where}.item: expected an integer, got {r['item']!r}")


def _check_count(i: int, rec: dict[str, Any], demo: Demonstration) -> None:
    if int(rec["n_poses"]) != demo.n:
        raise SegmentationError(
            f"demo {i} ({rec.get('path') or 'in memory'}): has {demo.n} poses but the "
            f"segments document expects {rec['n_poses']} (file or load options changed?)"
        )


def _resolve(path: str, base_dir: Path | None) -> str:
    p = Path(path)
    if p.is_absolute() or p.exists() or base_dir is None:
        return str(p)
    alt = base_dir / p
    return str(alt) if alt.exists() else str(p)


def write_segments(doc: SegmentDocument, path: str | os.PathLike[str]) -> None:
    """Atomically write ``doc`` to ``path`` as JSON."""
    write_json(path, doc.to_dict())


def read_segments(
    path: str | os.PathLike[str], demos: list[Demonstration] | None = None
) -> SegmentDocument:
    """Read a ``segments.json`` document.

    Parameters
    ----------
    path : path-like
    demos : list of Demonstration, optional
        Already loaded demonstrations to bind (else :attr:`SegmentDocument.demos` reloads
        them from the recorded paths and options on first access).

    Raises
    ------
    InputFileError
        If the file is missing or not JSON.
    SegmentationError
        If the content is not a valid segments document.
    """
    p = Path(path)
    data = read_json(p)  # UTF-8, bounded nesting, no NaN literals
    doc = SegmentDocument.from_dict(data, where=str(p))
    doc.base_dir = p.resolve().parent
    if demos is not None:
        doc = doc.with_demos(demos)
    return doc
