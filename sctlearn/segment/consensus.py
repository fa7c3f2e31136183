"""Cross-demonstration consensus of boundary candidates (thesis §6.3.2).

"A segmentation point is retained only if corresponding points are present in all other
trajectories within a close time window": candidates are compared in the DTW-aligned phase
``s`` (:mod:`sctlearn.segment.align`); a candidate is kept when every other demonstration that
can produce its family (:data:`~sctlearn.segment.candidates.FAMILY`) has a candidate of that
family within ``window`` (in phase units) of it — discrete events by their order when every
demo has as many. Two boundaries of different families within half the window are one change:
the stronger is kept. Each kept boundary records the demonstration and signal that produced it
and its matched members; :class:`Decision` records what happened to every candidate.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.segment.candidates import FAMILY, PRIORITY, Candidate
from sctlearn.segment.candidates import _rank as candidate_rank
from sctlearn.segment.document import Boundary

__all__ = ["consensus", "single_demo_boundaries", "Decision"]

log = logging.getLogger(__name__)

#: Families of discrete events (matched by their order when every demo has as many).
EVENT_FAMILIES = ("trigger", "gripper_close", "gripper_open")


_rank = candidate_rank


class Decision:
    """What the consensus did with one candidate (for ``--explain``)."""

    __slots__ = ("candidate", "phase", "status", "reason", "cluster")

    def __init__(self, candidate: Candidate, phase: float) -> None:
        self.candidate = candidate
        self.phase = phase
        self.status = "dropped"
        self.reason = ""
        self.cluster: int | None = None

    def to_dict(self) -> dict[str, Any]:
        d = self.candidate.to_dict()
        d["phase"] = round(self.phase, 6)
        d["status"] = self.status
        d["reason"] = self.reason
        return d


def consensus(
    candidates: Sequence[Sequence[Candidate]],
    phase: Sequence[NDArray[np.float64]],
    times: Sequence[NDArray[np.float64]],
    *,
    window: float,
    min_length: float,
    available: Sequence[set[str]] | None = None,
    suppress_window: float | None = None,
    decisions: list[list[Decision]] | None = None,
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
    available : sequence of set of str, optional
        Per demo, the candidate families (:data:`~sctlearn.segment.candidates.FAMILY`) its
        data can produce. A boundary of a family needs a member in every demo that has the
        family (at least two demos, or all of them when fewer); in the others its sample is
        where the aligned phase reaches the members' mean phase. Default: every family
        everywhere (the strict §6.3.2 rule).
    suppress_window : float, optional
        Two boundaries of different families closer than this (phase units) are one phase
        change seen by two signals: only the stronger (:data:`PRIORITY`, then strength) is
        kept. Default: half the ``window`` — the window is the tolerance for matching one
        demo's candidate to another's; the boundaries of two signals seeing one change lie
        closer than that (their phases are means over every demo), and two boundaries
        further apart are two changes (a short last in-contact stroke before the release).
    decisions : list, optional
        Filled with one list of :class:`Decision` per demo (every candidate, kept or dropped
        and why).

    Returns
    -------
    list of Boundary
        Sorted by phase. Seeds are tried strongest first (:data:`PRIORITY`, then strength);
        a seed's members are, per other demo, the nearest unused candidate of the same family
        within the window. Boundaries that would cross another one in some demo, or leave a
        segment shorter than ``min_length`` in some demo, are dropped.
    """
    h = len(candidates)
    sup = 0.5 * window if suppress_window is None else suppress_window
    pool = [[(c, float(phase[c.demo][c.index])) for c in cands] for cands in candidates]
    dec = [[Decision(c, s) for c, s in p] for p in pool]
    fam_demos: dict[str, list[int]] = {}
    for fam in set(FAMILY.values()):
        have = [i for i in range(h) if available is None or fam in available[i]]
        fam_demos[fam] = have
    # discrete events are exact: when every demo that has an event family shows the same
    # number of them, the k-th corresponds to the k-th (alignment error cannot mismatch them)
    ordinal: dict[tuple[int, int], int] = {}
    by_order: set[str] = set()
    for fam in EVENT_FAMILIES:
        have = fam_demos[fam]
        lists = [[k for k, (c, _) in enumerate(pool[i]) if FAMILY[c.signal] == fam] for i in have]
        if have and lists[0] and len({len(x) for x in lists}) == 1:
            by_order.add(fam)
            for i, ks in zip(have, lists, strict=True):
                for o, k in enumerate(ks):
                    ordinal[(i, k)] = o
    used: list[set[int]] = [set() for _ in range(h)]
    seeds = sorted(
        ((i, k) for i in range(h) for k in range(len(pool[i]))),
        key=lambda ik: _rank(pool[ik[0]][ik[1]][0]),
    )
    # a cluster: per demo, (candidate or None, phase); None where the demo lacks the family
    clusters: list[list[tuple[Candidate | None, float]]] = []
    members_of: list[dict[int, int]] = []
    for i, k in seeds:
        if k in used[i]:
            continue
        c, s = pool[i][k]
        fam = FAMILY[c.signal]
        need = fam_demos[fam]
        if len(need) < min(2, h) and h > 1:
            dec[i][k].reason = f"{fam} is available in only {len(need)} demo(s)"
            continue
        members = {i: k}
        missing = -1
        for j in need:
            if j == i:
                continue
            best, best_d = -1, np.inf
            for kk, (cj, sj) in enumerate(pool[j]):
                if kk in used[j] or FAMILY[cj.signal] != fam:
                    continue
                if fam in by_order:
                    if ordinal[(j, kk)] == ordinal[(i, k)]:
                        best = kk
                        break
                    continue
                d = abs(sj - s)
                if d <= window and d < best_d:
                    best, best_d = kk, d
            if best < 0:
                missing = j
                break
            members[j] = best
        if missing >= 0:
            dec[i][k].reason = (
                f"no unused {fam} candidate in demo {missing} within the window "
                f"(phase {s:.3f} ± {window:.3f})"
            )
            continue
        for j, kk in members.items():
            used[j].add(kk)
        s_mean = float(np.mean([pool[j][kk][1] for j, kk in members.items()]))
        cl: list[tuple[Candidate | None, float]] = []
        for j in range(h):
            if j in members:
                cl.append(pool[j][members[j]])
            else:
                cl.append((None, s_mean))
        clusters.append(cl)
        members_of.append(members)

    def index_of(cl: list[tuple[Candidate | None, float]], j: int) -> int:
        c, s = cl[j]
        if c is not None:
            return c.index
        return int(np.clip(np.searchsorted(phase[j], s, side="left"), 0, len(phase[j]) - 1))

    def fam_of(cl: list[tuple[Candidate | None, float]]) -> str:
        return FAMILY[next(m[0] for m in cl if m[0] is not None).signal]

    kept: list[int] = []
    for ci, cl in enumerate(clusters):  # already in seed (priority) order
        idx = [index_of(cl, j) for j in range(h)]
        reason = ""
        s_cl = float(np.mean([m[1] for m in cl]))
        for other in kept:
            ocl = clusters[other]
            s_o = float(np.mean([m[1] for m in ocl]))
            if fam_of(ocl) != fam_of(cl) and abs(s_o - s_cl) < sup:
                oseed = min((m[0] for m in ocl if m[0] is not None), key=_rank)
                reason = (
                    f"the stronger {oseed.signal} boundary at phase {s_o:.3f} is within "
                    f"{sup:.3f} (half the window): one phase change, kept once"
                )
                break
        if not reason:
            for j in range(h):
                t = times[j]
                tj = t[idx[j]]
                if tj - t[0] < min_length or t[-1] - tj < min_length:
                    reason = f"within the minimum length of demo {j}'s start or end"
                    break
                for other in kept:
                    to = t[index_of(clusters[other], j)]
                    if abs(tj - to) < min_length:
                        reason = (
                            f"within {min_length:g} s of a stronger boundary in demo {j} "
                            f"(at {to:.2f} s)"
                        )
                        break
                if reason:
                    break
        if not reason:
            for other in kept:  # same order in every demo
                oidx = [index_of(clusters[other], j) for j in range(h)]
                sign = {np.sign(idx[j] - oidx[j]) for j in range(h)}
                if len(sign) > 1:
                    reason = "out of order with a stronger boundary in some demo"
                    break
        if not reason:
            kept.append(ci)
        for j, kk in members_of[ci].items():
            dd = dec[j][kk]
            dd.cluster = ci
            if reason:
                dd.reason = f"matched in every demo, then dropped: {reason}"
            else:
                dd.status = "kept"
    out = sorted(
        (
            _boundary(clusters[ci], times, [index_of(clusters[ci], j) for j in range(h)])
            for ci in kept
        ),
        key=lambda b: b.indices[0],
    )
    if decisions is not None:
        decisions.clear()
        decisions.extend(dec)
    return out


def _boundary(
    cl: list[tuple[Candidate | None, float]],
    times: Sequence[NDArray[np.float64]],
    indices: list[int],
) -> Boundary:
    present = [m[0] for m in cl if m[0] is not None]
    seed = min(present, key=_rank)
    # the signal most members show (ties: priority): a pure rotation seen as a position turn
    # in one demo is still reported as an orientation boundary
    counts: dict[str, int] = {}
    for c in present:
        counts[c.signal] = counts.get(c.signal, 0) + 1
    signal = min(counts, key=lambda sg: (-counts[sg], PRIORITY[sg]))
    seed = min((c for c in present if c.signal == signal), key=_rank)
    return Boundary(
        signal=signal,
        demo=seed.demo,
        indices=list(indices),
        times=[float(times[i][k]) for i, k in enumerate(indices)],
        phase=float(np.mean([m[1] for m in cl])),
        members=[c.to_dict() for c in present],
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
