"""Segments + fits (+ transferred states) → an SCT skill file (thesis §6.3.4, §6.4).

:func:`build_skill` makes one state per segment:

* **constraint** — the chosen fitted model (``--select``; default: the fit's suggested
  *volume* for the first segment, the free-space approach of §6.4.1, and the suggested
  *surface* for the others), written as ``explicit_model`` with ``reference: target`` and
  the fitted parameters in the segments' object frame, so the skill follows any instance of
  the object class; position-only models (Line, Plane, ArcCircle, volumes) get a DoF fix of
  the demonstrated orientation (relative to the object) when it varies by less than 20°;
* **input mapping** — translational, scaled by the demonstrated speed (p95 / ``k_trans``,
  within [0.2, 1]);
* **parameters** — ``EE_config`` from the gripper (closed → the object's ``grasp`` config,
  open → ``pre_grasp``), ``torque_safety_level: high`` where the demos pushed > 20 N;
* **transferred states** (``--transfer "1=open_drawer.approach"``) are copied from the library
  with their parameters, input mappings and constraints (and the transitions among the
  transferred states);
* **transitions** from what opened the next segment in the demos: a contact or gripper-close
  event with a force change of ≥ 10 N → a wrench predicate in the object frame, relative to
  the state's start, at half the observed change (≥ 6.5 N: two readings of the ±3 N noise
  differ by up to 6 N); a trigger or gripper-open (the person lets go when satisfied) →
  ``trigger: true``; after the release, the demos' median segment duration (``timeout``);
  otherwise the distance to the next segment's first poses (radius 2× their spread over the
  demos, within [1.5, 3] cm); the last state exits on the trigger.

Demos that **carry their object** (a pour: the hand holds the bottle from the first sample; see
:func:`_held_object`) get a held entity ``grasped`` and the object it is brought to (found in
the world file) as ``target``, every number in that receiver's frame; a turn of the held object
becomes an AxialRotation of its tip with a Box range, and a pause or the turn back on the same
arc continues that state (docs/transfer.md "Demos that carry their object").

The YAML carries comments on where each number came from; it is validated before writing.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import ArgumentError, FitError, InputFileError, SkillError
from sctlearn.fit.document import check_fits_document
from sctlearn.fit.kmp_volume import KMP
from sctlearn.sct import ObjectDatabase, Skill, load_skill
from sctlearn.sct.validate import check_skill

__all__ = ["BuiltSkill", "build_skill", "parse_select", "parse_transfer"]

#: Surfaces/volumes that constrain orientation themselves (no extra DoF fix).
ORIENTED_MODELS = ("Prismatic", "Planar", "AxialRotation")
#: Lowest wrench threshold (N): above the simulated ±3 N sensor noise (two readings differ
#: by up to 6 N).
MIN_FORCE_THRESHOLD = 6.5
#: Force change (N) at a boundary that makes a wrench transition (one the threshold can sit
#: under); below: distance.
MIN_FORCE_EVENT = MIN_FORCE_THRESHOLD
#: Fraction of the observed force change at which the wrench predicate fires.
FORCE_MARGIN = 0.5
#: Orientation spread (rad) below which a position-only model gets an orientation DoF fix.
MAX_ORIENTATION_SPREAD = math.radians(20.0)
#: Extra range at both ends of the demonstrated extent of Line / Prismatic models.
RANGE_MARGIN = 0.15
#: Room (m) a learned constraint leaves around the demonstrated motion for the perception
#: error: the robot sees the object ~1 cm (σ) off its true pose, the demos saw it exactly.
PERCEPTION_MARGIN = 0.02
#: A free-space volume led from the hand's start reaches this many times the farthest
#: demonstrated start from its entry (another instance of the task may start farther away).
START_REACH = 2.0
#: Contact force (N, p95 of |f|) above which a state asks for the high torque level.
HIGH_FORCE = 20.0
#: The demos carry their object when every one starts with the hand within this (m,
#: horizontally) and this angle (rad) of the object's grasp frame (see :func:`_held_object`).
HELD_GRASP_OFFSET = 0.02
HELD_GRASP_ANGLE = math.radians(15.0)
#: The receiver of a carried object: the world object whose tip_frame the held tip comes
#: closest to, at most this far (m).
RECEIVER_RANGE = 0.1
#: A pause in a held object's turn (a segment opened by ``hold`` / ``hold_end``) continues the
#: turn's state when its tip poses lie within this mean Dist (m + α·rad) of its arc, or within
#: twice the turn's own mean Dist from it.
CONTINUE_TOLERANCE = 0.01

#: Events whose boundary may be a force threshold (contact_off: the force falls; a distance).
_EVENTS_FORCE = ("contact_on", "gripper_close", "contact_off")
#: Boundaries found from the path's shape alone (curvature, a turn of the hand).
_EVENTS_GEOMETRIC = ("curvature", "orientation")
#: Events after which the hand touches the object: where the hand is when the state starts
#: tells where the object really is, better than the perceived object pose.
_EVENTS_CONTACT = ("contact_on", "gripper_close")
#: Boundaries where the motion paused or resumed (nothing touched, nothing let go).
_EVENTS_PAUSE = ("hold", "hold_end")


@dataclass
class BuiltSkill:
    """A built skill file.

    Attributes
    ----------
    text : str
        The YAML with provenance comments.
    data : dict
        The same content as a mapping.
    skill : Skill
        The validated, loaded skill.
    states : list of str
        State names, one per segment.
    warnings : list of str
        Validation warnings.
    files : dict
        Files the skill names, to be copied beside it: name → source path (the ``*.kmp.npz``
        of ``--select K=KMP``).
    """

    text: str
    data: dict[str, Any]
    skill: Skill
    states: list[str]
    warnings: list[str] = field(default_factory=list)
    files: dict[str, Path] = field(default_factory=dict)

    def write(self, path: str | Path) -> list[Path]:
        """Write the skill and copy its :attr:`files` beside it, all or nothing (one output
        group). Returns the paths written."""
        from sctlearn.io.atomic import atomic_path, output_group, write_text

        path = Path(path)
        written = [path]
        with output_group():
            write_text(path, self.text)
            for name, src in self.files.items():
                with atomic_path(path.parent / name) as tmp:
                    shutil.copyfile(src, tmp)
                written.append(path.parent / name)
        return written


def _numbered(text: str | None, n: int, what: str) -> dict[int, str]:
    out: dict[int, str] = {}
    if not text:
        return out
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        m = re.fullmatch(r"(\d+)\s*=\s*(\S+)", part)
        if not m:
            raise ArgumentError(f"{what} {part!r}: expected SEGMENT=VALUE, e.g. '1=Cone'")
        k = int(m.group(1))
        if not 1 <= k <= n:
            raise ArgumentError(f"{what} {part!r}: there is no segment {k} (segments are 1..{n})")
        if k in out:
            raise ArgumentError(f"{what}: segment {k} is given twice")
        out[k] = m.group(2)
    return out


def parse_select(text: str | None, fits: dict[str, Any]) -> dict[int, str | None]:
    """``"1=Cone,2=Line,3=none"`` → {1: "Cone", 2: "Line", 3: None}, checked against the fits.

    Raises
    ------
    ArgumentError
        On a bad item or a segment number that does not exist.
    FitError
        When the fit table has no fit of the selected model for that segment.
    """
    segs = fits["segments"]
    out: dict[int, str | None] = {}
    for k, model in _numbered(text, len(segs), "--select").items():
        if model.lower() == "none":
            out[k] = None
            continue
        row = segs[k - 1]
        names = [r["model"] for r in (*row.get("surfaces", []), *row.get("volumes", []))]
        if model not in names:
            raise FitError(
                f"--select {k}={model}: the fit table has no {model} for segment {k} "
                f"(fitted: {', '.join(names) or 'none'})"
            )
        out[k] = model
    return out


def parse_transfer(
    text: str | None, n_segments: int, odb: ObjectDatabase | None = None
) -> dict[int, tuple[Skill, str]]:
    """``"3=open_drawer.push_down"`` → {3: (skill, "push_down")}; skills load from the library,
    or from a file with ``"3=learned.yaml:segment_3"``.

    Raises
    ------
    ArgumentError
        On a bad item, an unknown segment number or a state the skill does not have.
    SkillError
        When the skill cannot be loaded.
    """
    out: dict[int, tuple[Skill, str]] = {}
    cache: dict[str, Skill] = {}
    for k, ref in _numbered(text, n_segments, "--transfer").items():
        if ":" in ref:  # a skill file: path/to/skill.yaml:state
            name, state = ref.rsplit(":", 1)
        elif "." in ref:
            name, state = ref.split(".", 1)
        else:
            raise ArgumentError(
                f"{k}={ref}: expected SKILL.STATE or FILE.yaml:STATE", param="transfer"
            )
        if name not in cache:
            cache[name] = load_skill(name, odb)
        sk = cache[name]
        if state not in sk.states:
            raise ArgumentError(
                f"--transfer {k}={ref}: skill {sk.name!r} has no state {state!r} "
                f"(states: {', '.join(sk.states)})"
            )
        out[k] = (sk, state)
    return out


# --------------------------------------------------------------------------- statistics


#: How ``Skill.to_dict`` spells infinite range bounds (JSON has no infinity).
_INF_TEXT = {".inf": math.inf, "-.inf": -math.inf}


def _round(x: Any, nd: int = 4) -> Any:
    """Floats rounded to ``nd`` decimals (infinite bounds as floats, so YAML writes .inf)."""
    if isinstance(x, dict):
        return {k: _round(v, nd) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v, nd) for v in x]
    if isinstance(x, str) and x in _INF_TEXT:
        return _INF_TEXT[x]
    if isinstance(x, float):
        if math.isinf(x):
            return x
        return round(x, nd) + 0.0
    return x


def _mean_rotation(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Chordal L2 mean of rotations (N, 3, 3)."""
    U, _, Vt = np.linalg.svd(R.sum(axis=0))
    M = U @ Vt
    if np.linalg.det(M) < 0:
        U[:, -1] *= -1
        M = U @ Vt
    return M


