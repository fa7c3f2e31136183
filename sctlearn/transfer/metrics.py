"""Transfer metrics of thesis §6.3.5: L_AC (eq. 6.4) and L_IM+AC (eq. 6.5).

A segment ``s`` is the list of its pieces, one per demonstration: poses ``(M_i, 4, 4)`` in the
object frame with their times ``(M_i,)`` s. ``N_s`` is the total number of poses.

* ``L_AC(s, q) = 1/N_s Σ_n Dist(H(n), project_q(H(n)))`` — how far the poses lie from the
  workspace the state's active constraints allow. A state without active constraints allows
  everything: L_AC is 0 by definition (:attr:`StateScore.constrained` is False).
* ``L_IM+AC(s, q) = 1/N'_s Σ_n Dist(H(n+1), Hclosest_n)`` over the ``N'_s = N_s − #pieces``
  demonstrated displacements, with ``Hclosest_n = step_q(u*_n, project_q(H(n)))`` the
  closest pose the user could have commanded from ``H(n)`` in state ``q`` (Algorithm 3,
  :mod:`.es`). The step starts from ``project_q(H(n))`` because that is where the SCT holds
  the end-effector while the demonstrator is at ``H(n)`` (E_SCT is always projected, §4.5).
  Eq. 6.5 as printed compares ``H(n)`` with ``Hclosest_n``; the displacement it is defined on
  ends at ``H(n+1)``, which is what is compared here.

Both are in Dist units (m + α·rad, α = 0.2 m/rad).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import DataError
from sctlearn.sct import Skill
from sctlearn.transfer.es import ESConfig, closest_command
from sctlearn.transfer.probe import Binding, StateProbe

__all__ = [
    "SegmentData",
    "StateScore",
    "displacement_indices",
    "free_motion_negatives",
    "l_ac",
    "l_im_ac",
    "motion_scale",
    "score_state",
]


@dataclass(frozen=True)
class SegmentData:
    """A segment across demonstrations: its pieces and their times.

    Attributes
    ----------
    index : int
        Segment index (0-based) in the segments document.
    poses : list of ndarray (M_i, 4, 4)
        Object frame, m.
    times : list of ndarray (M_i,)
        s.
    """

    index: int
    poses: list[NDArray[np.float64]]
    times: list[NDArray[np.float64]]

    @property
    def n_poses(self) -> int:
        return int(sum(len(p) for p in self.poses))

    @classmethod
    def from_arrays(
        cls,
        poses: Sequence[npt.ArrayLike],
        times: Sequence[npt.ArrayLike] | None = None,
        index: int = 0,
        rate: float = 50.0,
    ) -> SegmentData:
        """From pose arrays (times default to ``rate`` Hz samples)."""
        P = [se3.check_poses(p, f"segment {index} poses", batch=True) for p in poses]
        if times is None:
            T = [np.arange(len(p)) / rate for p in P]
        else:
            T = [np.asarray(t, dtype=np.float64) for t in times]
        for i, (p, t) in enumerate(zip(P, T, strict=True)):
            if t.shape != (len(p),):
                raise DataError(
                    f"segment {index}, piece {i}: {len(p)} poses but times of shape {t.shape}"
                )
        return cls(index, P, T)


@dataclass(frozen=True)
class StateScore:
    """Both metrics of one (segment, state) pair.

    Attributes
    ----------
    state : str
        ``skill.state``.
    l_ac, l_im_ac : float
        Eq. 6.4 and eq. 6.5 (m + α·rad).
    constrained : bool
        False for a state without active constraints (L_AC is 0 by definition).
    n_poses, n_displacements : int
    evaluations : int
        Look-ahead evaluations spent by the evolution strategy.
    baseline : float
        Eq. 6.4 over free-motion negatives of the segment (:func:`free_motion_negatives`):
        how much of a motion of the segment's size, in any direction, the state's active
        constraints take away (m + α·rad; 0 without active constraints).
    motion : float
        Mean Dist of the negatives from the poses they were drawn around (m + α·rad): the
        size of that free motion, the same for every state.
    """

    state: str
    l_ac: float
    l_im_ac: float
    constrained: bool
    n_poses: int
    n_displacements: int
    evaluations: int
    baseline: float = 0.0
    motion: float = 0.0

    @property
    def restriction(self) -> float:
        """``baseline / motion``: the fraction of free motion of the segment's size that the
        state's active constraints take away (0: none, ~1: all of it)."""
        return self.baseline / self.motion if self.motion > 0 else 0.0

    @property
    def relative(self) -> float:
        """``L_IM+AC / baseline``: what the demonstration still costs in this state, as a
        fraction of what free motion of the same size costs (0: the state explains it; ≥ 1:
        no better than free motion; inf without a baseline)."""
        return self.l_im_ac / self.baseline if self.baseline > 0 else math.inf


