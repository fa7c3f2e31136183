"""Per-demonstration segmentation candidates (thesis §6.3.2).

Three kinds of candidate boundary, each a :class:`Candidate` (demo, sample index, time,
signal, strength):

* **curvature** — sharp turns of the path. The path is first re-parameterised by arc length
  so that pauses and speed changes do not matter: positions are lightly smoothed in time
  (against sensor noise), then a node is emitted each time the path has moved ``step`` metres
  from the previous node (a pause emits no node). The turning angle at node k is the angle
  between the chords to the nodes ``chord`` metres behind and ahead, i.e. the curvature
  integrated over an arc of ``2·chord``. Peaks are found with :func:`scipy.signal.find_peaks`
  with a prominence of ``min_turn_deg`` (so a straight or gently bowed stroke gives none) and
  a minimum peak spacing of ``min_distance`` metres of arc length.
* **contact** — rising (``contact_on``) and falling (``contact_off``) edges of the contact force
  magnitude, with hysteresis thresholds between the free-motion baseline and the contact
  level (only when the contrast exceeds 10 noise levels of the recording), and contact / gap
  debouncing (gaps shorter than the minimum segment length are one contact).
* **events** — gripper closing / opening (hysteresis on the opening) and trigger presses.

Turns of the combined pose path (signal ``orientation``) are in
:mod:`~sctlearn.segment.orientation`, in-contact change points (``contact_change``) in
:mod:`~sctlearn.segment.changepoints`. :data:`FAMILY` groups signals that can show one
physical change; :func:`enforce_min_length` applies the minimum segment length to one demo's
candidates.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d
from scipy.signal import find_peaks

from sctlearn.errors import SegmentationError
from sctlearn.io.demonstration import Demonstration
from sctlearn.se3 import so3_log
from sctlearn.segment.noise import derivative_gain, smoothed_noise_std, white_noise_std

__all__ = [
    "Candidate",
    "SIGNALS",
    "PRIORITY",
    "FAMILY",
    "PathCurvature",
    "path_speed",
    "pose_speed",
    "angular_speed",
    "accumulated_rotation",
    "slowest_middle",
    "path_curvature",
    "chord_turns",
    "turn_candidates",
    "curvature_candidates",
    "contact_state",
    "contact_candidates",
    "wrench_informative",
    "NOISE_CONTRAST_FACTOR",
    "event_candidates",
    "enforce_min_length",
]

#: Candidate signals, in priority order.
SIGNALS = (
    "trigger",
    "gripper_close",
    "gripper_open",
    "contact_on",
    "contact_off",
    "contact_change",
    "curvature",
    "orientation",
    "hold",
    "hold_end",
)

#: Priority when two candidates compete for one place (lower wins): discrete events are
#: exact, contact edges are sharper in time than a turn of the path; the position curvature
#: comes before the combined pose turn (which also sees every translation corner).
PRIORITY = {s: i for i, s in enumerate(SIGNALS)}

#: Consensus matches candidates of the same family: one physical change can show as a turn
#: of the position path, of the combined pose path or of the motion direction inside a
#: contact, depending on the demo (a slightly different grip, a stop just before contact).
FAMILY = {
    "trigger": "trigger",
    "gripper_close": "gripper_close",
    "gripper_open": "gripper_open",
    "contact_on": "contact_on",
    "contact_off": "contact_off",
    "contact_change": "turn",
    "curvature": "turn",
    "orientation": "turn",
    "hold": "hold",
    "hold_end": "hold",
}


@dataclass(frozen=True)
class Candidate:
    """A candidate boundary: the next segment would start at sample ``index`` of ``demo``.

    Attributes
    ----------
    demo : int
    index : int
    time : float
        ``t[index]``, seconds.
    signal : str
        One of :data:`SIGNALS`.
    strength : float
        Turning angle (rad) for curvature, orientation and contact_change, force contrast (N)
        for contact, 1 for events, the rest's length (s) for hold / hold_end
        (:mod:`~sctlearn.segment.holds`).
    """

    demo: int
    index: int
    time: float
    signal: str
    strength: float

    def to_dict(self) -> dict:
        return {
            "demo": self.demo,
            "signal": self.signal,
            "index": self.index,
            "time": round(self.time, 6),
            "strength": round(self.strength, 6),
        }


#: Automatic contact detection needs a force contrast of at least this many noise levels.
NOISE_CONTRAST_FACTOR = 10.0


def _sigma_samples(t: NDArray[np.float64], seconds: float) -> float:
    dt = float(np.median(np.diff(t)))
    return max(seconds / dt, 0.0)


@dataclass(frozen=True)
class PathCurvature:
    """Arc-length curvature profile of one demonstration (see :func:`path_curvature`).

    Attributes
    ----------
    node_index : ndarray, shape (M,)
        Sample index at which each arc-length node was emitted.
    node_arc : ndarray, shape (M,)
        Arc length (m) of each node, ``step`` apart.
    nodes : ndarray, shape (M, 3)
        Node positions (m).
    turn : ndarray, shape (M,)
        Turning angle (rad) at each node over an arc of ``2·chord``.
    curvature : ndarray, shape (N,)
        Per sample, ``turn / (2·chord)`` (rad/m) of the node in effect.
    """

    node_index: NDArray[np.intp]
    node_arc: NDArray[np.float64]
    nodes: NDArray[np.float64]
    turn: NDArray[np.float64]
    curvature: NDArray[np.float64]


def _arc_nodes(p: NDArray[np.float64], step: float, split: int | None = None) -> NDArray[np.intp]:
    """Indices where the path has moved ``step`` from the previous node (loop per node).

    With ``split``, the distance is ``‖Δ[:split]‖ + ‖Δ[split:]‖`` (eq. 6.1 on a combined
    ``[p, α ρ]`` path), else the Euclidean norm of the whole row."""
    n = p.shape[0]
    idx = [0]
    i = 0
    chunk = 256
    while i < n - 1:
        j0 = i + 1
        found = -1
        while j0 < n:
            j1 = min(n, j0 + chunk)
            diff = p[j0:j1] - p[i]
            if split is None:
                d = np.linalg.norm(diff, axis=1)
            else:
                d = np.linalg.norm(diff[:, :split], axis=1) + np.linalg.norm(
                    diff[:, split:], axis=1
                )
            hit = np.flatnonzero(d >= step)
            if hit.size:
                found = j0 + int(hit[0])
                break
            j0 = j1
        if found < 0:
            break
        idx.append(found)
        i = found
    return np.asarray(idx, dtype=np.intp)


def path_curvature(
    demo: Demonstration,
    *,
    step: float = 0.005,
    chord: float = 0.015,
    time_smooth: float = 0.03,
) -> PathCurvature:
    """Turning angle of the path per arc length, robust to noise and pauses.

    Parameters
    ----------
    demo : Demonstration
    step : float
        Arc-length node spacing (m), default 5 mm (well above the smoothed noise).
    chord : float
        Half-width (m) of the arc over which the turning angle is measured, default 15 mm.
    time_smooth : float
        Gaussian smoothing of the positions in time (s, standard deviation), default 30 ms.

    Returns
    -------
    PathCurvature
    """
    if not (step > 0 and chord >= step):
        raise SegmentationError(f"curvature: need 0 < step <= chord, got {step}, {chord}")
    p = demo.positions
    sig = _sigma_samples(demo.t, time_smooth)
    if sig > 0:
        p = gaussian_filter1d(p, sig, axis=0, mode="nearest")
    node_idx = _arc_nodes(p, step)
    nodes = p[node_idx]
    m = nodes.shape[0]
    w = max(1, int(round(chord / step)))
    turn = chord_turns(nodes, w)
    which = np.clip(np.searchsorted(node_idx, np.arange(demo.n), side="right") - 1, 0, m - 1)
    return PathCurvature(
        node_index=node_idx,
        node_arc=np.arange(m) * step,
        nodes=nodes,
        turn=turn,
        curvature=turn[which] / (2 * w * step),
    )


def curvature_candidates(
    demo: Demonstration,
    demo_index: int = 0,
    *,
    step: float = 0.005,
    chord: float = 0.015,
    time_smooth: float = 0.03,
    min_turn_deg: float = 20.0,
    min_distance: float = 0.03,
    speed_smooth: float = 0.1,
) -> list[Candidate]:
    """Sharp turns of the path (§6.3.2 "sharp turns in the curvature").

    Parameters
    ----------
    demo : Demonstration
    demo_index : int
        Index stored in the candidates.
    step, chord, time_smooth : float
        See :func:`path_curvature`.
    min_turn_deg : float
        Peak prominence of the turning angle (degrees), default 35°: a turn must stand out
        of its surroundings by this much.
    min_distance : float
        Minimum arc length (m) between two turns, default 3 cm (peaks closer than that are
        one turn; the most prominent is kept).

    speed_smooth : float
        Gaussian smoothing (s) of the poses for the speed (:func:`pose_speed`, eq. 6.1: a
        rotation counts as motion) used to place the boundary in time, default 0.1 s.

    Returns
    -------
    list of Candidate
        The sample of each candidate is the middle of the slowest stretch (speed within 15 %
        of the local range above its minimum) between the two nodes around the turn
        (± ``step``), so a pause at a corner puts the boundary in the middle of the pause.
    """
    if not (0 < min_turn_deg < 180):
        raise SegmentationError(
            f"curvature: min_turn_deg (--min-turn) must be in (0, 180) degrees, got {min_turn_deg}"
        )
    pc = path_curvature(demo, step=step, chord=chord, time_smooth=time_smooth)
    return turn_candidates(
        demo,
        demo_index,
        pc.turn,
        pc.node_index,
        "curvature",
        min_turn_deg=min_turn_deg,
        min_nodes=max(1, int(round(min_distance / step))),
        speed=lambda: pose_speed(demo, speed_smooth),
    )


def chord_turns(nodes: NDArray[np.float64], w: int) -> NDArray[np.float64]:
    """Turning angle (rad, shape (M,)) at each of the ``M`` arc-length ``nodes`` (M, D):
    the angle between the chords to the nodes ``w`` behind and ``w`` ahead (0 within ``w``
    of the ends)."""
    m = nodes.shape[0]
    turn = np.zeros(m)
    if m > 2 * w:
        back = nodes[w:-w] - nodes[: -2 * w]
        ahead = nodes[2 * w :] - nodes[w:-w]
        cosang = np.einsum("ij,ij->i", back, ahead) / (
            np.linalg.norm(back, axis=1) * np.linalg.norm(ahead, axis=1)
        )
        turn[w:-w] = np.arccos(np.clip(cosang, -1.0, 1.0))
    return turn


def turn_candidates(
    demo: Demonstration,
    demo_index: int,
    turn: NDArray[np.float64],
    node_index: NDArray[np.intp],
    signal: str,
    *,
    min_turn_deg: float,
    min_nodes: int,
    speed: Callable[[], NDArray[np.float64]],
) -> list[Candidate]:
    """Candidates at the peaks of a turning-angle profile (prominence ``min_turn_deg``,
    at least ``min_nodes`` nodes apart), each placed in the middle of the slowest stretch of
    ``speed()`` (m/s per sample) between the neighbouring nodes — humans slow down in
    corners; a pause there puts the boundary in its middle, a pause further along the
    stroke, beyond one node, does not pull it. Strength: the prominence (rad)."""
    if turn.size < 3:
        return []
    peaks, props = find_peaks(turn, prominence=np.deg2rad(min_turn_deg), distance=min_nodes)
    if not peaks.size:
        return []
    v = speed()
    m = node_index.shape[0]
    out = []
    for k, prom in zip(peaks, props["prominences"], strict=True):
        a = int(node_index[max(k - 1, 0)])
        b = int(node_index[min(k + 1, m - 1)])
        idx = slowest_middle(v, a, b)
        out.append(Candidate(demo_index, idx, float(demo.t[idx]), signal, float(prom)))
    return out


def slowest_middle(speed: NDArray[np.float64], a: int, b: int) -> int:
    """Middle of the slowest stretch of ``speed[a:b+1]`` (within 15 % of its range above the
    minimum): where a turn between the samples ``a`` and ``b`` happens (a pause there puts it
    in the middle of the pause)."""
    v = speed[a : b + 1]
    low = v <= v.min() + 0.15 * (v.max() - v.min())
    j = int(np.argmin(v))
    lo = j - int(np.argmin(low[j::-1])) + 1 if not low[: j + 1].all() else 0
    hi = j + int(np.argmin(low[j:])) if not low[j:].all() else len(v)
    return a + (lo + hi - 1) // 2


def accumulated_rotation(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """``ρ_k = Σ_{j<k} log(R_{j+1} R_jᵀ)`` (rad), shape (N, 3), of rotations ``R`` (N, 3, 3):
    exact for a rotation about a fixed axis, and continuous everywhere."""
    inc = so3_log(np.einsum("nij,nkj->nik", R[1:], R[:-1]))
    return np.concatenate([np.zeros((1, 3)), np.cumsum(inc, axis=0)], axis=0)


def angular_speed(demo: Demonstration, time_smooth: float) -> tuple[NDArray[np.float64], float]:
    """Angular speed ``‖ω‖`` (rad/s, shape (N,)) from the accumulated rotation smoothed in
    time (Gaussian, ``time_smooth`` s), and the noise level of ``ω`` (rad/s; estimated from
    the recording)."""
    rho = accumulated_rotation(demo.poses[:, :3, :3])
    sig = _sigma_samples(demo.t, time_smooth)
    dt = float(np.median(np.diff(demo.t)))
    rs = gaussian_filter1d(rho, sig, axis=0, mode="nearest") if sig > 0 else rho
    w = np.linalg.norm(np.gradient(rs, demo.t, axis=0), axis=1)
    return w, float(np.linalg.norm(white_noise_std(rho))) * derivative_gain(sig, dt)


def pose_speed(
    demo: Demonstration, time_smooth: float, alpha: float = 0.2, gate: float = 3.0
) -> NDArray[np.float64]:
    """Speed of the pose in the distance of eq. 6.1, ``‖v‖ + α‖ω‖`` (m/s, α in m/rad), from
    poses smoothed in time (Gaussian, ``time_smooth`` s); ``‖v‖`` for position-only demos.

    A pure rotation is motion, not a pause: the position curvature places a turn at the
    slowest stretch of this speed, so a turn followed by a rotation is placed where the
    translation stops, not in the middle of the rotation. The angular part counts only above
    ``gate`` times its own noise level (:func:`angular_speed`; default 3), so orientation
    noise does not blur the slow stretches of a translation; ``gate=0`` gives the plain sum."""
    v = path_speed(demo, time_smooth)
    if not demo.has_orientation or demo.n < 3:
        return v
    w, noise = angular_speed(demo, time_smooth)
    return v + alpha * np.maximum(w - gate * noise, 0.0)


def path_speed(demo: Demonstration, time_smooth: float) -> NDArray[np.float64]:
    """Speed (m/s) from positions smoothed in time (Gaussian, ``time_smooth`` s)."""
    p = demo.positions
    sig = _sigma_samples(demo.t, time_smooth)
    if sig > 0:
        p = gaussian_filter1d(p, sig, axis=0, mode="nearest")
    return np.linalg.norm(np.gradient(p, demo.t, axis=0), axis=1)


def _hysteresis(x: NDArray[np.float64], on: float, off: float) -> NDArray[np.bool_]:
    """Boolean state: switches on when ``x > on``, off when ``x < off`` (vectorised)."""
    ev = np.zeros(x.shape[0], dtype=np.int8)
    ev[x > on] = 1
    ev[x < off] = -1
    last = np.where(ev != 0, np.arange(x.shape[0]), -1)
    last = np.maximum.accumulate(last)
    state = np.where(last >= 0, ev[np.maximum(last, 0)], -1)
    return state > 0


def _runs(mask: NDArray[np.bool_]) -> NDArray[np.intp]:
    """``(R, 2)`` start / end (exclusive) indices of the True runs of ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.stack([np.flatnonzero(d == 1), np.flatnonzero(d == -1)], axis=1)


