"""Human-like synthetic demonstrations with known phase boundaries (segmentation tests).

Each demo follows a list of nominal waypoints (one straight, slightly bowed stroke per
segment), with per-demo jittered waypoints, a minimum-jerk time profile per stroke, ±30 %
speed variation per stroke, random pauses (at boundaries and inside strokes), 2 mm position
noise, orientation noise, a contact wrench in the segments flagged as contact and, per
stroke, an optional rotation (a stroke with a rotation and no translation is a pure rotation:
tilting, turning). True boundaries are the times the stroke changes (the middle of a pause
when it pauses there); :attr:`SyntheticDemos.kinds` says what changes at each boundary
(``turn`` of the path, ``rotation`` change, ``contact_on`` / ``contact_off`` edge, or
``contact_change`` — a new stroke while the contact stays on).

Task shapes: :func:`drawer_task` (the open-drawer of §6.3.2), :func:`random_task` (polylines
with every other stroke in contact), :func:`random_rotation_task` (translations and pure
rotations), :func:`random_press_task` (free approach, 2-3 short in-contact strokes with
different force and motion directions, free retreat), :func:`random_mixed_task` (all of them)
and :func:`pour_task` (approach, tilt, untilt; HELD OUT from tuning, see docs/segment.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.io.demonstration import Demonstration, Provenance


@dataclass
class TaskSpec:
    """Nominal task: waypoints (K+1, 3) m, per-stroke durations (K,) s, contact forces (K, 3)
    N (zero = free motion), names (K,)."""

    waypoints: NDArray[np.float64]
    durations: NDArray[np.float64]
    forces: NDArray[np.float64]
    names: list[str] = field(default_factory=list)
    frame: str = "world"
    jitter: NDArray[np.float64] | None = None  # per-waypoint jitter (m); default uniform
    rotations: NDArray[np.float64] | None = None  # (K, 3) rotation vector per stroke (rad)
    durations_min: float = 0.0  # lower bound of a stroke's duration after the speed factor


def hold_strokes(spec: TaskSpec) -> NDArray[np.bool_]:
    """Per stroke, whether it is a hold (no translation and no rotation: the hand rests)."""
    K = len(spec.durations)
    rot = spec.rotations if spec.rotations is not None else np.zeros((K, 3))
    still = np.all(spec.waypoints[1:] == spec.waypoints[:-1], axis=1)
    return still & ~np.any(rot, axis=1)


def boundary_kinds(spec: TaskSpec) -> list[str]:
    """What changes at each of the K-1 interior boundaries of ``spec``."""
    K = len(spec.durations)
    rot = spec.rotations if spec.rotations is not None else np.zeros((K, 3))
    held = hold_strokes(spec)
    out = []
    for k in range(1, K):
        on0, on1 = bool(np.any(spec.forces[k - 1])), bool(np.any(spec.forces[k]))
        if held[k]:
            out.append("hold")
        elif held[k - 1]:
            out.append("hold_end")
        elif on1 and not on0:
            out.append("contact_on")
        elif on0 and not on1:
            out.append("contact_off")
        elif on0 and on1:
            out.append("contact_change")
        elif np.any(rot[k - 1]) or np.any(rot[k]):
            out.append("rotation")
        else:
            out.append("turn")
    return out


@dataclass
class SyntheticDemos:
    demos: list[Demonstration]
    boundaries: list[NDArray[np.float64]]  # per demo, interior true boundary times (s)
    names: list[str]
    kinds: list[str] = field(default_factory=list)  # per boundary (see boundary_kinds)


def drawer_task() -> TaskSpec:
    """Open drawer (§6.3.2, Fig. 6.6): approach, push forward, push down, pull open; poses in
    the drawer-handle frame."""
    w = np.array(
        [
            [0.35, 0.15, 0.25],  # start
            [0.10, 0.00, 0.04],  # pre-grasp
            [0.01, 0.00, 0.04],  # at the handle
            [0.01, 0.00, 0.00],  # pushed down
            [0.30, 0.00, 0.00],  # drawer pulled open
        ]
    )
    return TaskSpec(
        waypoints=w,
        durations=np.array([3.0, 1.6, 1.2, 3.0]),
        forces=np.array([[0, 0, 0], [0, 0, 0], [0, 0, 12.0], [-10.0, 0, 4.0]]),
        names=["approach", "push forward", "push down", "pull open"],
        frame="drawer",
        # the handle is fixed in the drawer frame: only the start and pre-grasp vary much
        jitter=np.array([0.03, 0.01, 0.003, 0.003, 0.01]),
    )


def random_task(rng: np.random.Generator, n_segments: int = 5, contact: bool = True) -> TaskSpec:
    """A random polyline task: strokes of 12–30 cm turning by 50–130°; with ``contact``,
    every other stroke pushes against a surface (8–15 N)."""
    pts = [np.zeros(3)]
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    for k in range(n_segments):
        if k > 0:
            # turn by a random angle in [50°, 130°] about a random axis orthogonal to d
            axis = np.cross(d, rng.normal(size=3))
            axis /= np.linalg.norm(axis)
            ang = np.deg2rad(rng.uniform(50, 130))
            d = se3.so3_exp(axis * ang) @ d
        pts.append(pts[-1] + d * rng.uniform(0.12, 0.30))
    w = np.array(pts)
    lengths = np.linalg.norm(np.diff(w, axis=0), axis=1)
    forces = np.zeros((n_segments, 3))
    if contact:
        for k in range(1, n_segments, 2):
            f = rng.normal(size=3)
            forces[k] = f / np.linalg.norm(f) * rng.uniform(8, 15)
    return TaskSpec(w, lengths / 0.12, forces, [f"stroke {k}" for k in range(n_segments)])


def _turned(d: NDArray[np.float64], rng: np.random.Generator, lo: float, hi: float):
    axis = np.cross(d, rng.normal(size=3))
    axis /= np.linalg.norm(axis)
    return se3.so3_exp(axis * np.deg2rad(rng.uniform(lo, hi))) @ d


def _unit(rng: np.random.Generator) -> NDArray[np.float64]:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_rotation_task(rng: np.random.Generator, n_segments: int = 5) -> TaskSpec:
    """Translations (12-30 cm) and pure rotations (40-120°, 50°/s) in a random order, no
    two translations in a row without a turn (50-130°) and no two rotations in a row
    without a change of axis (50-130°) or a reversal."""
    pts = [np.zeros(3)]
    rots, durs = [], []
    d = _unit(rng)
    axis = _unit(rng)
    prev = ""
    for k in range(n_segments):
        kind = "rotate" if (k % 2 == 1 or rng.uniform() < 0.3) else "move"
        if kind == "move":
            if prev == "move":
                d = _turned(d, rng, 50, 130)
            L = rng.uniform(0.12, 0.30)
            pts.append(pts[-1] + d * L)
            rots.append(np.zeros(3))
            durs.append(L / 0.12)
        else:
            if prev == "rotate":
                axis = -axis if rng.uniform() < 0.5 else _turned(axis, rng, 50, 130)
            ang = np.deg2rad(rng.uniform(40, 120))
            pts.append(pts[-1].copy())
            rots.append(axis * ang)
            durs.append(np.rad2deg(ang) / 50.0)
        prev = kind
    return _free_strokes(pts, rots, durs)


def _free_strokes(
    pts: list | NDArray[np.float64],
    rots: list | NDArray[np.float64],
    durs: list | NDArray[np.float64],
    *,
    durations_min: float = 0.0,
    names: list[str] | None = None,
    jitter: list[float] | None = None,
) -> TaskSpec:
    """A task of free-space strokes (no contact) through ``pts`` with per-stroke rotations
    and durations; default names ``stroke k`` and 5 mm waypoint jitter."""
    n = len(durs)
    return TaskSpec(
        np.array(pts, dtype=float),
        np.array(durs, dtype=float),
        np.zeros((n, 3)),
        names if names is not None else [f"stroke {k}" for k in range(n)],
        rotations=np.array(rots, dtype=float),
        jitter=np.full(n + 1, 0.005) if jitter is None else np.array(jitter),
        durations_min=durations_min,
    )


def random_press_task(rng: np.random.Generator) -> TaskSpec:
    """Free approach (15-25 cm), two or three short in-contact strokes (1-4 cm, 1-1.5 s,
    force 8-15 N; the motion turns by 60-130° and the force direction changes between them),
    free retreat (15-25 cm)."""
    d = _unit(rng)
    pts = [np.zeros(3)]
    pts.append(pts[-1] + d * rng.uniform(0.15, 0.25))
    durs = [np.linalg.norm(pts[1] - pts[0]) / 0.12]
    forces = [np.zeros(3)]
    n_in = int(rng.integers(2, 4))
    f = _unit(rng)
    for _ in range(n_in):
        d = _turned(d, rng, 60, 130)
        pts.append(pts[-1] + d * rng.uniform(0.01, 0.04))
        durs.append(rng.uniform(1.0, 1.5))
        f = _turned(f, rng, 50, 120)
        forces.append(f * rng.uniform(8, 15))
    d = _turned(d, rng, 60, 130)
    pts.append(pts[-1] + d * rng.uniform(0.15, 0.25))
    durs.append(np.linalg.norm(pts[-1] - pts[-2]) / 0.12)
    forces.append(np.zeros(3))
    n = len(durs)
    return TaskSpec(
        np.array(pts),
        np.array(durs),
        np.array(forces),
        [f"stroke {k}" for k in range(n)],
        jitter=np.array([0.02, 0.005] + [0.002] * n_in + [0.01]),
        durations_min=0.9,
    )


def random_mixed_task(rng: np.random.Generator) -> TaskSpec:
    """A free approach, a pure rotation, a press (two in-contact strokes), a free retreat."""
    press = random_press_task(rng)
    k_in = int(np.sum(np.any(press.forces, axis=1)))
    axis = _unit(rng)
    ang = np.deg2rad(rng.uniform(50, 110))
    w = press.waypoints
    pts = np.concatenate([w[:2], w[1:2], w[2:]])
    rots = np.zeros((len(press.durations) + 1, 3))
    rots[1] = axis * ang
    durs = np.concatenate([press.durations[:1], [np.rad2deg(ang) / 50.0], press.durations[1:]])
    forces = np.concatenate([press.forces[:1], np.zeros((1, 3)), press.forces[1:]])
    n = len(durs)
    return TaskSpec(
        pts,
        durs,
        forces,
        [f"stroke {k}" for k in range(n)],
        rotations=rots,
        jitter=np.array([0.02, 0.005, 0.005] + [0.002] * k_in + [0.01]),
        durations_min=0.9,
    )


def pour_task() -> TaskSpec:
    """Pour (held out from tuning): approach the receiver (20 cm), tilt by 100° about the
    horizontal x axis, untilt (back), retreat (15 cm)."""
    tilt = [np.deg2rad(100), 0, 0]
    return _free_strokes(
        [[0.3, 0.1, 0.25], [0.1, 0.0, 0.1], [0.1, 0.0, 0.1], [0.1, 0.0, 0.1], [0.25, 0.05, 0.15]],
        [[0, 0, 0], tilt, np.negative(tilt), [0, 0, 0]],
        [2.0, 2.0, 2.0, 1.5],
        names=["approach", "tilt", "untilt", "retreat"],
        jitter=[0.03, 0.01, 0.01, 0.01, 0.02],
    )


def random_hold_task(rng: np.random.Generator) -> TaskSpec:
    """Translations (12-30 cm) and pure rotations (40-120°) with one or two **holds** (the
    hand rests 0.8-2 s: a phase of its own, as holding a tilted bottle while it pours), one of
    them at the end in half of the cases, and never two holds in a row."""
    base = random_rotation_task(rng, n_segments=int(rng.integers(3, 5)))
    K = len(base.durations)
    n_holds = int(rng.integers(1, 3))
    at_end = rng.uniform() < 0.5
    inner = sorted(rng.choice(np.arange(1, K), size=min(n_holds - at_end, K - 1), replace=False))
    slots = [int(k) for k in inner] + ([K] if at_end else [])
    pts, rots, durs = [base.waypoints[0]], [], []
    rv = base.rotations if base.rotations is not None else np.zeros((K, 3))
    for k in range(K + 1):
        if k in slots:
            pts.append(pts[-1].copy())
            rots.append(np.zeros(3))
            durs.append(rng.uniform(0.8, 2.0))
        if k < K:
            pts.append(base.waypoints[k + 1])
            rots.append(rv[k])
            durs.append(base.durations[k])
    return _free_strokes(pts, rots, durs, durations_min=0.6)


def pick_hold_task() -> TaskSpec:
    """Pick and hold (held out from tuning): approach (20 cm), descend onto the object
    (8 cm), lift (10 cm), hold still for 1.2 s at the end."""
    return _free_strokes(
        [[0.3, 0.2, 0.3], [0.0, 0.0, 0.12], [0.0, 0.0, 0.04], [0.0, 0.0, 0.14], [0.0, 0.0, 0.14]],
        np.zeros((4, 3)),
        [2.5, 1.5, 1.8, 1.2],
        names=["approach", "grasp", "lift", "hold"],
        jitter=[0.03, 0.01, 0.005, 0.005, 0.005],
    )


def pour_hold_task() -> TaskSpec:
    """Pour with a hold (held out from tuning): approach (20 cm), tilt 100°, hold the tilt
    1.0 s, untilt, retreat (15 cm)."""
    tilt = [np.deg2rad(100), 0, 0]
    at = [0.1, 0.0, 0.1]
    return _free_strokes(
        [[0.3, 0.1, 0.25], at, at, at, at, [0.25, 0.05, 0.15]],
        [[0, 0, 0], tilt, [0, 0, 0], np.negative(tilt), [0, 0, 0]],
        [2.0, 2.0, 1.0, 2.0, 1.5],
        names=["approach", "tilt", "pour", "untilt", "retreat"],
        jitter=[0.03, 0.01, 0.0, 0.0, 0.01, 0.02],
    )


def _minjerk(tau: NDArray[np.float64]) -> NDArray[np.float64]:
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5


def make_demos(
    spec: TaskSpec,
    n_demos: int,
    rng: np.random.Generator,
    *,
    rate: float = 100.0,
    noise: float = 0.002,
    speed_var: float = 0.3,
    jitter: float = 0.01,
    pause_prob: float = 0.4,
    bow: float = 0.06,
    wrench: bool = True,
    force_noise: float = 0.3,
    rot_noise: float = 0.02,
) -> SyntheticDemos:
    """Sample ``n_demos`` human-like demonstrations of ``spec`` (see module docstring).

    ``noise`` (m), ``rot_noise`` (rad per axis) and ``force_noise`` (N per axis) are the
    standard deviations of the white measurement noise; the figures of docs/segment.md use 2 mm,
    1° (``deg2rad(1)/√3`` per axis) and 1 N.
    """
    demos, bounds = [], []
    k_seg = len(spec.durations)
    rots = spec.rotations if spec.rotations is not None else np.zeros((k_seg, 3))
    held = hold_strokes(spec)
    for h in range(n_demos):
        jit = jitter if spec.jitter is None else spec.jitter[:, None]
        w = spec.waypoints + rng.normal(size=spec.waypoints.shape) * jit
        for k in np.flatnonzero(held):  # a hold ends where it started
            w[k + 1] = w[k]
        pos_parts, f_parts, rv_parts, times_b = [], [], [], []
        t_now = 0.0
        rot_now = [np.eye(3)]  # current orientation (read by hold)

        def hold(
            p: NDArray[np.float64],
            dur: float,
            f: NDArray[np.float64],
            pos_parts: list = pos_parts,
            f_parts: list = f_parts,
            rv_parts: list = rv_parts,
            rot_now: list = rot_now,
        ) -> None:
            nonlocal t_now
            n = max(int(round(dur * rate)), 0)
            pos_parts.append(np.repeat(p[None], n, axis=0))
            f_parts.append(np.repeat(f[None], n, axis=0))
            rv_parts.append(np.repeat(rot_now[0][None], n, axis=0))
            t_now += n / rate

        hold(w[0], rng.uniform(0.2, 0.5), np.zeros(3))
        for k in range(k_seg):
            a, b = w[k], w[k + 1]
            chord = b - a
            perp = np.cross(chord, rng.normal(size=3))
            perp /= max(np.linalg.norm(perp), 1e-12)
            amp = rng.uniform(-bow, bow) * np.linalg.norm(chord)
            dur = spec.durations[k] * rng.uniform(1 - speed_var, 1 + speed_var)
            dur = max(dur, spec.durations_min)
            # (no draw for a stroke without rotation: the older task shapes keep their streams)
            rv = rots[k] * rng.uniform(0.9, 1.1) if np.any(rots[k]) else rots[k]
            R_start = rot_now[0].copy()
            f = spec.forces[k]
            if k > 0:
                # no pause next to a hold (it would only lengthen the hold)
                if rng.uniform() < pause_prob and not (held[k] or held[k - 1]):
                    pd = rng.uniform(0.2, 0.6)
                    times_b.append(t_now + pd / 2)
                    hold(a, pd, f if np.any(f) else np.zeros(3))
                else:
                    times_b.append(t_now)
            # one stroke, optionally stopping half-way
            pieces = [(0.0, 1.0)]
            if rng.uniform() < pause_prob * 0.75 and not held[k]:
                pieces = [(0.0, 0.5), (0.5, 1.0)]
            for i_p, (u0, u1) in enumerate(pieces):
                n = max(int(round(dur * (u1 - u0) * rate)), 2)
                tau = np.arange(1, n + 1) / n
                u = u0 + (u1 - u0) * _minjerk(tau)
                p = a + u[:, None] * chord + (amp * np.sin(np.pi * u))[:, None] * perp
                pos_parts.append(p)
                f_parts.append(np.repeat(f[None], n, axis=0))
                Rs = se3.so3_exp(u[:, None] * rv[None, :]) @ R_start
                rv_parts.append(Rs)
                rot_now[0] = Rs[-1]
                t_now += n / rate
                if i_p == 0 and len(pieces) == 2:
                    hold(p[-1], rng.uniform(0.2, 0.6), f)
        hold(w[-1], rng.uniform(0.2, 0.5), np.zeros(3))
        pos = np.concatenate(pos_parts)
        n = pos.shape[0]
        t = np.arange(n) / rate
        # contact starts / ends at the true boundaries (a pause there is half free, half in
        # contact); the final hold keeps the last stroke's contact
        label = np.searchsorted(np.array(times_b), t, side="right")
        force = spec.forces[label]
        # force ramps of ~0.1 s (contact is not instantaneous)
        kern = np.ones(int(0.1 * rate)) / int(0.1 * rate)
        force = np.stack([np.convolve(force[:, j], kern, mode="same") for j in range(3)], 1)
        pos = pos + rng.normal(scale=noise, size=pos.shape)
        R = se3.so3_exp(rng.normal(scale=rot_noise, size=(n, 3))) @ np.concatenate(rv_parts)
        wr = None
        if wrench:
            wr = np.concatenate(
                [
                    force + 0.5 * rng.normal(size=3) + rng.normal(scale=force_noise, size=(n, 3)),
                    rng.normal(scale=0.02, size=(n, 3)),
                ],
                axis=1,
            )
        demos.append(
            Demonstration(
                t=t,
                poses=se3.make_pose(R, pos),
                wrench=wr,
                frame=spec.frame,
                source=Provenance(path="", time_base="file", notes=(f"synthetic demo {h}",)),
            )
        )
        bounds.append(np.array(times_b))
    return SyntheticDemos(demos, bounds, list(spec.names), boundary_kinds(spec))


def score(
    found: list[NDArray[np.float64]],
    truth: list[NDArray[np.float64]],
    durations: list[float],
    tol: float = 0.03,
) -> tuple[int, int, int, int]:
    """Match found to true boundary times per demo within ``tol`` × duration.

    Returns ``(n_true, n_hit, n_found, n_spurious)``.
    """
    n_true = n_hit = n_found = n_spur = 0
    for f, tr, dur in zip(found, truth, durations, strict=True):
        f = np.asarray(f, dtype=float)
        tr = np.asarray(tr, dtype=float)
        n_true += tr.size
        n_found += f.size
        if tr.size:
            n_hit += int(np.sum([np.any(np.abs(f - x) <= tol * dur) for x in tr]))
        if f.size:
            n_spur += int(np.sum([not np.any(np.abs(tr - x) <= tol * dur) for x in f]))
    return n_true, n_hit, n_found, n_spur
