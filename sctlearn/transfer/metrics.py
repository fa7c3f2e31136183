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

from collections.abc import Sequence
from dataclasses import dataclass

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
    "l_ac",
    "l_im_ac",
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
    """

    state: str
    l_ac: float
    l_im_ac: float
    constrained: bool
    n_poses: int
    n_displacements: int
    evaluations: int


def l_ac(
    skill: Skill, state: str, binding: Binding, segment: SegmentData, alpha: float = se3.ALPHA
) -> float:
    """L_AC(s, q) of eq. 6.4 (m + α·rad); 0 for a state without active constraints.

    ``EE.START_OF_STATE`` is each piece's first pose."""
    total, n = 0.0, 0
    for P in segment.poses:
        if len(P) == 0:
            continue
        probe = StateProbe(skill, state, binding, P[0])
        if not probe.has_constraints:
            return 0.0
        total += float(np.sum(se3.dist(P, probe.project(P), alpha=alpha)))
        n += len(P)
    return total / n if n else 0.0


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
    skill: Skill,
    state: str,
    binding: Binding,
    segment: SegmentData,
    random_state: int | np.random.Generator | None = 0,
    config: ESConfig = ESConfig(),
    batched: bool = True,
    max_displacements: int | None = None,
) -> float:
    """L_IM+AC(s, q) of eq. 6.5 (m + α·rad) with the evolution strategy of Algorithm 3.

    Parameters
    ----------
    random_state : int or Generator
        Seed of the ES (the result is reproducible for a given seed).
    batched : bool
        One batched look-ahead per ES generation (default) or one preview per candidate.
    max_displacements : int, optional
        Score at most this many displacements, evenly spaced (default: all of them).
    """
    return score_state(
        skill, state, binding, segment, random_state, config, batched, max_displacements
    ).l_im_ac


def score_state(
    skill: Skill,
    state: str,
    binding: Binding,
    segment: SegmentData,
    random_state: int | np.random.Generator | None = 0,
    config: ESConfig = ESConfig(),
    batched: bool = True,
    max_displacements: int | None = None,
) -> StateScore:
    """Both metrics of ``segment`` against state ``state`` of ``skill`` (eq. 6.4, eq. 6.5).

    See :func:`l_im_ac` for the parameters. L_AC always uses every pose."""
    rng = (
        random_state
        if isinstance(random_state, np.random.Generator)
        else np.random.default_rng(random_state)
    )
    ac_total, im_total, n_poses, n_disp, evals = 0.0, 0.0, 0, 0, 0
    constrained = True
    chosen = displacement_indices([len(p) for p in segment.poses], max_displacements)
    for P, t, idx in zip(segment.poses, segment.times, chosen, strict=True):
        if len(P) == 0:
            continue
        probe = StateProbe(skill, state, binding, P[0])
        constrained = probe.has_constraints
        proj = P
        if constrained:
            proj = probe.project(P)
            ac_total += float(np.sum(se3.dist(P, proj, alpha=config.alpha)))
        n_poses += len(P)
        tot, nd, ev = _piece_im_ac(probe, P, proj, t, idx, rng, config, batched)
        im_total += tot
        n_disp += nd
        evals += ev
    if n_poses == 0:
        raise DataError(f"segment {segment.index} has no poses")
    return StateScore(
        state=f"{skill.name}.{state}",
        l_ac=ac_total / n_poses if constrained else 0.0,
        l_im_ac=im_total / n_disp if n_disp else 0.0,
        constrained=constrained,
        n_poses=n_poses,
        n_displacements=n_disp,
        evaluations=evals,
    )