@dataclass
class _SegStats:
    index: int
    event: str
    poses: list[NDArray[np.float64]]
    wrench: list[NDArray[np.float64] | None]
    gripper: list[NDArray[np.float64] | None]
    gripper_open: float | None
    times: list[NDArray[np.float64]]

    @property
    def all_poses(self) -> NDArray[np.float64]:
        return np.concatenate(self.poses)

    def first_position(self) -> NDArray[np.float64]:
        """Mean position (3,) of the hand at the segment's start over the demos, m."""
        return np.mean([P[0, :3, 3] for P in self.poses if len(P)], axis=0)

    def orientation_spread(self) -> tuple[NDArray[np.float64], float]:
        """Chordal mean (3, 3) of the hand's orientations and the largest angle (rad) of one
        from it."""
        R = self.all_poses[:, :3, :3]
        M = _mean_rotation(R)
        return M, float(np.max(se3.relative_angle(R, M[None])))

    def speed_p95(self, window: float = 0.2) -> float:
        """p95 of the hand speed (m/s) over ``window``-second chords (sensor noise averaged)."""
        v = []
        for P, t in zip(self.poses, self.times, strict=True):
            if len(P) < 2:
                continue
            dt = float(np.median(np.diff(t)))
            w = int(max(1, min(len(P) - 1, round(window / max(dt, 1e-9)))))
            dp = np.linalg.norm(P[w:, :3, 3] - P[:-w, :3, 3], axis=1)
            v.append(dp / np.maximum(t[w:] - t[:-w], 1e-9))
        return float(np.percentile(np.concatenate(v), 95)) if v else 0.0

    def duration(self) -> float:
        """Median duration of the segment over the demos, s."""
        return float(np.median([t[-1] - t[0] for t in self.times if len(t)]))

    def gripper_closed(self) -> bool | None:
        g = [x for x in self.gripper if x is not None and len(x)]
        if not g or self.gripper_open is None or self.gripper_open <= 0:
            return None
        return bool(np.median(np.concatenate(g)) < 0.5 * self.gripper_open)

    def touches(self) -> bool:
        """The hand is on the object in this segment: a contact or a grasp opened it, or the
        hand holds the object throughout (it moves with the object, wherever that is)."""
        return self.event in _EVENTS_CONTACT or bool(self.gripper_closed())

    def force_p95(self) -> float | None:
        w = [x for x in self.wrench if x is not None and len(x)]
        if not w:
            return None
        return float(np.percentile(np.linalg.norm(np.concatenate(w)[:, :3], axis=1), 95))


def _stats(doc: Any) -> list[_SegStats]:
    demos = doc.demos
    g_open = None
    gs = [d.gripper for d in demos if getattr(d, "gripper", None) is not None]
    if gs:
        g_open = float(max(np.max(g) for g in gs))
    out = []
    for k, seg in enumerate(doc.segments):
        P, W, G, T = [], [], [], []
        for d, (a, b) in zip(demos, seg.ranges, strict=True):
            P.append(d.poses[a:b])
            T.append(d.t[a:b])
            W.append(None if d.wrench is None else d.wrench[a:b])
            G.append(None if getattr(d, "gripper", None) is None else d.gripper[a:b])
        out.append(_SegStats(k, seg.event, P, W, G, g_open, T))
    return out


def _force_change(cur: _SegStats, nxt: _SegStats, n_avg: int = 15) -> NDArray[np.float64] | None:
    """Mean over demos of the force change (N, object frame) from this segment's start to the
    next one's (medians over their first ``n_avg`` samples: the contact level, not the edge)."""
    d = []
    for w0, w1 in zip(cur.wrench, nxt.wrench, strict=True):
        if w0 is None or w1 is None or not len(w0) or not len(w1):
            return None
        d.append(np.median(w1[:n_avg, :3], axis=0) - np.median(w0[:n_avg, :3], axis=0))
    return np.mean(d, axis=0)


# --------------------------------------------------------------------------- pieces


def _default_model(st: _SegStats, row: dict[str, Any]) -> str | None:
    """The fit's suggested *surface* for a segment in contact with the object (opened by a
    contact or a grasp, or holding it: the motion follows the object), its suggested *volume*
    for a segment in free space (the approach of §6.4.1, the retreat after letting go: room
    to steer)."""
    sug = row.get("suggested") or {}
    first, second = ("surface", "volume") if st.touches() else ("volume", "surface")
    return sug.get(first) or sug.get(second)


