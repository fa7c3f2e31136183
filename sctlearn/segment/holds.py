"""Hold phases: a rest that every demonstration makes at the same place (thesis §6.3.2).

A phase in which the hand holds still — the bottle held tilted while the liquid runs, the cup
held up after the lift — has no turn, no contact edge and no event: only the motion stopping
and (unless the recording ends) resuming marks it. A single pause is not a phase (humans
stop for a moment anywhere, and pauses never split a stroke); a rest becomes a **hold
phase** when, like every other boundary, the consensus finds it in all demonstrations:

1. **Rests per demo** (:func:`motion_rests`): the pose speed of eq. 6.1
   (:func:`~sctlearn.segment.candidates.pose_speed`) is below :data:`REST_NOISE_FACTOR` ×
   its own noise level (estimated from the recording). Where exactly a stroke stops is
   extrapolated, not thresholded: the speed of a smooth (jerk-limited) stop falls as the
   square of the time left, so √speed falls linearly; a line fitted to √speed over the
   stroke's deceleration between 10 % and 30 % of its peak speed (:data:`FIT_BAND`; above
   the noise, below the bulk of the stroke) reaches zero at the stop. The same on the next
   stroke's acceleration gives the restart. A min-jerk tail that stays below any threshold
   for a third of a second is then no longer a rest of its own, and a reversal (tilt →
   untilt with no hold) is a rest of zero length.
2. **Common rests** (:func:`hold_boundaries`): a rest of the reference demo matched, in every
   other demo, by the longest rest whose aligned phase interval (stop to restart) overlaps
   the reference's or whose stop or restart is within the consensus window of the
   reference's (DTW aligns motion, not the inside of a long rest: a short pause next to a
   hold can be aligned into it); a trailing rest —
   the recording ends still — by the other demos' trailing rest. The leading rest (before
   the first motion) is never a phase.
3. **Hold rule**: a common rest is a hold phase when its **median** duration over the demos
   is at least the minimum segment length (a single long pause in one demo is not enough, a
   zero-length hold in one demo — the pour finished during the tilt — does not veto it), and
   no event or contact boundary lies inside it in any demo (a gripper closing while the hand
   rests already opens a phase). Its boundaries are each demo's stop (signal ``hold``) and
   restart (``hold_end``; none for a trailing rest). Where a demo's rest is shorter than the
   minimum length, its two boundaries are placed the minimum length apart, centred on the
   middle of the rest samples between the two strokes (:attr:`Rest.slowest`; a reversal
   with no hold is a momentary stop). A turn boundary inside the
   hold in most demos (the reversal of a tilt, placed in the middle of the pause) is the
   same change and is replaced.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.io.demonstration import Demonstration
from sctlearn.segment.candidates import (
    FAMILY,
    Candidate,
    _runs,
    accumulated_rotation,
    pose_speed,
    slowest_middle,
)
from sctlearn.segment.consensus import Decision
from sctlearn.segment.document import Boundary
from sctlearn.segment.noise import (
    derivative_gain,
    sigma_samples,
    smooth,
    smoothed_noise_std,
    white_noise_std,
)

__all__ = [
    "Rest",
    "motion_rests",
    "hold_boundaries",
    "add_holds",
    "REST_NOISE_FACTOR",
    "FIT_BAND",
]

#: The hand rests where its pose speed is below this many times the speed's noise level.
REST_NOISE_FACTOR = 6.0

#: Fractions of a stroke's peak speed between which √speed is extrapolated to the stop (the
#: last stretch before the speed falls below the lower one: the tangent there).
FIT_BAND = (0.1, 0.3)


@dataclass(frozen=True)
class Rest:
    """One rest of a demonstration (between two strokes, or at the end).

    Attributes
    ----------
    stop, start : float
        Extrapolated time (s) the motion stops / resumes; ``start`` is the last sample's time
        for a trailing rest. ``start < stop`` for a momentary stop (a reversal).
    trailing : bool
        The recording ends in this rest.
    slowest : float
        Where a short stop is (s): the middle of the samples at rest (speed within the
        noise threshold) between the two strokes, or, when the speed never gets that low,
        of the slowest stretch between their peaks
        (:func:`~sctlearn.segment.candidates.slowest_middle`).
    """

    stop: float
    start: float
    trailing: bool
    slowest: float

    @property
    def duration(self) -> float:
        """Rest length (s), 0 for a momentary stop."""
        return max(self.start - self.stop, 0.0)

    @property
    def middle(self) -> float:
        return 0.5 * (self.stop + self.start)


def _zero_crossing(t: NDArray[np.float64], v: NDArray[np.float64], fallback: float) -> float:
    """Where the line fitted to √v over ``t`` reaches zero (``fallback`` if not defined)."""
    if t.shape[0] < 3:
        return fallback
    b, a = np.polyfit(t, np.sqrt(v), 1)
    if abs(b) < 1e-12:
        return fallback
    return float(-a / b)


def _split(v: NDArray[np.float64], a: int, b: int, lo: float) -> list[tuple[int, int]]:
    """Split the moving run ``[a, b)`` at every speed minimum below ``lo`` × the smaller of
    the peaks on either side (two strokes with a momentary stop between them: a reversal)."""
    if b - a < 3:
        return [(a, b)]
    m = a + 1 + int(np.argmin(v[a + 1 : b - 1]))
    if v[m] < lo * min(v[a:m].max(), v[m + 1 : b].max()):
        return _split(v, a, m, lo) + _split(v, m + 1, b, lo)
    return [(a, b)]


def _corner(X: NDArray[np.float64], j: int, j2: int, noise: float) -> int:
    """The corner of the pose path between the speed peaks ``j`` and ``j2``: the middle of
    the samples whose summed distance to ``X[j]`` and ``X[j2]`` is within three noise levels
    of its maximum (the end of a reversal, the vertex of a turn, the middle of a rest)."""
    d = np.linalg.norm(X[j : j2 + 1] - X[j], axis=1) + np.linalg.norm(X[j : j2 + 1] - X[j2], axis=1)
    near = np.flatnonzero(d >= d.max() - 3.0 * noise)
    return j + int(round(0.5 * (near[0] + near[-1])))


def _stroke_end(
    t: NDArray[np.float64],
    v: NDArray[np.float64],
    a: int,
    b: int,
    lo: float,
    hi: float,
    thr: float,
    *,
    forward: bool,
) -> float:
    """Extrapolated end (``forward``) or start of the stroke ``[a, b)``: the zero of the line
    fitted to √v on the contiguous stretch from the peak outwards while ``v ≥ lo·peak``,
    over its samples with ``v ≤ hi·peak`` (clipped between the peak and the demo's ends).
    For a slow stroke whose band reaches below the rest threshold ``thr``, the band is
    moved up to start at ``thr`` (its width kept)."""
    j = a + int(np.argmax(v[a:b]))
    p = float(v[j])
    v_lo = max(lo * p, thr)
    v_hi = v_lo + (hi - lo) * p
    idx = np.arange(j, b) if forward else np.arange(j, a - 1, -1)
    below = np.flatnonzero(v[idx] < v_lo)
    idx = idx[: below[0]] if below.size else idx
    idx = idx[v[idx] <= v_hi]
    edge = float(t[b - 1] if forward else t[a])
    x = _zero_crossing(t[idx], v[idx], edge)
    if forward:
        return float(min(max(x, t[j]), t[-1]))
    return float(max(min(x, t[j]), t[0]))


def motion_rests(
    demo: Demonstration, *, speed_smooth: float = 0.1, alpha: float = se3.ALPHA
) -> list[Rest]:
    """Rests of one demonstration after its first motion (see the module docstring).

    Parameters
    ----------
    demo : Demonstration
    speed_smooth : float
        Gaussian smoothing (s) of the poses for the speed, default 0.1 s.
    alpha : float
        Rotation weight of eq. 6.1 (m/rad).

    Returns
    -------
    list of Rest
        In time order; the last is ``trailing`` when the recording ends at rest.
    """
    if demo.n < 5:
        return []
    t = demo.t
    # the angular part of the speed is already gated by its own noise: the translational
    # noise is the floor
    v = pose_speed(demo, speed_smooth, alpha)
    sig = sigma_samples(t, speed_smooth)
    dt = float(np.median(np.diff(t)))
    noise = float(np.linalg.norm(white_noise_std(demo.positions))) * derivative_gain(sig, dt)
    thr = REST_NOISE_FACTOR * max(noise, 1e-12)
    X = demo.positions
    if demo.has_orientation:
        X = np.concatenate([X, alpha * accumulated_rotation(demo.poses[:, :3, :3])], axis=1)
    x_noise = smoothed_noise_std(float(np.linalg.norm(white_noise_std(X))), sig)
    X = smooth(X, sig)
    lo, hi = FIT_BAND
    strokes: list[tuple[int, int]] = []
    for a, b in _runs(v > thr):
        # noise crossings are not strokes
        strokes += [ab for ab in _split(v, int(a), int(b), lo) if v[ab[0] : ab[1]].max() > 2 * thr]
    out: list[Rest] = []
    for k, (a, b) in enumerate(strokes):
        stop = _stroke_end(t, v, a, b, lo, hi, thr, forward=True)
        j = a + int(np.argmax(v[a:b]))
        if k + 1 < len(strokes):
            a2, b2 = strokes[k + 1]
            start = _stroke_end(t, v, a2, b2, lo, hi, thr, forward=False)
            slow = float(t[_corner(X, j, a2 + int(np.argmax(v[a2:b2])), x_noise)])
            out.append(Rest(stop, start, False, slow))
        elif b < demo.n:
            out.append(Rest(stop, float(t[-1]), True, float(t[slowest_middle(v, j, demo.n - 1)])))
    return out


def _index(t: NDArray[np.float64], time: float) -> int:
    return int(np.clip(np.searchsorted(t, time, side="left"), 1, t.shape[0] - 1))


def hold_boundaries(
    rests: Sequence[Sequence[Rest]],
    phase: Sequence[NDArray[np.float64]],
    times: Sequence[NDArray[np.float64]],
    boundaries: Sequence[Boundary],
    *,
    reference: int,
    window: float,
    min_length: float,
) -> list[tuple[list[Candidate], list[Candidate] | None, list[int]]]:
    """Hold phases common to every demo (see the module docstring).

    Parameters
    ----------
    rests : per demo, its :func:`motion_rests`.
    phase, times : per demo, the aligned phase and the timestamps of every sample.
    boundaries : the consensus boundaries (:class:`~sctlearn.segment.document.Boundary`).
    reference : the alignment's reference demo.
    window : consensus window (phase units).
    min_length : minimum segment length (s).

    Returns
    -------
    list of (stops, starts, replaced)
        Per hold: one ``hold`` candidate per demo (the motion stops), one ``hold_end`` per
        demo (it resumes; None for a trailing hold) and the indices of the turn boundaries
        inside the hold that it replaces.
    """
    h = len(rests)
    out: list[tuple[list[Candidate], list[Candidate] | None, list[int]]] = []

    def edge_phases(i: int, r: Rest) -> NDArray[np.float64]:
        return np.array([phase[i][_index(times[i], x)] for x in (r.stop, r.start)])

    for r0 in rests[reference]:
        s0 = edge_phases(reference, r0)
        match: list[Rest] = []
        for i in range(h):
            best = None
            if i == reference:
                best = r0
            else:
                cand = [r for r in rests[i] if r.trailing == r0.trailing]
                if cand and r0.trailing:  # the recording's end: one per demo
                    best = cand[0]
                elif cand:
                    ph = [edge_phases(i, r) for r in cand]
                    overlap = [min(p[1], s0[1]) - max(p[0], s0[0]) for p in ph]
                    d = [float(np.min(np.abs(p - s0))) for p in ph]
                    ok = [k for k in range(len(cand)) if overlap[k] > 0 or d[k] <= window]
                    if ok:  # the longest: a short pause next to the hold is not it
                        best = cand[max(ok, key=lambda k: cand[k].duration)]
            if best is None:
                break
            match.append(best)
        if len(match) < h:
            continue
        if float(np.median([r.duration for r in match])) < min_length:
            continue
        # per demo, the hold's interval: at least min_length, centred on a shorter rest
        spans = []
        for i, r in enumerate(match):
            t = times[i]
            a, b = r.stop, r.start
            if r.trailing:
                a = min(a, float(t[-1]) - min_length)
            elif b - a < min_length:
                a, b = r.slowest - 0.5 * min_length, r.slowest + 0.5 * min_length
            ia = _index(t, a)
            ib = demo_end = t.shape[0] - 1
            if not r.trailing:
                ib = min(_index(t, b), demo_end)
                while ib < demo_end and t[ib] - t[ia] < min_length:
                    ib += 1
            spans.append((ia, ib))
        inside_event = False
        replaced = []
        for k, bd in enumerate(boundaries):
            fam = FAMILY[bd.signal]
            idx = bd.indices
            within = [spans[i][0] <= idx[i] <= spans[i][1] for i in range(h)]
            if fam == "turn":
                if 2 * sum(within) > h:
                    replaced.append(k)
            elif any(within):
                inside_event = True
        if inside_event:
            continue
        stops = [
            Candidate(i, ia, float(times[i][ia]), "hold", match[i].duration)
            for i, (ia, _) in enumerate(spans)
        ]
        starts = None
        if not r0.trailing:
            starts = [
                Candidate(i, ib, float(times[i][ib]), "hold_end", match[i].duration)
                for i, (_, ib) in enumerate(spans)
            ]
        out.append((stops, starts, replaced))
    return out


def add_holds(
    demos: Sequence[Demonstration],
    boundaries: list[Boundary],
    phase: Sequence[NDArray[np.float64]],
    *,
    reference: int,
    window: float,
    min_length: float,
    decisions: list[list[Decision]] | None = None,
) -> list[Boundary]:
    """The consensus ``boundaries`` plus the hold phases every demo shares.

    A hold whose boundaries would leave a segment shorter than ``min_length`` or cross a
    boundary in some demo is not added (the boundaries it would replace stay). With
    ``decisions`` (per demo, :class:`~sctlearn.segment.consensus.Decision`), the hold
    candidates are appended and the members of replaced turn boundaries marked dropped.

    Returns
    -------
    list of Boundary
        Sorted by the first demo's index.
    """
    times = [d.t for d in demos]
    h = len(demos)
    rests = [motion_rests(d) for d in demos]
    found = hold_boundaries(
        rests, phase, times, boundaries, reference=reference, window=window, min_length=min_length
    )
    current = list(boundaries)
    for stops, starts, replaced in found:
        gone = [boundaries[k] for k in replaced]
        keep = [b for b in current if not any(b is g for g in gone)]
        new = [_boundary(stops, phase, reference)]
        if starts is not None:
            new.append(_boundary(starts, phase, reference))
        ok = True
        for j in range(h):
            t = times[j]
            idx = sorted([b.indices[j] for b in keep] + [b.indices[j] for b in new])
            cuts = [0, *idx, len(t) - 1]
            if any(t[b] - t[a] < min_length for a, b in zip(cuts[:-1], cuts[1:], strict=True)):
                ok = False
                break
        if ok:  # the same order in every demo
            order = [
                tuple(np.argsort([b.indices[j] for b in keep + new], kind="stable"))
                for j in range(h)
            ]
            ok = len(set(order)) == 1
        outcome = "kept" if ok else "dropped"
        if decisions is not None:
            for c in [*stops, *(starts or [])]:
                dd = Decision(c, float(phase[c.demo][c.index]))
                dd.status = outcome
                dd.reason = (
                    "hold: a rest every demo shares (median length ≥ the minimum length)"
                    if ok
                    else "hold: a rest every demo shares, but its boundaries would leave a "
                    "segment shorter than the minimum length or cross another boundary"
                )
                decisions[c.demo].append(dd)
            if ok:
                for g in gone:
                    for m in g.members:
                        for dd in decisions[m["demo"]]:
                            c = dd.candidate
                            if (c.index, c.signal) == (m["index"], m["signal"]):
                                dd.status = "dropped"
                                dd.reason = (
                                    "matched in every demo, then replaced: the turn lies "
                                    "inside a hold (the hold's own boundaries mark it)"
                                )
        if ok:
            current = keep + new
    return sorted(current, key=lambda b: b.indices[0])


def _boundary(
    cands: Sequence[Candidate], phase: Sequence[NDArray[np.float64]], reference: int
) -> Boundary:
    return Boundary(
        signal=cands[0].signal,
        demo=reference,
        indices=[c.index for c in cands],
        times=[c.time for c in cands],
        phase=float(np.mean([phase[c.demo][c.index] for c in cands])),
        members=[c.to_dict() for c in cands],
    )