def _debounce(
    mask: NDArray[np.bool_], t: NDArray[np.float64], min_on: float, min_gap: float
) -> NDArray[np.bool_]:
    out = mask.copy()
    n = t.shape[0]
    for a, b in _runs(~out):  # fill short gaps between contacts
        if 0 < a and b < n and t[b] - t[a - 1] < min_gap:
            out[a:b] = True
    for a, b in _runs(out):  # drop short contacts
        if t[b - 1] - t[a] < min_on:
            out[a:b] = False
    return out


def contact_state(
    demo: Demonstration,
    *,
    on: float | None = None,
    off: float | None = None,
    time_smooth: float = 0.03,
    min_contrast: float = 2.0,
    min_duration: float = 0.2,
    min_gap: float | None = None,
    noise_factor: float = NOISE_CONTRAST_FACTOR,
) -> tuple[NDArray[np.bool_], NDArray[np.float64], float, float]:
    """Contact state from the force magnitude ``‖f‖`` with hysteresis.

    Parameters
    ----------
    demo : Demonstration
        Must have a wrench.
    on, off : float, optional
        Thresholds (N). Default: with baseline ``b`` (5th percentile of the smoothed ``‖f‖``)
        and contact level ``c`` (99th percentile), ``on = b + 0.3 (c - b)`` and
        ``off = b + 0.2 (c - b)``.
    time_smooth : float
        Gaussian smoothing of ``‖f‖`` in time (s), default 30 ms.
    min_contrast : float
        With automatic thresholds, no contact is detected unless ``c - b`` ≥ this (N) and
        ≥ ``noise_factor`` × the noise of the smoothed ``‖f‖`` (estimated from the recording,
        :func:`~sctlearn.segment.noise.white_noise_std`): the release threshold is then at
        least ``0.2 · noise_factor`` = 2 noise levels above the baseline, so noise alone
        does not flicker across it.
    min_duration : float
        Contacts shorter than this (s) are ignored.
    min_gap : float, optional
        Gaps between contacts shorter than this (s) are filled (one physical contact whose
        force dips below the release threshold for a moment): the pipeline passes the
        minimum segment length. Default: ``min_duration``.
    noise_factor : float
        See ``min_contrast``, default :data:`NOISE_CONTRAST_FACTOR`.

    Returns
    -------
    state : ndarray of bool, shape (N,)
    force : ndarray, shape (N,)
        Smoothed force magnitude (N).
    on, off : float
        Thresholds used (N; NaN when no contact was possible).
    """
    if demo.wrench is None:
        raise SegmentationError(f"{demo.source.path or 'demo'}: no wrench for contact detection")
    f = np.linalg.norm(demo.wrench[:, :3], axis=1)
    sig = _sigma_samples(demo.t, time_smooth)
    noise = smoothed_noise_std(float(white_noise_std(f)), sig)
    if sig > 0:
        f = gaussian_filter1d(f, sig, mode="nearest")
    if on is None or off is None:
        b, c = np.percentile(f, [5, 99])
        if c - b < max(min_contrast, noise_factor * noise):
            return np.zeros(demo.n, dtype=bool), f, float("nan"), float("nan")
        on = b + 0.3 * (c - b) if on is None else on
        off = b + 0.2 * (c - b) if off is None else off
    if off > on:
        raise SegmentationError(f"contact thresholds: off ({off}) must not exceed on ({on})")
    state = _hysteresis(f, float(on), float(off))
    state = _debounce(state, demo.t, min_duration, min_duration if min_gap is None else min_gap)
    return state, f, float(on), float(off)