def _fit_row(row: dict[str, Any], model: str) -> dict[str, Any]:
    for r in (*row.get("surfaces", []), *row.get("volumes", [])):
        if r["model"] == model:
            return r
    raise FitError(f"segment {row['index'] + 1}: the fit table has no {model}")


def _unit(v: Any) -> NDArray[np.float64]:
    d = np.asarray(v, dtype=np.float64)
    return d / np.linalg.norm(d)


def _radius_at(kw: dict[str, Any], h: float) -> float:
    """Radius (m) of a fitted CurvedFunnel at height ``h`` >= 0 along its axis (beyond its
    length: the same profile, continued)."""
    L, r0, r1 = float(kw["length"]), float(kw["neck_radius"]), float(kw["mouth_radius"])
    return r0 + (r1 - r0) * (max(h, 0.0) / L) ** float(kw["exponent"])


def _widen_volume(
    model: str, kw: dict[str, Any], m: float, entry: NDArray[np.float64] | None = None
) -> str | None:
    """Fit a volume for use under the perception error (``m``, m).

    The radius grows by ``m``. With ``entry`` (the next segment's mean first position, object
    frame: the next state starts in free space) the volume's narrow end — a Cone's apex, a
    CurvedFunnel's neck, the nearer end of a Cylinder — is moved along the axis onto it, so
    that the guidance leads to where the next state starts and not past it, and the far end
    grows by ``m``. Without (the object stops the hand: a contact opens the next segment, or
    the last segment) both ends grow by ``m``, so that the object, not the volume, stops it.
    """
    if model not in ("Cylinder", "CurvedFunnel", "Cone"):
        return None
    base = "apex" if model in ("Cone", "CurvedFunnel") else "point"
    d = _unit(kw["direction"])
    L = float(kw["length"])
    h = None if entry is None else float((np.asarray(entry) - np.asarray(kw[base])) @ d)
    mirrored = h is not None and model != "Cylinder" and h > L / 2
    if mirrored:  # it widens towards the entry: mirror it so that it narrows onto it
        kw[base] = (np.asarray(kw[base]) + L * d).tolist()
        d = -d
        kw["direction"] = d.tolist()
        h = L - h
    if h is not None and model == "Cylinder" and h > L / 2:  # the entry is at the far end
        kw["length"], h = max(h, 1e-3) + m, None
    elif h is not None and h < L:  # narrow end onto the entry
        if model == "CurvedFunnel":
            kw["neck_radius"] = _radius_at(kw, h)
        kw[base] = (np.asarray(kw[base]) + h * d).tolist()
        kw["length"] = L - h + m
    elif model == "Cone":  # the apex moves back until the cone holds the m-grown one
        back = m / math.sin(float(kw["aperture_angle"]))
        kw["apex"] = (np.asarray(kw["apex"]) - back * d).tolist()
        kw["length"] = L + back + m
        h = None
    else:
        kw[base] = (np.asarray(kw[base]) - m * d).tolist()
        kw["length"] = L + 2 * m
        h = None
    for r in ("radius", "neck_radius", "mouth_radius"):
        if r in kw:
            kw[r] = float(kw[r]) + m
    if h is not None:
        flip = f"mirrored (the fitted {model} widened towards the entry); " if mirrored else ""
        return (
            f"margin: {flip}the narrow end of the fitted {model} moved {h:+.3f} m along its axis "
            f"onto the next segment's mean first pose, radius + {m} m (perception error)"
        )
    grown = "the apex moved back" if model == "Cone" else "the radius grown"
    return (
        f"margin: the fitted {model} longer by {m} m at both ends, {grown} by {m} m "
        "(perception error)"
    )


def _towards_start(
    model: str,
    kw: dict[str, Any],
    entry: NDArray[np.float64],
    frames: dict[str, Any],
    st: _SegStats | None = None,
) -> str | None:
    """Point a free-space volume that leads onto ``entry`` from wherever the hand starts.

    The demonstrations came from one side of the object; another instance of the task starts
    elsewhere (the robot beside a cabinet instead of in front of a drawer). When an object
    frame of the object database lies within :data:`PERCEPTION_MARGIN` of the entry, the
    narrow end (a Cylinder's end at the entry) is put on that frame and the axis runs from it
    towards ``EE.START_OF_STATE``
    (``{origin_frame: EE.START_OF_STATE, orientation_to_frame: target.F, axis: -X}``): the
    volume narrows from the hand's start onto that frame, as the approach cone of §6.4.1
    does. The hand may start farther than in the demos (another object, the robot placed
    elsewhere): the volume reaches :data:`START_REACH` times the farthest demonstrated start
    (``st``'s first poses) from the entry, if it was shorter. Returns the note, or None when no
    frame is close enough (the fitted axis stays).
    """
    if model not in ("Cone", "CurvedFunnel", "Cylinder") or not frames:
        return None
    name, H = min(frames.items(), key=lambda kv: np.linalg.norm(kv[1][:3, 3] - entry))
    gap = float(np.linalg.norm(H[:3, 3] - entry))
    if gap > PERCEPTION_MARGIN:
        return None
    ref = f"target.{name}"
    kw["point" if model == "Cylinder" else "apex"] = {"origin_frame": ref, "axis": "position"}
    kw["direction"] = {
        "origin_frame": "EE.START_OF_STATE",
        "orientation_to_frame": ref,
        "axis": "-X",
    }
    longer = ""
    if st is not None:
        reach = max(float(np.linalg.norm(P[0, :3, 3] - entry)) for P in st.poses if len(P))
        L, L2 = float(kw["length"]), START_REACH * reach
        if L2 > L:
            if model == "CurvedFunnel":  # the same profile, continued: r(h) unchanged for h <= L
                kw["mouth_radius"] = _radius_at(kw, L2)
            kw["length"] = L2
            longer = (
                f"; continued to {START_REACH:g}x the farthest demonstrated start ({reach:.3f} m), "
                "for a hand that starts farther"
            )
    return (
        f"axis: from {ref} ({100 * gap:.1f} cm from where the next segment starts) towards "
        f"the hand's position at the state's start, so the volume leads there from any side{longer}"
    )


def _anchor_at_contact(st: _SegStats, kw: dict[str, Any]) -> str:
    """Re-anchor a fitted Line / Prismatic at ``EE.START_OF_STATE``: the line keeps its fitted
    direction (and orientation) in the object frame but passes through the hand where the
    state starts — the contact tells where the object is. The range is shifted so that the
    demos' mean first pose of the segment maps onto the start; a Prismatic keeps the hand's
    orientation at the start (the object may have turned since the demos)."""
    d = _unit(kw["direction"])
    first = st.first_position()
    t0 = float((first - np.asarray(kw["point"])) @ d)
    lo, hi = kw["range"]
    kw["point"] = {"origin_frame": "EE.START_OF_STATE", "axis": "position"}
    kw["range"] = [lo - t0, hi - t0]
    if "orientation" in kw:  # a Prismatic: the orientation the hand took hold with
        kw["orientation"] = {"origin_frame": "EE.START_OF_STATE"}
    return (
        "anchor: the line passes through the hand at the state's start (the hand on the object "
        f"locates it, {st.event} opened the segment); the demos started {t0:.3f} m along it"
    )