def _ac_sum(
    probe: StateProbe, H: NDArray[np.float64], alpha: float
) -> tuple[NDArray[np.float64], float]:
    """``project_q(H)`` of poses ``H`` (M, 4, 4) and the sum of eq. 6.4 over them (0 and the
    poses themselves for a state without active constraints)."""
    if not probe.has_constraints:
        return H, 0.0
    proj = probe.project(H)
    return proj, float(np.sum(se3.dist(H, proj, alpha=alpha)))


def l_ac(
    skill: Skill, state: str, binding: Binding, segment: SegmentData, alpha: float = se3.ALPHA
) -> float:
    """L_AC(s, q) of eq. 6.4 (m + α·rad); 0 for a state without active constraints.

    ``EE.START_OF_STATE`` is each piece's first pose."""
    total, n = 0.0, 0
    for P in segment.poses:
        if len(P):
            total += _ac_sum(StateProbe(skill, state, binding, P[0]), P, alpha)[1]
            n += len(P)
    return total / n if n else 0.0


# The free-motion baseline of the ranking (thesis §6.5: negative examples).

#: Free-motion negatives drawn per demonstrated pose (:func:`free_motion_negatives`).
N_NEGATIVES = 8
#: At most this many poses of a segment carry negatives (evenly spaced).
MAX_BASELINE_POSES = 240
#: Smallest motion scale of a segment, m (a segment that hardly moves).
MIN_SCALE = 0.005


def motion_scale(segment: SegmentData, alpha: float = se3.ALPHA) -> tuple[float, float]:
    """How far the segment moves: the p95 distance (m) of its positions from their centroid
    and the p95 angle (rad) of its orientations from their mean, each at least
    :data:`MIN_SCALE` (m; the angle: ``MIN_SCALE / alpha``)."""
    H = np.concatenate([P for P in segment.poses if len(P)])
    e_t = np.linalg.norm(H[:, :3, 3] - H[:, :3, 3].mean(axis=0), axis=1)
    M = se3.orthonormalize(H[:, :3, :3].sum(axis=0))
    e_r = se3.relative_angle(H[:, :3, :3], M[None])
    return (
        max(float(np.percentile(e_t, 95)), MIN_SCALE),
        max(float(np.percentile(e_r, 95)), MIN_SCALE / alpha),
    )