def wrench_informative(demo: Demonstration) -> tuple[bool, str]:
    """Whether a demo's wrench can carry contact information
    (:func:`sctlearn.io.checks.check_wrench`, without its warning).

    Returns
    -------
    ok : bool
        False when there is no wrench, or it is all zero, constant or held at one value.
    reason : str
        ``"no wrench"``, ``"all zero"``, ``"constant"``, ``"held"`` or ``""``.
    """
    from sctlearn.io.checks import check_wrench

    res = check_wrench(demo, warn=False)
    return res.informative, res.reason


def contact_candidates(
    demo: Demonstration,
    demo_index: int = 0,
    *,
    rise_level: float = 0.1,
    fall_level: float = 0.25,
    **kwargs: float | None,
) -> list[Candidate]:
    """Rising and falling edges of the contact state (§6.3.2 "contact forces at rising and
    falling edges").

    The contact intervals come from :func:`contact_state` (keyword arguments go there); each
    edge is then placed where the force crosses a level between the baseline ``b`` and the
    contact level ``c`` (5th / 99th percentiles of the smoothed ``‖f‖``): a rising edge where
    the force last leaves ``b + rise_level (c - b)`` before the contact is detected (the
    start of the ramp), a falling edge where it last drops below ``b + fall_level (c - b)``
    (releases decay slowly, so the knee at the baseline would be late).

    Parameters
    ----------
    demo : Demonstration
    demo_index : int
    rise_level, fall_level : float
        Fractions of the force contrast locating the edges, defaults 0.1 and 0.25 (0.25 was
        chosen on the Figueroa rim-wiping demos; see docs/segment.md).
    """
    state, f, on, off = contact_state(demo, **kwargs)  # type: ignore[arg-type]
    out: list[Candidate] = []
    runs = _runs(state)
    if not runs.size:
        return out
    b, c = np.percentile(f, [5, 99])
    contrast = float(c - b)
    rise = b + rise_level * contrast
    fall = b + fall_level * contrast
    for k, (a, e) in enumerate(runs):
        lo = runs[k - 1][1] if k > 0 else 0  # do not move past the previous contact
        hi = runs[k + 1][0] if k + 1 < len(runs) else demo.n
        if a > 0:
            below = np.flatnonzero(f[lo:a] <= rise)
            i = int(lo + below[-1] + 1) if below.size else int(a)
            i = min(max(i, 1), a)
            out.append(Candidate(demo_index, i, float(demo.t[i]), "contact_on", contrast))
        if e < demo.n:
            # up to where the force is back near the baseline (not into the next ramp)
            back = np.flatnonzero(f[e:hi] <= rise)
            stop = int(e + back[0]) if back.size else hi
            above = np.flatnonzero(f[a:stop] >= fall)
            j = int(a + above[-1] + 1) if above.size else int(e)
            j = min(max(j, a + 1), demo.n - 1)
            out.append(Candidate(demo_index, j, float(demo.t[j]), "contact_off", contrast))
    return out