def _anchor_hinge_at_contact(st: _SegStats, kw: dict[str, Any]) -> str:
    """Re-anchor a fitted AxialRotation at ``EE.START_OF_STATE``: the axis keeps its fitted
    direction in the object frame and its fitted offset from the demos' mean first pose of
    the segment, now taken from the hand where the state starts (the grasp locates the
    handle; the hinge is where it is relative to the handle)."""
    first = st.first_position()
    off = np.asarray(kw["axis_point"], dtype=np.float64) - first
    kw["axis_point"] = {
        "origin_frame": "EE.START_OF_STATE",
        "copy_orientation": "target",
        "xyz": [float(x) for x in off],
        "axis": "position",
    }
    return (
        f"anchor: the axis {np.linalg.norm(off[:2]):.3f} m from the hand at the state's start "
        f"(the hand on the object locates it, {st.event} opened the segment), as in the demos"
    )


def _constraint(
    st: _SegStats,
    k: int,
    row: dict[str, Any],
    model: str,
    entry: NDArray[np.float64] | None = None,
    frames: dict[str, Any] | None = None,
) -> tuple[list[dict[str, Any]], list[str]]:
    fit = _fit_row(row, model)
    kwargs = dict(fit["params"])
    notes = [
        f"constraint: {model} fitted to segment {k} ({row['n_poses']} poses), cost "
        f"{fit['cost']:.4f} (eq. 6.{3 if 'volume' in fit else 2}), params in the object frame"
    ]
    if model in ("Line", "Prismatic") and "range" in kwargs:
        lo, hi = kwargs["range"]
        m = max(RANGE_MARGIN * (hi - lo), PERCEPTION_MARGIN)
        kwargs["range"] = [lo - m, hi + m]
        notes.append(
            f"range: demonstrated extent {hi - lo:.3f} m, {m:.3f} m margin at both ends "
            f"({100 * RANGE_MARGIN:.0f} %, >= {PERCEPTION_MARGIN} m: perception error)"
        )
        if st.touches():
            notes.append(_anchor_at_contact(st, kwargs))
    elif model == "AxialRotation" and st.touches():
        notes.append(_anchor_hinge_at_contact(st, kwargs))
    elif "volume" in fit:
        note = _widen_volume(model, kwargs, PERCEPTION_MARGIN, entry)
        if note:
            notes.append(note)
        if entry is not None:
            note = _towards_start(model, kwargs, entry, frames or {}, st)
            if note:
                notes.append(note)
    em: dict[str, Any] = {"name": model, "frame": "EE", "reference": "target", "kwargs": kwargs}
    if fit.get("projection"):
        em["projection"] = fit["projection"]
    out: list[dict[str, Any]] = []
    if model not in ORIENTED_MODELS:
        fix = _orientation_fix(st)
        if fix is not None:
            out.append(fix[0])
            notes.append(fix[1])
    out.append({"explicit_model": em})
    return out, notes


def _kmp_constraint(
    st: _SegStats, k: int, row: dict[str, Any], fits_dir: Path | None, skill_name: str
) -> tuple[list[dict[str, Any]], list[str], str, Path]:
    """``--select K=KMP``: the generalized cylinder of the fit's KMP row (thesis §7.3.1) as a
    ``kmp`` constraint in the object frame; the model file is copied beside the skill as
    ``<skill>.seg<K>.kmp.npz``. Returns (constraints, notes, copied name, source path).

    Raises
    ------
    InputFileError
        When the model file the row names is not beside the fits document.
    """
    fit = _fit_row(row, "KMP")
    prm = fit["params"]
    src = (fits_dir or Path(".")) / prm["file"]
    if not src.is_file():
        raise InputFileError(
            f"--select {k}=KMP: the KMP model {src} named by the fit table is missing (keep the "
            "*.kmp.npz files 'sctlearn fit' wrote beside fits.json)"
        )
    name = f"{skill_name}.seg{k}.kmp.npz"
    ac: dict[str, Any] = {
        "kmp": {
            "model": name,
            "frame": "EE",
            "reference": "target",
            "std_threshold": float(prm["std_threshold"]),
        }
    }
    notes = [
        f"constraint: KMP generalized cylinder fitted to segment {k} ({prm['n_reference']} "
        f"reference points, {prm['std_threshold']:g} std), cost {fit['cost']:.4f} (eq. 6.3); "
        f"model {prm['file']} copied beside this file as {name}"
    ]
    out: list[dict[str, Any]] = []
    fix = _orientation_fix(st)  # the cylinder passes the orientation through
    if fix is not None:
        out.append(fix[0])
        notes.append(fix[1])
    out.append(ac)
    return out, notes, name, src


def _orientation_fix(st: _SegStats) -> tuple[dict[str, Any], str] | None:
    M, spread = st.orientation_spread()
    if spread > MAX_ORIENTATION_SPREAD:
        return None
    if st.touches():  # the hand keeps the orientation it took hold with (the object may turn)
        return (
            {"mapping": ["x", "x", "x", 0, 0, 0], "reference": "EE.START_OF_STATE"},
            f"orientation: held as at the state's start (the hand is on the object; the demos "
            f"turned it by at most {math.degrees(spread):.1f} deg)",
        )
    rpy = se3.euler_xyz_from_matrices(M)
    return (
        {"mapping": ["x", "x", "x", *[float(a) for a in rpy]], "reference": "target"},
        f"orientation: mean of the demos relative to the object, max deviation "
        f"{math.degrees(spread):.1f} deg",
    )


def _mapping(st: _SegStats, k_trans: float) -> tuple[list[dict[str, Any]], str]:
    v = st.speed_p95()
    g = float(min(1.0, max(0.2, round(v / k_trans, 1))))
    s = "" if g == 1.0 else f"{g:g}"
    return (
        [{"mapping": [f"{s}tx", f"{s}ty", f"{s}tz", 0, 0, 0]}],
        f"input mapping: translational, gain {g:g} = p95 demo speed {v:.3f} m/s / k_trans "
        f"{k_trans:g} m/s (within [0.2, 1])",
    )


def _wrench_predicate(direction: NDArray[np.float64], threshold: float) -> dict[str, Any]:
    """Force along ``direction`` (object frame) since the state's start above ``threshold``."""
    return {
        "aux_fct": {
            "wrench": "EE",
            "frame": "target",
            "relative": "start_of_state",
            "mapping": [*[float(x) for x in direction], 0, 0, 0],
            "range": [-math.inf, threshold],
        }
    }


