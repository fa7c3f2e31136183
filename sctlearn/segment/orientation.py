"""Orientation candidates: turns of the pose path in the combined distance of eq. 6.1.

A pure rotation (tilting a bottle, turning a key) barely moves the hand, so the position
curvature of :func:`~sctlearn.segment.candidates.curvature_candidates` cannot see where it
starts, stops or reverses. This module treats the pose trajectory as one path in
``R^3 × R^3``, ``X = [p, α ρ]``: ``p`` the position (m) and ``ρ`` the accumulated rotation
(rad; the sum of the per-sample rotation increments ``log(R_{k+1} R_kᵀ)``, exact for a
rotation about a fixed axis and continuous everywhere), weighted by the α of eq. 6.1
(thesis §6.2.1, m/rad, default 0.2 as in §6.4). Then, as for the position curvature:

1. ``X`` is smoothed in time (Gaussian, ``time_smooth``);
2. nodes are emitted each time the path has moved ``step`` in the distance of eq. 6.1,
   ``‖Δp‖ + α |Δθ|`` — a pause emits no node, so pauses never split;
3. the turning angle at a node is the angle between the 6-D chords to the nodes ``chord``
   behind and ahead: a change from translation to rotation is a 90° turn, a rotation that
   reverses (tilt → untilt) a 180° turn, a change of rotation axis the angle between the
   axes, a change of angular speed relative to the translation the change of the chord's
   direction;
4. turns whose prominence is at least ``min_turn_deg`` and that are ``min_distance`` apart
   (combined arc length) are candidates (signal ``orientation``), placed in the middle of the
   slowest stretch of the combined speed ``‖v‖ + α‖ω‖``
   (:func:`~sctlearn.segment.candidates.pose_speed`) between the neighbouring nodes.

The node spacing is never below a multiple of the path's own noise level (estimated from the
recording, :mod:`~sctlearn.segment.noise`), so noisy rotations do not emit nodes while the
hand rests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import SegmentationError
from sctlearn.io.demonstration import Demonstration
from sctlearn.segment.candidates import (
    Candidate,
    _arc_nodes,
    accumulated_rotation,
    chord_turns,
    pose_speed,
    turn_candidates,
)
from sctlearn.segment.noise import (
    sigma_samples,
    smooth,
    smoothed_noise_std,
    white_noise_std,
)

__all__ = ["PosePath", "pose_path", "orientation_candidates", "NOISE_NODE_FACTOR"]

#: Node spacing is at least this many times the smoothed noise of the combined path
#: (a resting hand then moves by less than one node with probability ~1 - 1e-9).
NOISE_NODE_FACTOR = 6.0


@dataclass(frozen=True)
class PosePath:
    """Combined pose path of one demonstration (see :func:`pose_path`).

    Attributes
    ----------
    X : ndarray, shape (N, 6)
        Smoothed ``[p, α ρ]`` (m).
    speed : ndarray, shape (N,)
        ``‖v‖ + α‖ω‖`` (m/s) of the smoothed path.
    node_index : ndarray, shape (M,)
        Samples at which arc-length nodes were emitted.
    turn : ndarray, shape (M,)
        Turning angle (rad) of the 6-D path at each node.
    step : float
        Node spacing used (m of eq. 6.1 distance).
    noise : float
        Smoothed noise level of ``X`` (m, root sum of squares over the six coordinates).
    """

    X: NDArray[np.float64]
    speed: NDArray[np.float64]
    node_index: NDArray[np.intp]
    turn: NDArray[np.float64]
    step: float
    noise: float


def _nodes(X: NDArray[np.float64], step: float) -> NDArray[np.intp]:
    """Indices where ``X`` has moved ``step`` (eq. 6.1 distance) from the previous node."""
    return _arc_nodes(X, step, split=3)


def pose_path(
    demo: Demonstration,
    *,
    alpha: float = se3.ALPHA,
    step: float = 0.005,
    chord: float = 0.015,
    time_smooth: float = 0.05,
) -> PosePath:
    """The combined pose path ``[p, α ρ]`` and its turning angle per arc length.

    Parameters
    ----------
    demo : Demonstration
    alpha : float
        Weight of the rotation (m/rad, eq. 6.1), default 0.2.
    step : float
        Smallest node spacing (m of eq. 6.1 distance), default 5 mm; raised to
        :data:`NOISE_NODE_FACTOR` × the smoothed noise of the path when that is larger.
    chord : float
        Half-width of the arc over which the turning angle is measured (m), default 15 mm
        (at least two nodes).
    time_smooth : float
        Gaussian smoothing in time (s), default 50 ms.

    Returns
    -------
    PosePath
    """
    if not alpha > 0:
        raise SegmentationError(f"orientation: alpha must be positive (m/rad), got {alpha}")
    if not (step > 0 and chord >= step):
        raise SegmentationError(f"orientation: need 0 < step <= chord, got {step}, {chord}")
    raw = np.concatenate(
        [demo.positions, alpha * accumulated_rotation(demo.poses[:, :3, :3])], axis=1
    )
    sig = sigma_samples(demo.t, time_smooth)
    X = smooth(raw, sig)
    noise = smoothed_noise_std(float(np.linalg.norm(white_noise_std(raw))), sig)
    step_used = max(step, NOISE_NODE_FACTOR * noise)
    chord_used = max(chord, 2 * step_used)
    v = np.gradient(X, demo.t, axis=0) if demo.n > 1 else np.zeros_like(X)
    speed = np.linalg.norm(v[:, :3], axis=1) + np.linalg.norm(v[:, 3:], axis=1)
    node_idx = _nodes(X, step_used)
    w = max(1, int(round(chord_used / step_used)))
    turn = chord_turns(X[node_idx], w)
    return PosePath(X, speed, node_idx, turn, float(step_used), float(noise))


def orientation_candidates(
    demo: Demonstration,
    demo_index: int = 0,
    *,
    alpha: float = se3.ALPHA,
    step: float = 0.005,
    chord: float = 0.015,
    time_smooth: float = 0.05,
    min_turn_deg: float = 20.0,
    min_distance: float = 0.03,
    speed_smooth: float = 0.1,
) -> list[Candidate]:
    """Turns of the combined pose path (signal ``orientation``; see the module docstring).

    Parameters
    ----------
    demo : Demonstration
    demo_index : int
    alpha, step, chord, time_smooth
        See :func:`pose_path`.
    min_turn_deg : float
        Peak prominence of the turning angle (degrees), default 20°.
    min_distance : float
        Minimum combined arc length (m) between two turns, default 3 cm.
    speed_smooth : float
        Smoothing (s) of :func:`~sctlearn.segment.candidates.pose_speed`, which places the
        boundary (as for the position curvature), default 0.1 s.

    Returns
    -------
    list of Candidate
        Strength: the prominence of the turn (rad).
    """
    if not (0 < min_turn_deg < 180):
        raise SegmentationError(
            f"orientation: min_turn_deg must be in (0, 180) degrees, got {min_turn_deg}"
        )
    pp = pose_path(demo, alpha=alpha, step=step, chord=chord, time_smooth=time_smooth)
    return turn_candidates(
        demo,
        demo_index,
        pp.turn,
        pp.node_index,
        "orientation",
        min_turn_deg=min_turn_deg,
        min_nodes=max(1, int(round(min_distance / pp.step))),
        speed=lambda: pose_speed(demo, speed_smooth, alpha),
    )