def event_candidates(demo: Demonstration, demo_index: int = 0) -> list[Candidate]:
    """Gripper closing / opening edges and trigger presses as candidates.

    The gripper opening is thresholded with hysteresis at 40 % / 60 % of its range (when the
    range exceeds 5 % of its maximum magnitude).
    """
    out = []
    if demo.gripper is not None:
        g = demo.gripper
        lo, hi = float(np.min(g)), float(np.max(g))
        if hi - lo > 0.05 * max(abs(hi), abs(lo), 1e-9):
            opened = _hysteresis(g, lo + 0.6 * (hi - lo), lo + 0.4 * (hi - lo))
            ch = np.flatnonzero(np.diff(opened.astype(np.int8)))
            for i in ch + 1:
                sig = "gripper_open" if opened[i] else "gripper_close"
                out.append(Candidate(demo_index, int(i), float(demo.t[i]), sig, 1.0))
    for tt in demo.triggers:
        if demo.t[0] < tt <= demo.t[-1]:
            i = int(np.searchsorted(demo.t, tt, side="left"))
            out.append(Candidate(demo_index, i, float(demo.t[i]), "trigger", 1.0))
    return out


#: Rank of a family when candidates compete (lower wins); inside the ``turn`` family the
#: strength (turning angle, rad, for all three signals) decides.
FAMILY_RANK = {
    "trigger": 0,
    "gripper_close": 1,
    "gripper_open": 2,
    "contact_on": 3,
    "contact_off": 4,
    "turn": 5,
    "hold": 6,
}