def _distance_transition(nxt: _SegStats, to: str) -> tuple[dict[str, Any], str]:
    """Within 2× the demos' spread of the next segment's mean first pose, at least
    :data:`PERCEPTION_MARGIN` + 1 cm (the perceived point is up to that far from the one the
    person steers to, who sees it with their own error), at most twice that — or, when the
    next segment starts with closing the hand (it must close on the object, so no earlier
    than the perception error requires), :data:`PERCEPTION_MARGIN` to 1.5× that."""
    first = np.array([P[0, :3, 3] for P in nxt.poses if len(P)])
    centre = first.mean(axis=0)
    spread = float(np.max(np.linalg.norm(first - centre, axis=1))) if len(first) > 1 else 0.0
    r_min, r_max = (
        (PERCEPTION_MARGIN, 1.5 * PERCEPTION_MARGIN)
        if nxt.event == "gripper_close"
        else (PERCEPTION_MARGIN + 0.01, 2 * (PERCEPTION_MARGIN + 0.01))
    )
    radius = float(min(r_max, max(r_min, 2.0 * spread)))
    pred = {
        "aux_fct": {
            "frame": "EE",
            "reference": {"origin_frame": "target", "xyz": [float(x) for x in centre]},
            "function": "EuclideanDistance",
            "mapping": [1, 1, 1, 0, 0, 0],
            "range": [radius, math.inf],
        }
    }
    return (
        {"to": to, "predicates": [pred]},
        f"within {100 * radius:.1f} cm of its mean first pose (object frame; spread over the "
        f"demos {100 * spread:.1f} cm)",
    )


def _transition(
    cur: _SegStats, nxt: _SegStats, to: str, released: bool
) -> tuple[list[dict[str, Any]], str]:
    """The transitions (alternatives: the first that holds fires) from ``cur`` to ``nxt``."""
    ev = nxt.event
    if ev in ("trigger", "gripper_open"):
        return (
            [{"to": to, "predicates": [{"trigger": True}]}],
            f"{ev} opened segment {nxt.index + 1}: the user's trigger (the person decides "
            "when to let go)",
        )
    if ev in _EVENTS_GEOMETRIC and cur.gripper_closed() and nxt.gripper_closed():
        return (
            [{"to": to, "predicates": [{"trigger": True}]}],
            f"{ev} opened segment {nxt.index + 1} while the hand holds the object: the user's "
            "trigger (how far to move a held object is the person's decision, not a place)",
        )
    if released:
        T = cur.duration()
        return (
            [{"to": to, "predicates": [{"timeout": round(T, 2)}]}],
            f"after the release the demos took {T:.2f} s (median) in segment {cur.index + 1}",
        )
    df = _force_change(cur, nxt) if ev in _EVENTS_FORCE[:2] else None
    mag = 0.0 if df is None else float(np.linalg.norm(df))
    if df is not None and mag >= MIN_FORCE_EVENT:
        d = df / mag
        thr = max(MIN_FORCE_THRESHOLD, FORCE_MARGIN * mag)
        return (
            [{"to": to, "predicates": [_wrench_predicate(d, thr)]}],
            f"{ev} opened segment {nxt.index + 1}: force change {mag:.1f} N along "
            f"{np.round(d, 2).tolist()} (object frame) since the state's start; fires at "
            f"{thr:.1f} N ({100 * FORCE_MARGIN:.0f} % margin, >= {MIN_FORCE_THRESHOLD} N)",
        )
    tr, note = _distance_transition(nxt, to)
    return [tr], f"{ev} opened segment {nxt.index + 1}: {note}"


def _transferred_transitions(
    src: Skill,
    sname: str,
    transitions: list[dict[str, Any]],
    src_to_ours: dict[tuple[str, str], str],
    nxt: str,
) -> tuple[list[dict[str, Any]], list[str]]:
    """A transferred state keeps its transitions (§6.4.2: the states are copied "with their
    associated transitions"): those to other transferred states renamed, and those to a
    later state of its own skill (or its exit), which end the transferred phase, led to the
    next state of the built skill ``nxt``. Returns (transitions, retargeted source names)."""
    order = list(src.states)
    here = order.index(sname) if sname in order else -1
    kept, moved = [], []
    for t in transitions:
        tgt = src_to_ours.get((src.name, t["to"]))
        later = t["to"] == "exit" or (t["to"] in order and order.index(t["to"]) > here)
        if tgt is None and later:
            tgt = nxt
            moved.append(t["to"])
        if tgt is not None:
            kept.append({"to": tgt, "predicates": t["predicates"]})
    return kept, moved


def _entity_class(odb: ObjectDatabase, cname: str) -> str:
    """The class a learned skill attaches to: the nearest abstract ancestor (``_drawer_handle``
    for ``kitchen_drawer``), so it applies to every instance of the object's kind."""
    for a in odb.get(cname).ancestors:
        if a.startswith("_"):
            return a
    return cname


# --------------------------------------------------------------------------- held object


@dataclass(frozen=True)
class _Held:
    """The demos carry their object from the first sample (a pour: the bottle in the hand).

    The demo object's recorded frame is where it stood, not where it is; what the motion is
    about is the object it is brought to (the *receiver*, the mug poured into). The built
    skill then has a held entity ``grasped`` (attached) and the receiver as ``target``, and
    every number is re-expressed in the receiver's frame.

    Attributes
    ----------
    receiver : str
        World instance the held object's tip comes closest to.
    receiver_class, held_class : str
        Entity classes (each the nearest ancestor the other object is not an instance of).
    T : ndarray (4, 4)
        The receiver's frame in the demo object's frame (from the world file).
    ee2tip : ndarray (4, 4)
        The held object's ``tip_frame`` in the end-effector frame (the hand holds the object
        at its ``grasp_frame``).
    gap : float
        Closest distance of the held tip to the receiver's ``tip_frame`` in the demos, m.
    frames : dict
        The receiver class' frames (name → (4, 4), receiver frame).
    """

    receiver: str
    receiver_class: str
    held_class: str
    T: NDArray[np.float64]
    ee2tip: NDArray[np.float64]
    gap: float
    frames: dict[str, Any]


def _distinct_class(odb: ObjectDatabase, cname: str, other: str) -> str:
    """The entity class of ``cname`` that ``other`` is not an instance of: its nearest
    abstract ancestor if possible (``_mug`` for ``red_mug`` beside a bottle), else the nearest
    ancestor (``bottle`` beside a mug: both are ``_container``), so that the simulator and a
    designer can tell the two entities apart."""
    oc = odb.get(other)
    anc = odb.get(cname).ancestors
    for a in (*(x for x in anc if x.startswith("_")), *anc):
        if not oc.is_a(a):
            return a
    return cname


