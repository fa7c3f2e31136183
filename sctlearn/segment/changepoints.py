"""In-contact change points: a new phase that starts while the hand stays in contact.

Pressing down on a handle and then pulling it, or grasping and then lifting, keeps the
contact force high throughout, so the contact edges of
:func:`~sctlearn.segment.candidates.contact_candidates` have nothing to mark. What changes is
the *direction* of the force exerted on the object (in the object frame) and the direction
in which the hand moves. Inside every contact interval this module runs a change-point
detection (:class:`ruptures.Binseg`, least-squares cost ``l2``), separately on

* ``u_F = f / ‖f‖`` — the force direction (in the demo's frame; the object's with
  ``--object``), zero where ``‖f‖`` is within the noise;
* ``u_v = v / ‖v‖`` — the direction of motion, where the hand moves faster than its noise
  level; while it rests, the last direction of motion is kept, and before the first motion
  inside the contact the first in-contact direction (a rest is not a phase; the change from
  the approach to the first in-contact motion is the contact edge itself),

smoothed in time (``time_smooth``; the velocity 2.5× longer) and decimated to one sample per
``time_smooth`` so that neighbouring samples are nearly independent, as the ``l2`` cost
assumes.

The penalty (the cost reduction a change must bring) is the larger of the BIC penalty of the
features' own noise (``2 σ² d log n``, σ estimated from the recording) and the reduction a
direction change of ``min_turn_deg`` between two segments of ``min_length`` would give
(``m/2 · (2 sin(θ/2))²``, ``m`` samples per minimum segment), so that slowly drifting
directions are not cut into pieces. The search allows short segments, so that a change at a
contact's edge is placed there; changes within ``min_length`` of the contact's ends belong to
the contact edges and are discarded, and of two changes closer than ``min_length`` the smaller
turn goes. A change where the mean direction of the segments on either side does not turn by
``min_turn_deg`` is merged away (weakest first), and so is a drift: across a change the
direction (mean over ``min_length`` on each side) must turn by ``min_turn_deg`` more than twice
the turn inside either side (between its halves) — a circular wipe turns steadily and is one
phase. A motion change is moved back to the slowest
sample of the preceding ``min_length`` (a new stroke's direction only shows once it is fast
enough); a force change and a motion change closer than ``min_length`` are one change, placed
at the force change. A candidate's strength is the largest turn (rad), comparable to the
turning angle of the path candidates.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import SegmentationError
from sctlearn.io.demonstration import Demonstration
from sctlearn.segment.candidates import Candidate, _runs, contact_state
from sctlearn.segment.noise import (
    derivative_gain,
    sigma_samples,
    smooth,
    smoothed_noise_std,
    white_noise_std,
)

__all__ = ["contact_change_candidates", "direction_features", "MOVING_NOISE_FACTOR"]

#: A direction is defined where the vector exceeds this many times its smoothed noise.
MOVING_NOISE_FACTOR = 6.0

#: The velocity is smoothed this many times longer than the force: differentiation amplifies
#: the position noise, and short in-contact strokes (1 cm in a second) are slow.
VELOCITY_SMOOTH_FACTOR = 2.5


def _unit(x: NDArray[np.float64], noise: float) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    n = np.linalg.norm(x, axis=1)
    ok = n > MOVING_NOISE_FACTOR * noise
    u = np.zeros_like(x)
    u[ok] = x[ok] / n[ok, None]
    return u, ok


def direction_features(
    demo: Demonstration, *, time_smooth: float = 0.1
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Per-sample force and motion directions of a demo (see the module docstring).

    Returns
    -------
    features : ndarray, shape (N, 6)
        ``[u_F, u_v]``.
    moving : ndarray of bool, shape (N,)
        Where the hand moves faster than :data:`MOVING_NOISE_FACTOR` × its velocity noise.
    """
    if demo.wrench is None:
        raise SegmentationError(f"{demo.source.path or 'demo'}: no wrench for change points")
    dt = float(np.median(np.diff(demo.t)))
    sig = sigma_samples(demo.t, time_smooth)
    f_raw = demo.wrench[:, :3]
    f = smooth(f_raw, sig)
    nf = smoothed_noise_std(float(np.linalg.norm(white_noise_std(f_raw))), sig)
    uf, _ = _unit(f, nf)
    p_raw = demo.positions
    sig_v = VELOCITY_SMOOTH_FACTOR * sig
    v = np.gradient(smooth(p_raw, sig_v), demo.t, axis=0)
    nv = float(np.linalg.norm(white_noise_std(p_raw))) * derivative_gain(sig_v, dt)
    uv, moving = _unit(v, nv)
    last = np.maximum.accumulate(np.where(moving, np.arange(demo.n), -1))
    uv = np.where((last >= 0)[:, None], uv[np.maximum(last, 0)], 0.0)
    return np.concatenate([uf, uv], axis=1), moving