def free_motion_negatives(
    segment: SegmentData, alpha: float = se3.ALPHA, per_pose: int = N_NEGATIVES
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Per piece, poses the demonstrator could have reached by moving as much as the segment
    does, in any direction: up to :data:`MAX_BASELINE_POSES` demonstrated poses (evenly
    spaced), each displaced ``per_pose`` times by a translation of length ``e_t`` and a
    rotation by ``e_r`` about uniformly random directions (:func:`motion_scale`).

    The draw depends only on the segment (seeded by its index and size), so every state is
    scored on the same negatives. Returns, per piece, the negatives (K_i, 4, 4) and the poses
    they were drawn around (K_i, 4, 4), object frame."""
    e_t, e_r = motion_scale(segment, alpha)
    rng = np.random.default_rng([per_pose, segment.index, segment.n_poses])
    chosen = displacement_indices([len(P) + 1 for P in segment.poses], MAX_BASELINE_POSES)
    out = []
    for P, idx in zip(segment.poses, chosen, strict=True):
        H = np.repeat(P[idx], per_pose, axis=0)
        t = rng.standard_normal((len(H), 3))
        w = rng.standard_normal((len(H), 3))
        t *= e_t / np.linalg.norm(t, axis=1, keepdims=True)
        w *= e_r / np.linalg.norm(w, axis=1, keepdims=True)
        N = H.copy()
        N[:, :3, :3] = se3.so3_exp(w) @ H[:, :3, :3]
        N[:, :3, 3] += t
        out.append((N, H))
    return out


def displacement_indices(lengths: Sequence[int], max_displacements: int | None) -> list[NDArray]:
    """Per piece, the indices ``n`` of the displacements ``H(n) → H(n+1)`` that L_IM+AC scores:
    all of them, or at most ``max_displacements`` in total, evenly spaced over each piece in
    proportion to its length."""
    counts = [max(int(m) - 1, 0) for m in lengths]
    total = sum(counts)
    if max_displacements is None or total <= max_displacements:
        return [np.arange(c) for c in counts]
    if max_displacements < 1:
        raise DataError(f"max_displacements must be >= 1, got {max_displacements}")
    out = []
    for c in counts:
        k = max(1, round(c * max_displacements / total)) if c else 0
        out.append(np.unique(np.linspace(0, c - 1, k).round().astype(int)) if k else np.arange(0))
    return out


def _piece_im_ac(
    probe: StateProbe,
    P: NDArray[np.float64],
    start: NDArray[np.float64],
    t: NDArray[np.float64],
    idx: NDArray,
    rng: np.random.Generator,
    config: ESConfig,
    batched: bool,
) -> tuple[float, int, int]:
    total, evals = 0.0, 0
    u_star = np.zeros(3)
    for n in idx:
        dt = float(t[n + 1] - t[n])
        if not dt > 0:
            raise DataError(f"segment times must increase (got dt = {dt} s at sample {n})")
        res = closest_command(probe, start[n], P[n + 1], u_star, dt, rng, config, batched)
        u_star = res.u
        total += res.cost
        evals += res.evaluations
    return total, len(idx), evals


def l_im_ac(
    skill: Skill, state: str, binding: Binding, segment: SegmentData, **options: Any
) -> float:
    """L_IM+AC(s, q) of eq. 6.5 (m + α·rad) with the evolution strategy of Algorithm 3.

    ``options`` are those of :func:`score_state` (``random_state``, ``config``, ``batched``,
    ``max_displacements``)."""
    return score_state(skill, state, binding, segment, **options).l_im_ac


def score_state(
    skill: Skill,
    state: str,
    binding: Binding,
    segment: SegmentData,
    random_state: int | np.random.Generator | None = 0,
    config: ESConfig = ESConfig(),
    batched: bool = True,
    max_displacements: int | None = None,
    baseline: bool = True,
) -> StateScore:
    """Both metrics of ``segment`` against state ``state`` of ``skill`` (eq. 6.4, eq. 6.5),
    and the state's free-motion baseline (:attr:`StateScore.baseline`).

    Parameters
    ----------
    random_state : int or Generator
        Seed of the ES (the result is reproducible for a given seed).
    config : ESConfig
        Settings of the evolution strategy (and α of Dist).
    batched : bool
        One batched look-ahead per ES generation (default) or one preview per candidate.
    max_displacements : int, optional
        Score at most this many displacements, evenly spaced (default: all of them). L_AC
        always uses every pose.
    baseline : bool
        Also compute the free-motion baseline (:func:`free_motion_negatives`)."""
    rng = (
        random_state
        if isinstance(random_state, np.random.Generator)
        else np.random.default_rng(random_state)
    )
    ac_total, im_total, n_poses, n_disp, evals = 0.0, 0.0, 0, 0, 0
    base_total, motion_total, n_neg = 0.0, 0.0, 0
    constrained = True
    chosen = displacement_indices([len(p) for p in segment.poses], max_displacements)
    negatives = free_motion_negatives(segment, config.alpha) if baseline else None
    for i, (P, t, idx) in enumerate(zip(segment.poses, segment.times, chosen, strict=True)):
        if len(P) == 0:
            continue
        probe = StateProbe(skill, state, binding, P[0])
        constrained = probe.has_constraints
        proj, ac = _ac_sum(probe, P, config.alpha)
        ac_total += ac
        if negatives is not None:
            N, src = negatives[i]
            base_total += _ac_sum(probe, N, config.alpha)[1]
            motion_total += float(np.sum(se3.dist(N, src, alpha=config.alpha)))
            n_neg += len(N)
        n_poses += len(P)
        tot, nd, ev = _piece_im_ac(probe, P, proj, t, idx, rng, config, batched)
        im_total += tot
        n_disp += nd
        evals += ev
    if n_poses == 0:
        raise DataError(f"segment {segment.index} has no poses")
    return StateScore(
        state=f"{skill.name}.{state}",
        l_ac=ac_total / n_poses,
        l_im_ac=im_total / n_disp if n_disp else 0.0,
        constrained=constrained,
        baseline=base_total / n_neg if n_neg else 0.0,
        motion=motion_total / n_neg if n_neg else 0.0,
        n_poses=n_poses,
        n_displacements=n_disp,
        evaluations=evals,
    )