def _held_object(stats: list[_SegStats], object_id: str, cname: str, world: Any) -> _Held | None:
    """:class:`_Held` when the demos carry their object from the first sample, else None.

    Held: no segment is opened by closing or opening the hand, the gripper reading never
    moves (range < 5 mm in every demo), and every demo starts with the hand on the object's
    ``grasp_frame`` — within :data:`HELD_GRASP_OFFSET` horizontally (lifted by any height)
    and :data:`HELD_GRASP_ANGLE` in orientation — in the object's recorded (standing) frame.

    Raises
    ------
    FrameError
        When the demos hold the object but no other object of the world comes within
        :data:`RECEIVER_RANGE` of its tip (nothing to express the skill relative to).
    """
    from sctlearn.errors import FrameError

    odb = world.odb
    cls = odb.get(cname)
    if "grasp_frame" not in cls.frames or "tip_frame" not in cls.frames:
        return None
    if any(st.event in ("gripper_close", "gripper_open") for st in stats):
        return None
    for st in stats:
        for g in st.gripper:
            if g is not None and len(g) and float(np.ptp(g)) > 0.005:
                return None
    G = np.asarray(cls.frames["grasp_frame"], dtype=np.float64)
    for P in stats[0].poses:
        if not len(P):
            return None
        off = float(np.linalg.norm(P[0, :2, 3] - G[:2, 3]))
        ang = float(se3.relative_angle(P[0, :3, :3][None], G[None, :3, :3])[0])
        if off > HELD_GRASP_OFFSET or ang > HELD_GRASP_ANGLE:
            return None
    if object_id not in world:
        return None
    ee2tip = se3.inv(G) @ np.asarray(cls.frames["tip_frame"], dtype=np.float64)
    tips = np.concatenate([st.all_poses for st in stats]) @ ee2tip
    world2obj = se3.inv(world.pose(object_id))
    best: tuple[float, Any, NDArray[np.float64]] | None = None
    for inst in world.instances.values():
        if inst.id == object_id:
            continue
        T = world2obj @ inst.obj2world
        tip = T @ np.asarray(inst.cls.frames.get("tip_frame", np.eye(4)), dtype=np.float64)
        gap = float(np.min(np.linalg.norm(tips[:, :3, 3] - tip[:3, 3], axis=1)))
        if best is None or gap < best[0]:
            best = (gap, inst, T)
    if best is None or best[0] > RECEIVER_RANGE:
        near = "" if best is None else f" (nearest: {best[1].id}, {best[0]:.2f} m)"
        raise FrameError(
            f"the demos carry {object_id!r} from the start, but no other object of the world "
            f"comes within {RECEIVER_RANGE} m of its tip_frame{near}: nothing to express the "
            "skill relative to"
        )
    gap, inst, T = best
    return _Held(
        inst.id,
        _distinct_class(odb, inst.cls.name, cname),
        _distinct_class(odb, cname, inst.cls.name),
        T,
        ee2tip,
        gap,
        {k: np.asarray(v, dtype=np.float64) for k, v in inst.cls.frames.items()},
    )


def _turns(st: _SegStats) -> bool:
    """The hand turns the object in this segment: its orientation spreads by more than
    :data:`MAX_ORIENTATION_SPREAD` (no orientation DoF fix can hold it)."""
    return st.orientation_spread()[1] > MAX_ORIENTATION_SPREAD


def _reexpress_row(row: dict[str, Any], M: NDArray[np.float64]) -> dict[str, Any]:
    """A fit table row with every model's parameters in another frame (``M``: old → new)."""
    out = dict(row)
    for key in ("surfaces", "volumes"):
        out[key] = [
            {**r, "params": _reexpress(r["model"], r["params"], M)} for r in row.get(key, [])
        ]
    return out


def _tip_box(segs: list[_SegStats], held: _Held) -> tuple[dict[str, Any], str]:
    """The range of a held object's turn: a Box (receiver frame) around the tip positions of
    the demos in ``segs``, grown by :data:`CONTINUE_TOLERANCE`, applied before the arc (an
    AxialRotation has no range of its own): the tip turns no further than demonstrated."""
    p = np.concatenate([(st.all_poses @ held.ee2tip)[:, :3, 3] for st in segs])
    lo, hi = p.min(axis=0) - CONTINUE_TOLERANCE, p.max(axis=0) + CONTINUE_TOLERANCE
    kw = {
        "center": (0.5 * (lo + hi)).tolist(),
        "size": (hi - lo).tolist(),
        "orientation": [0.0, 0.0, 0.0, 1.0],
    }
    ac = {
        "explicit_model": {
            "name": "Box",
            "frame": "grasped.tip_frame",
            "reference": "target",
            "kwargs": kw,
            "projection": "inside",
        }
    }
    return ac, (
        f"range: the tip kept in the box of its demonstrated positions + {CONTINUE_TOLERANCE} m "
        f"({' x '.join(f'{x:.3f}' for x in kw['size'])} m), before the arc: it turns no "
        "further than demonstrated"
    )


_POSITION_KEYS = ("point", "apex", "axis_point", "center")
_DIRECTION_KEYS = ("direction", "normal", "axis_direction")


def _reexpress(model: str, params: dict[str, Any], M: NDArray[np.float64]) -> dict[str, Any]:
    """Fitted parameters moved into another frame (``M``: old frame → new frame, (4, 4)):
    points and directions transformed, model orientations rotated (an AxialRotation's is in
    its radial frame and stays); radii, lengths, angles and ranges are unchanged."""
    out = dict(params)
    R, t = M[:3, :3], M[:3, 3]
    for key, val in params.items():
        if not isinstance(val, (list, tuple)) or not all(isinstance(x, (int, float)) for x in val):
            continue
        if key in _POSITION_KEYS and len(val) == 3:
            out[key] = (R @ np.asarray(val, dtype=np.float64) + t).tolist()
        elif key in _DIRECTION_KEYS and len(val) == 3:
            out[key] = (R @ np.asarray(val, dtype=np.float64)).tolist()
        elif key == "orientation" and len(val) == 4 and model != "AxialRotation":
            q = se3.quaternions_from_matrices(R @ se3.matrices_from_quaternions(val))
            out[key] = q.tolist()
    return out


def _reexpress_stats(st: _SegStats, M: NDArray[np.float64]) -> _SegStats:
    """The segment's poses (and forces, torques) in another frame (``M``: old → new)."""
    R = M[:3, :3]
    W = []
    for w in st.wrench:
        if w is None:
            W.append(None)
            continue
        w2 = np.array(w, dtype=np.float64, copy=True)
        w2[:, :3] = w[:, :3] @ R.T
        w2[:, 3:6] = w[:, 3:6] @ R.T
        W.append(w2)
    P = [M[None] @ p for p in st.poses]
    return dataclasses.replace(st, poses=P, wrench=W)


def _tip_rotation(
    st: _SegStats, k: int, row: dict[str, Any], held: _Held
) -> tuple[list[dict[str, Any]], list[str], Any, float]:
    """The turn of a held object as an AxialRotation of its tip (``grasped.tip_frame``): the
    fitted axis (its direction and a point on it, receiver frame), the circle's centre and
    radius and the orientation in its radial frame from the tip poses of the segment. A
    translational command then moves the tip along the demonstrated arc and the object
    turns with it (1 DoF), as the tilt of Fig. 4.1 does with distance. Returns
    (constraints, notes, the model, its mean Dist from the tip poses) — the model in the
    receiver frame, for the tip poses."""
    from sctlearn.constraints import AxialRotation
    from sctlearn.fit.specs import circle_in_plane

    fit = _fit_row(row, "AxialRotation")
    a = _unit(fit["params"]["axis_direction"])
    H = st.all_poses @ held.ee2tip
    p = H[:, :3, 3]
    # the circle of the tip about the fitted axis: least squares in the plane normal to it
    # (Kasa), from the tip positions (the hand is near the axis, the tip far from it)
    centre, radius = circle_in_plane(p, float(np.mean(p @ a)) * a, a)
    radial = p - centre
    radial -= (radial @ a)[:, None] * a
    r = np.linalg.norm(radial, axis=1)
    u = radial / np.maximum(r, 1e-9)[:, None]
    ab = np.broadcast_to(a, u.shape)
    F = np.stack([u, np.cross(ab, u), ab], -1)
    R_local = _mean_rotation(np.swapaxes(F, -1, -2) @ H[:, :3, :3])
    kw = {
        "axis_point": centre.tolist(),
        "axis_direction": a.tolist(),
        "radius": radius,
        "orientation": se3.quaternions_from_matrices(R_local).tolist(),
    }
    model = AxialRotation(**kw)
    cost = float(np.mean(model.distance(H)))
    turn = float(np.max(se3.relative_angle(H[:, :3, :3], H[:1, :3, :3])))
    em = {
        "name": "AxialRotation",
        "frame": "grasped.tip_frame",
        "reference": "target",
        "kwargs": kw,
    }
    notes = [
        f"constraint: the held object turns by {math.degrees(turn):.0f} deg in segment {k}: "
        f"AxialRotation of its tip_frame about the fitted axis (fit cost {fit['cost']:.4f} on "
        f"the hand, eq. 6.2), circle (centre, radius {kw['radius']:.3f} m) and orientation "
        "fitted to the tip poses "
        f"(mean Dist {cost:.4f}); a command moves the tip along the arc and the object turns "
        "with it"
    ]
    return [{"explicit_model": em}], notes, model, cost


