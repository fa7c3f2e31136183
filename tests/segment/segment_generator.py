"""Human-like synthetic demonstrations with known phase boundaries (segmentation tests).

Each demo follows a list of nominal waypoints (one straight, slightly bowed stroke per
segment), with per-demo jittered waypoints, a minimum-jerk time profile per stroke, ±30 %
speed variation per stroke, random pauses (at boundaries and inside strokes), 2 mm position
noise and a contact wrench in the segments flagged as contact. True boundaries are the times
the stroke changes (the middle of a pause when it pauses there).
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


@dataclass
class SyntheticDemos:
    demos: list[Demonstration]
    boundaries: list[NDArray[np.float64]]  # per demo, interior true boundary times (s)
    names: list[str]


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
) -> SyntheticDemos:
    """Sample ``n_demos`` human-like demonstrations of ``spec`` (see module docstring)."""
    demos, bounds = [], []
    k_seg = len(spec.durations)
    for h in range(n_demos):
        jit = jitter if spec.jitter is None else spec.jitter[:, None]
        w = spec.waypoints + rng.normal(size=spec.waypoints.shape) * jit
        pos_parts, f_parts, times_b = [], [], []
        t_now = 0.0

        def hold(
            p: NDArray[np.float64],
            dur: float,
            f: NDArray[np.float64],
            pos_parts: list = pos_parts,
            f_parts: list = f_parts,
        ) -> None:
            nonlocal t_now
            n = max(int(round(dur * rate)), 0)
            pos_parts.append(np.repeat(p[None], n, axis=0))
            f_parts.append(np.repeat(f[None], n, axis=0))
            t_now += n / rate

        hold(w[0], rng.uniform(0.2, 0.5), np.zeros(3))
        for k in range(k_seg):
            a, b = w[k], w[k + 1]
            chord = b - a
            perp = np.cross(chord, rng.normal(size=3))
            perp /= np.linalg.norm(perp)
            amp = rng.uniform(-bow, bow) * np.linalg.norm(chord)
            dur = spec.durations[k] * rng.uniform(1 - speed_var, 1 + speed_var)
            f = spec.forces[k]
            if k > 0:
                if rng.uniform() < pause_prob:
                    pd = rng.uniform(0.2, 0.6)
                    times_b.append(t_now + pd / 2)
                    hold(a, pd, f if np.any(f) else np.zeros(3))
                else:
                    times_b.append(t_now)
            # one stroke, optionally stopping half-way
            pieces = [(0.0, 1.0)]
            if rng.uniform() < pause_prob * 0.75:
                pieces = [(0.0, 0.5), (0.5, 1.0)]
            for i_p, (u0, u1) in enumerate(pieces):
                n = max(int(round(dur * (u1 - u0) * rate)), 2)
                tau = np.arange(1, n + 1) / n
                u = u0 + (u1 - u0) * _minjerk(tau)
                p = a + u[:, None] * chord + (amp * np.sin(np.pi * u))[:, None] * perp
                pos_parts.append(p)
                f_parts.append(np.repeat(f[None], n, axis=0))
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
        R = se3.so3_exp(rng.normal(scale=0.02, size=(n, 3)))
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
    return SyntheticDemos(demos, bounds, list(spec.names))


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