def _angle(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        # a direction appears or vanishes (motion starts inside contact): a full change
        return np.pi / 2 if max(na, nb) > 0.5 else 0.0
    return float(np.arccos(np.clip(a @ b / (na * nb), -1.0, 1.0)))


def contact_change_candidates(
    demo: Demonstration,
    demo_index: int = 0,
    *,
    min_length: float = 0.5,
    time_smooth: float = 0.1,
    min_turn_deg: float = 20.0,
    state: NDArray[np.bool_] | None = None,
    **contact_options: Any,
) -> list[Candidate]:
    """Change points of the force and motion directions inside each contact (signal
    ``contact_change``; see the module docstring).

    Parameters
    ----------
    demo : Demonstration
        Must have a wrench.
    demo_index : int
    min_length : float
        Minimum segment duration (s): no change closer than this to another or to the
        contact's ends.
    time_smooth : float
        Smoothing and decimation interval (s), default 0.1 s.
    min_turn_deg : float
        Smallest direction change (degrees) that counts, default 20° (as for the path
        curvature).
    state : ndarray of bool, optional
        Contact state; default :func:`~sctlearn.segment.candidates.contact_state` with
        ``contact_options``.

    Returns
    -------
    list of Candidate
    """
    import ruptures as rpt

    if not (0 < min_turn_deg < 180):
        raise SegmentationError(
            f"contact_change: min_turn_deg must be in (0, 180) degrees, got {min_turn_deg}"
        )
    if state is None:
        state = contact_state(demo, **contact_options)[0]
    runs = _runs(state)
    if not runs.size:
        return []
    feats, moving = direction_features(demo, time_smooth=time_smooth)
    dt = float(np.median(np.diff(demo.t)))
    dec = max(1, int(round(time_smooth / dt)))
    m = max(2, int(np.ceil(min_length / (dec * dt))))
    delta = 2.0 * np.sin(np.deg2rad(min_turn_deg) / 2.0)
    thr = np.deg2rad(min_turn_deg)
    out: list[Candidate] = []
    speed = np.linalg.norm(
        np.gradient(smooth(demo.positions, sigma_samples(demo.t, time_smooth)), demo.t, axis=0),
        axis=1,
    )
    for a0, b0 in runs:
        a, b = int(a0), int(b0)  # changes near the edges are discarded below
        x = feats[a:b:dec].copy()
        # before the first motion inside the contact, the first in-contact direction (not the
        # approach's: the approach -> contact change is the contact edge)
        mv = moving[a:b:dec]
        if mv.any():
            x[: int(np.argmax(mv)), 3:] = x[int(np.argmax(mv)), 3:]
        n = x.shape[0]
        if n < 2 * m:
            continue
        found: list[tuple[int, float, int]] = []  # (decimated index, turn, 0 force / 1 motion)
        for part, cols in ((0, slice(0, 3)), (1, slice(3, 6))):
            xp = x[:, cols]
            bk = _detect(rpt, xp, m, delta, thr)
            for kk, turn in zip(bk, _turns3(xp, bk), strict=True):
                if part == 1:
                    # the direction of a new stroke shows only once it is fast enough: the
                    # stroke started at the slowest sample of the minimum length before
                    lo = max(a, a + (kk - m) * dec)
                    hi = a + kk * dec
                    kk = int(round((lo + int(np.argmin(speed[lo : hi + 1])) - a) / dec))
                found.append((kk, turn, part))
        found.sort()
        merged: list[tuple[int, float, int]] = []
        for f in found:  # a force and a motion change within min_length: one change
            if merged and f[0] - merged[-1][0] < m:
                prev = merged[-1]
                keep = prev if prev[2] == 0 or f[2] == 1 else f  # the force locates it better
                merged[-1] = (keep[0], max(prev[1], f[1]), keep[2])
            else:
                merged.append(f)
        for kk, turn, _ in merged:
            if not m <= kk <= n - m:
                continue
            idx = int(a + kk * dec)
            out.append(Candidate(demo_index, idx, float(demo.t[idx]), "contact_change", turn))
    return out


def _detect(rpt: Any, x: NDArray[np.float64], m: int, delta: float, thr: float) -> list[int]:
    """Binary segmentation of one direction feature (see the module docstring)."""
    n = x.shape[0]
    s2 = float(np.sum(np.asarray(white_noise_std(x)) ** 2))
    pen = max(2.0 * s2 * x.shape[1] * np.log(n), 0.5 * m * delta**2)
    try:
        # short segments are allowed in the search so that a change at a contact edge is
        # placed there (and then discarded) instead of min_length inside
        bk = rpt.Binseg(model="l2", min_size=2, jump=1).fit(x).predict(pen=pen)[:-1]
    except rpt.exceptions.BadSegmentationParameters:
        return []
    bk = [k for k in bk if m <= k <= n - m]
    while len(bk) > 1:  # changes closer than min_length: keep the larger turn
        gaps = np.diff(bk)
        g = int(np.argmin(gaps))
        if gaps[g] >= m:
            break
        tt = _turns3(x, bk)
        bk.pop(g if tt[g] < tt[g + 1] else g + 1)
    while bk:  # a change where the direction does not turn by min_turn_deg is no change
        turns = _turns3(x, bk)
        k = int(np.argmin(turns))
        if turns[k] >= thr:
            break
        bk.pop(k)
    # a change is a step, not a drift: across it, the direction (mean of min_length on each
    # side) turns by min_turn_deg more than twice the turn inside either side (between its
    # halves). A circular wipe turns steadily: every cut fails this; a new stroke passes.
    return [k for k in bk if _sharp(x, k, m, thr)]


def _sharp(x: NDArray[np.float64], k: int, m: int, thr: float) -> bool:
    a, b = x[max(0, k - m) : k], x[k : k + m]
    h_a, h_b = max(1, a.shape[0] // 2), max(1, b.shape[0] // 2)
    across = _angle(a.mean(axis=0), b.mean(axis=0))
    inside = max(
        _angle(a[:h_a].mean(axis=0), a[h_a:].mean(axis=0)) if a.shape[0] > 1 else 0.0,
        _angle(b[:h_b].mean(axis=0), b[h_b:].mean(axis=0)) if b.shape[0] > 1 else 0.0,
    )
    return across >= thr + 2.0 * inside


def _turns3(x: NDArray[np.float64], bk: list[int]) -> list[float]:
    edges = [0, *bk, x.shape[0]]
    means = [x[edges[i] : edges[i + 1]].mean(axis=0) for i in range(len(edges) - 1)]
    return [_angle(means[i], means[i + 1]) for i in range(len(bk))]