# --------------------------------------------------------------------------- build


def build_skill(
    doc: Any,
    fits: dict[str, Any],
    *,
    select: str | dict[int, str | None] | None = None,
    transfer: str | dict[int, tuple[Skill, str]] | None = None,
    name: str = "learned",
    task: str | None = None,
    object_class: str | None = None,
    k_trans: float = 0.08,
    k_rot: float = 0.4,
    source: str = "",
    fits_dir: str | Path | None = None,
) -> BuiltSkill:
    """Build a skill from a segments document and its fits (see the module docstring).

    Parameters
    ----------
    doc : SegmentDocument
        Object-centric segments (``sctlearn segment --object``).
    fits : dict
        The ``sctlearn fit`` document of the same segments.
    select : str or dict, optional
        ``"1=Cone,2=Line,3=none"`` (1-based segments; ``none``: no constraint).
    transfer : str or dict, optional
        ``"3=open_drawer.push_down"``: copy library states for these segments.
    name, task : str
        Skill name and the top-level ``task:`` key (the simulator's task registry).
    object_class : str, optional
        Class of the segments' object (default: from the bundled world).
    fits_dir : str or Path, optional
        Folder of the fits document: the ``*.kmp.npz`` files of its KMP rows are there
        (default: the working directory).

    Raises
    ------
    ArgumentError, FitError, FrameError, SkillError
        Bad ``--select`` / ``--transfer``, a fit table that does not match, segments not in an
        object frame, or a result that does not validate.
    """
    fits = check_fits_document(fits, source or "fits")
    from sctlearn.transfer.probe import default_world, demo_object_class
    from sctlearn.transfer.rank import segments_from_document

    world = default_world()
    odb = world.odb
    _, frame = segments_from_document(doc)
    if frame.object_id is None:
        from sctlearn.errors import FrameError

        raise FrameError(
            "the segments are not in an object frame (segment with --object NAME so that the "
            "skill is expressed relative to the object)"
        )
    cname = object_class or demo_object_class(frame.object_id, world)
    if cname is None or cname not in odb:
        raise ArgumentError(
            f"the class of {frame.object_id!r} is unknown (give --object-class CLASS)"
        )
    n = doc.n_segments
    frows = fits.get("segments") if isinstance(fits, dict) else None
    if not isinstance(frows, list) or len(frows) != n:
        raise FitError(
            f"the fit table has {len(frows) if isinstance(frows, list) else 'no'} segments, "
            f"the segments document {n} (fit the same segments.json)"
        )
    sel = parse_select(select, fits) if isinstance(select, str) or select is None else select
    trans = (
        parse_transfer(transfer, n, odb)
        if isinstance(transfer, str) or transfer is None
        else transfer
    )
    stats = _stats(doc)
    ent_cls = _entity_class(odb, cname)
    cls = odb.get(cname)
    frames = cls.frames
    entities: dict[str, Any] = {"target": {"class": ent_cls}}
    held = _held_object(stats, frame.object_id, cname, world)
    if held is not None:
        if any(v == KMP for v in sel.values()):
            raise ArgumentError(
                f"--select K=KMP: the demos carry {frame.object_id!r}; a KMP model is in its "
                "recorded frame, not the receiver's (select a fitted model)"
            )
        M = se3.inv(held.T)
        stats = [_reexpress_stats(st, M) for st in stats]
        frows = [_reexpress_row(r, M) for r in frows]
        frames = held.frames
        entities = {
            "grasped": {"class": held.held_class, "attached": True},
            "target": {"class": held.receiver_class},
        }

    # a held object's turn: an AxialRotation of its tip; a pause in it (or the turn back)
    # that lies on the same arc continues that state (groups of segments, one state each)
    turns: dict[int, tuple[list[dict[str, Any]], list[str], Any, float]] = {}
    groups: list[list[int]] = []
    joined: dict[int, str] = {}
    for k in range(1, n + 1):
        st = stats[k - 1]
        if held is not None and k not in trans and sel.get(k, "AxialRotation") == "AxialRotation":
            if _turns(st) and any(r["model"] == "AxialRotation" for r in frows[k - 1]["surfaces"]):
                turns[k] = _tip_rotation(st, k, frows[k - 1], held)
        prev = groups[-1][0] if groups else None
        if prev in turns and st.event in _EVENTS_PAUSE and k not in sel and k not in trans:
            _, _, model, own = turns[prev]
            tol = max(CONTINUE_TOLERANCE, 2.0 * own)
            dev = float(np.mean(model.distance(st.all_poses @ held.ee2tip)))
            if dev <= tol:
                groups[-1].append(k)
                what = "the turn back, " if k in turns else ""
                joined[k] = (
                    f"segment {k} (opened by {st.event}, {what}{st.all_poses.shape[0]} poses) "
                    f"lies on this arc (mean Dist {dev:.4f} <= {tol:.4f}, twice the turn's own or "
                    f"{CONTINUE_TOLERANCE}): the same state"
                )
                continue
        groups.append([k])
    n_states = len(groups)

    # state names: transferred states keep their name, the others segment_K
    names: list[str] = []
    for grp in groups:
        k = grp[0]
        base = trans[k][1].replace(".", "_") if k in trans else f"segment_{k}"
        nm, i = base, 2
        while nm in names or nm == "exit":
            nm, i = f"{base}_{i}", i + 1
        names.append(nm)
    state_of = {k: gi for gi, grp in enumerate(groups) for k in grp}
    src_to_ours = {(trans[k][0].name, trans[k][1]): names[state_of[k]] for k in trans}

    fits_dir = None if fits_dir is None else Path(fits_dir)
    files: dict[str, Path] = {}
    states: dict[str, Any] = {}
    comments: dict[str, list[str]] = {}
    for gi, grp in enumerate(groups):
        k, last = grp[0], grp[-1]
        st, row, nm = stats[k - 1], frows[k - 1], names[gi]
        nxt_name = names[gi + 1] if gi + 1 < n_states else "exit"
        notes = [
            f"segment {k}: opened by {st.event}, {st.all_poses.shape[0]} poses in "
            f"{len(st.poses)} demo(s)"
        ]
        notes.extend(joined[j] for j in grp[1:])
        if k in trans:
            src, sname = trans[k]
            sd = dict(src.to_dict()["states"][sname])
            for en, spec in src.to_dict().get("entities", {}).items():
                if en not in entities:
                    entities[en] = spec
            kept, moved = _transferred_transitions(
                src, sname, sd.get("transitions", []), src_to_ours, nxt_name
            )
            sd.pop("transitions", None)
            sd.pop("description", None)
            state: dict[str, Any] = sd
            state["transitions"] = kept
            notes.append(
                f"transferred from {src.name}.{sname} (parameters, input mapping, constraints"
                + (", transitions among the transferred states" if kept else "")
                + (
                    f"; its transition to {', '.join(moved)} now leads to the next state"
                    if moved
                    else ""
                )
                + ")"
            )
        else:
            state = {}
            params: dict[str, Any] = {}
            closed = st.gripper_closed()
            cfg = "grasp" if closed else "pre_grasp"
            if closed is not None and cfg in cls.configs:
                ent = "target" if held is None else "grasped"
                params["EE_config"] = {"entity": ent, "config_name": cfg}
                notes.append(
                    f"EE_config {cfg}: gripper {'closed' if closed else 'open'} in the demos"
                )
            fp = st.force_p95()
            if fp is not None and fp > HIGH_FORCE:
                params["torque_safety_level"] = "high"
                notes.append(f"torque_safety_level high: p95 contact force {fp:.1f} N")
            if k in turns:  # the tip stays on its arc while the object turns (as Fig. 4.1)
                params["velocity_limit_mode"] = "synchronized"
                notes.append(
                    "velocity_limit_mode synchronized: position and turn are limited together, "
                    "so the tip stays on its arc"
                )
            if params:
                state["parameters"] = params
            moving = st
            if k in turns:  # the command moves the tip: its speed sets the gain
                moving = dataclasses.replace(st, poses=[P @ held.ee2tip for P in st.poses])
            im, note = _mapping(moving, k_trans)
            if k in turns:
                note = note.replace("p95 demo speed", "p95 demo speed of the held tip")
            state["input_mapping"] = im
            notes.append(note)
            model = sel[k] if k in sel else _default_model(st, row)
            if k in turns:
                acs, cnotes, _, _ = turns[k]
                box, bnote = _tip_box([stats[j - 1] for j in grp], held)
                state["active_constraints"] = [box, *acs]
                notes.extend([*cnotes, bnote])
            elif model == KMP:
                acs, cnotes, fname, fsrc = _kmp_constraint(st, k, row, fits_dir, name)
                files[fname] = fsrc
                state["active_constraints"] = acs
                notes.extend(cnotes)
            elif model is not None:
                nxt_st = stats[last] if last < n else None
                entry = None if nxt_st is None or nxt_st.touches() else nxt_st.first_position()
                acs, cnotes = _constraint(st, k, row, model, entry, frames)
                state["active_constraints"] = acs
                notes.extend(cnotes)
            else:
                notes.append("no active constraint (--select none)")
            state["transitions"] = []
        # the transition to the next state (or the exit)
        released = any(stats[j].event == "gripper_open" for j in range(1, k))
        if gi + 1 < n_states:
            trs, note = _transition(stats[last - 1], stats[last], nxt_name, released)
            new = [t for t in trs if t not in state["transitions"]]
            if k not in trans or new:
                state["transitions"].extend(new)
                alt = " (another way out)" if k in trans else ""
                notes.append(f"transition{alt}: " + note)
        else:
            exits: list[dict[str, Any]] = [{"to": "exit", "predicates": [{"trigger": True}]}]
            note = "exit: the user presses the trigger when done"
            if released:
                T = round(st.duration(), 2)
                exits.append({"to": "exit", "predicates": [{"timeout": T}]})
                note += f", or after {T:.2f} s (median demo duration, the hand has let go)"
            state["transitions"] = [t for t in state["transitions"] if t["to"] in names] + exits
            notes.append(note)
        states[nm] = state
        comments[nm] = notes

    data: dict[str, Any] = {"schema_version": 1, "name": name}
    if task:
        data["task"] = task
    moved = "; states transferred: " + ", ".join(names[state_of[k]] for k in trans) if trans else ""
    carried = (
        ""
        if held is None
        else f", carried to {held.receiver} (tip {100 * held.gap:.1f} cm from its tip_frame "
        "at the closest; every number in its frame)"
    )
    data["description"] = (
        f"Learned from {doc.n_demos} demonstration(s) of {frame.object_id} ({cname}){carried}, "
        f"{n} segments in {n_states} states{moved}."
    )
    data["entities"] = entities
    if held is not None:  # the receiver's perceived pose may be off: target pose correction
        data["correction"] = {"entity": "target", "mapping": ["tx", "ty", "tz", 0, 0, 0]}
    data["parameters"] = {
        "k_trans": k_trans,
        "k_rot": k_rot,
        "interpolator_transition_threshold": 0.01,
    }
    data["start"] = names[0]
    data["states"] = states
    data = _round(data, 5)
    sk, issues = check_skill(_with_sources(data, files), odb)
    if issues.errors or sk is None:
        first = issues.errors[0] if issues.errors else "could not be loaded"
        raise SkillError(f"the built skill does not validate: {first}")
    text = _render(data, comments, doc, source, cname)
    return BuiltSkill(text, data, sk, names, [str(w) for w in issues.warnings], files)