def _rank(c: Candidate) -> tuple[int, float, int]:
    return FAMILY_RANK[FAMILY[c.signal]], -c.strength, PRIORITY[c.signal]


def enforce_min_length(
    candidates: Iterable[Candidate],
    t: NDArray[np.float64],
    min_length: float,
    dropped: list[tuple[Candidate, str]] | None = None,
) -> list[Candidate]:
    """Keep candidates at least ``min_length`` seconds from each other and from both ends.

    Competing candidates are resolved by :data:`FAMILY_RANK` (events, then contact edges,
    then turns), then strength, then :data:`PRIORITY`. Returns them sorted
    by index. With ``dropped``, each discarded candidate is appended with the reason.
    """
    kept: list[Candidate] = []
    t0, t1 = float(t[0]), float(t[-1])
    for c in sorted(candidates, key=_rank):
        if c.time - t0 < min_length or t1 - c.time < min_length:
            if dropped is not None:
                end = "start" if c.time - t0 < min_length else "end"
                dropped.append((c, f"within the minimum length {min_length:g} s of the {end}"))
            continue
        rival = next((k for k in kept if abs(c.time - k.time) < min_length), None)
        if rival is None:
            kept.append(c)
        elif dropped is not None:
            dropped.append(
                (
                    c,
                    f"within {min_length:g} s of a stronger {rival.signal} candidate at "
                    f"{rival.time:.2f} s (minimum segment length)",
                )
            )
    return sorted(kept, key=lambda c: c.index)
