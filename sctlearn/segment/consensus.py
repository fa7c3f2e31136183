"""Cross-demonstration consensus of boundary candidates (thesis §6.3.2).

"A segmentation point is retained only if corresponding points are present in all other
trajectories within a close time window": candidates are compared in the DTW-aligned phase
``s`` (:mod:`sctlearn.segment.align`); a candidate is kept when every other demonstration has
a candidate of the same signal within ``window`` (in phase units) of it. Each kept boundary
records the demonstration and signal that produced it and its matched members.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sctlearn.segment.candidates import PRIORITY, Candidate
from sctlearn.segment.document import Boundary

__all__ = ["consensus", "single_demo_boundaries"]

log = logging.getLogger(__name__)


def _rank(c: Candidate) -> tuple[int, float]:
    return PRIORITY[c.signal], -c.strength


def consensus(
    candidates: Sequence[Sequence[Candidate]],
    phase: Sequence[NDArray[np.float64]],
    times: Sequence[NDArray[np.float64]],
    *,
    window: float,
    min_length: float,
) -> list[Boundary]:
    """Boundaries supported by a candidate in every demonstration.

    Parameters
    ----------
    candidates : sequence of sequence of Candidate
        Per demo, its candidates (after the per-demo minimum length).
    phase : sequence of ndarray, shape (N_i,)
        Per demo, the aligned phase of every sample.
    times : sequence of ndarray, shape (N_i,)
        Per demo, the timestamps (s).
    window : float
        Maximum phase difference between corresponding candidates (phase units, [0, 1]).
    min_length : float
        Minimum segment duration (s) in every demo between kept boundaries and to the ends.

    Returns
    -------
    list of Boundary
        Sorted by phase. Seeds are tried strongest first (:data:`PRIORITY`, then strength);
        a seed's members are, per other demo, the nearest unused candidate of the same signal
        within the window. Boundaries that would cross another one in some demo, or leave a
        segment shorter than ``min_length`` in some demo, are dropped.
    """
    h = len(candidates)
    pool = [[(c, float(phase[c.demo][c.index])) for c in cands] for cands in candidates]
    used: list[set[int]] = [set() for _ in range(h)]
    seeds = sorted(
        ((i, k) for i in range(h) for k in range(len(pool[i]))),
        key=lambda ik: _rank(pool[ik[0]][ik[1]][0]),
    )
    clusters: list[list[tuple[Candidate, float]]] = []
    for i, k in seeds:
        if k in used[i]:
            continue
        c, s = pool[i][k]
        members = {i: k}
        for j in range(h):
            if j == i:
                continue
            best, best_d = -1, np.inf
            for kk, (cj, sj) in enumerate(pool[j]):
                if kk in used[j] or cj.signal != c.signal:
                    continue
                d = abs(sj - s)
                if d <= window and d < best_d:
                    best, best_d = kk, d
            if best < 0:
                break
            members[j] = best
        else:
            for j, kk in members.items():
                used[j].add(kk)
            clusters.append([pool[j][members[j]] for j in range(h)])
            continue
        log.debug("candidate %s at s=%.3f has no match in every demo", c, s)

    kept: list[list[tuple[Candidate, float]]] = []
    for cl in clusters:  # already in seed (priority) order
        idx = [m[0].index for m in cl]
        ok = True
        for i in range(h):
            t = times[i]
            ti = t[idx[i]]
            if ti - t[0] < min_length or t[-1] - ti < min_length:
                ok = False
                break
            for other in kept:
                to = t[other[i][0].index]
                if abs(ti - to) < min_length:
                    ok = False
                    break
            if not ok:
                break
        if ok:
            for other in kept:  # same order in every demo
                sign = {np.sign(cl[i][0].index - other[i][0].index) for i in range(h)}
                if len(sign) > 1:
                    ok = False
                    break
        if ok:
            kept.append(cl)
    return sorted((_boundary(cl, times) for cl in kept), key=lambda b: b.indices[0])


def _boundary(cl: list[tuple[Candidate, float]], times: Sequence[NDArray[np.float64]]) -> Boundary:
    seed = min((m[0] for m in cl), key=_rank)
    return Boundary(
        signal=seed.signal,
        demo=seed.demo,
        indices=[m[0].index for m in cl],
        times=[float(times[i][m[0].index]) for i, m in enumerate(cl)],
        phase=float(np.mean([m[1] for m in cl])),
        members=[m[0].to_dict() for m in cl],
    )


def single_demo_boundaries(
    candidates: Sequence[Candidate], phase: NDArray[np.float64], t: NDArray[np.float64]
) -> list[Boundary]:
    """Boundaries of a single demonstration (no consensus possible): every candidate."""
    return [
        Boundary(
            signal=c.signal,
            demo=c.demo,
            indices=[c.index],
            times=[float(t[c.index])],
            phase=float(phase[c.index]),
            members=[c.to_dict()],
        )
        for c in sorted(candidates, key=lambda c: c.index)
    ]