def _with_sources(data: dict[str, Any], files: dict[str, Path]) -> dict[str, Any]:
    """The skill with each copied model file named by its source path (the copies beside the
    output do not exist before it is written), for validation."""
    if not files:
        return data
    out = copy.deepcopy(data)
    for st in out["states"].values():
        for ac in st.get("active_constraints", []):
            if "kmp" in ac and ac["kmp"]["model"] in files:
                ac["kmp"]["model"] = str(files[ac["kmp"]["model"]].resolve())
    return out


def _dump(obj: Any, indent: int) -> list[str]:
    flow = None if any(isinstance(v, (dict, list)) for v in obj.values()) else False
    s = yaml.safe_dump(obj, sort_keys=False, default_flow_style=flow, width=100)
    return [(" " * indent + ln) if ln else ln for ln in s.rstrip("\n").split("\n")]


def _render(
    data: dict[str, Any], comments: dict[str, list[str]], doc: Any, source: str, cname: str
) -> str:
    lines = [
        f"# {data['name']}: built by 'sctlearn build' from {source or 'segments'} "
        f"({doc.n_demos} demo(s), object class {cname}).",
        "# Each state comes from one segment; the comments above it say where its numbers came",
        "# from (segment, fit cost, demo statistics). Edit freely: 'sctlearn validate' checks it.",
    ]
    for key in (
        "schema_version",
        "name",
        "task",
        "description",
        "entities",
        "correction",
        "parameters",
        "start",
    ):
        if key in data:
            lines.extend(_dump({key: data[key]}, 0))
    lines.append("states:")
    for nm, st in data["states"].items():
        for c in comments.get(nm, []):
            lines.append(f"  # {c}")
        lines.extend(_dump({nm: st}, 2))
    return "\n".join(lines) + "\n"
