"""Rank demonstrated segments against known states: the Table 6.2 matrix (thesis §6.4.2).

:func:`rank_segments` computes L_AC (eq. 6.4) and L_IM+AC (eq. 6.5) for every (segment, state)
pair of one skill or a whole library folder, in parallel with joblib — local processes
(``loky``) or a Dask cluster through joblib's ``dask`` backend (the same code path; every pair
has its own seed, so the matrix does not depend on the backend or the number of jobs).

A low cost says a state *allows* the demonstrated motion; a state that constrains little
allows nearly everything and so has a low cost for any segment (a state without active
constraints has L_AC = 0 by definition). The ranking therefore normalises each cost by the
state's **free-motion baseline** (:func:`~sctlearn.transfer.metrics.free_motion_negatives`):
eq. 6.4 over poses the demonstrator could have reached by moving as much as the segment
does, in any direction — negative examples, as §6.5 suggests for refining the cost.

* ``restriction = baseline / motion``: the fraction of that free motion the state takes
  away. A state below :data:`MIN_RESTRICTION` hardly restricts the segment: it is reported
  as weak (``weak``) and not ranked, like a state without active constraints.
* ``relative = L_IM+AC / baseline``: what the demonstration still costs in the state as a
  fraction of what free motion costs. ``best`` lists, per segment, the other states by
  ascending ``relative``; a segment whose best ``relative`` is :data:`MATCH_RELATIVE` or
  more matches no state (``notes``).
"""

from __future__ import annotations

import logging
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import ArgumentError, SctlearnError
from sctlearn.sct import Skill, WorldModel, load_skill
from sctlearn.transfer.es import ESConfig
from sctlearn.transfer.metrics import (
    MAX_BASELINE_POSES,
    N_NEGATIVES,
    SegmentData,
    StateScore,
    score_state,
)
from sctlearn.transfer.probe import Binding, SegmentFrame, bind_skill, default_world

__all__ = [
    "BACKENDS",
    "RankResult",
    "load_library",
    "rank_segments",
    "segments_from_document",
]

log = logging.getLogger(__name__)

#: Parallel backends of :func:`rank_segments` (joblib backend names).
BACKENDS = ("loky", "dask")
#: Below this fraction of free motion taken away, a state hardly restricts a segment (weak).
MIN_RESTRICTION = 0.25
#: A segment whose best state still costs this fraction of free motion matches no state.
MATCH_RELATIVE = 0.5
#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT = 5.0


@dataclass
class RankResult:
    """The Table 6.2 matrix of segments × states.

    Attributes
    ----------
    source : dict
        ``{"skill": NAME}`` or ``{"library": DIR}``.
    segments : list of int
        Segment numbers (1-based, as ``sctlearn build --select`` names them).
    states : list of str
        ``skill.state`` labels, the columns.
    constrained : list of bool
        Per state: has active constraints (else its L_AC is 0 by definition).
    l_ac, l_im_ac : ndarray (S, Q)
        Eq. 6.4 and eq. 6.5, m + α·rad.
    baseline : ndarray (S, Q)
        Eq. 6.4 over the segment's free-motion negatives (m + α·rad).
    motion : ndarray (S,)
        Size of each segment's free-motion negatives (mean Dist from their poses).
    top : int
        How many states ``best`` keeps per segment.
    skipped : list of dict
        Library skills that could not be ranked: ``{"skill", "reason"}``.
    bindings : dict
        Skill name → entity → ``{"instance", "class"}``.
    """

    source: dict[str, str]
    segments: list[int]
    states: list[str]
    constrained: list[bool]
    l_ac: NDArray[np.float64]
    l_im_ac: NDArray[np.float64]
    baseline: NDArray[np.float64]
    motion: NDArray[np.float64]
    top: int = 3
    skipped: list[dict[str, str]] = field(default_factory=list)
    bindings: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def restriction(self) -> NDArray[np.float64]:
        """``baseline / motion`` (S, Q): the fraction of free motion each state takes away."""
        m = np.where(self.motion > 0, self.motion, np.inf)
        return self.baseline / m[:, None]

    @property
    def relative(self) -> NDArray[np.float64]:
        """``L_IM+AC / baseline`` (S, Q); inf where the baseline is 0."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.baseline > 0, self.l_im_ac / self.baseline, np.inf)

    def ranked(self, i: int) -> list[int]:
        """Columns ranked for segment row ``i``: constrained, restriction ≥
        :data:`MIN_RESTRICTION`, by ascending relative cost (ties by L_IM+AC)."""
        rel, res = self.relative, self.restriction
        cols = [j for j, c in enumerate(self.constrained) if c and res[i, j] >= MIN_RESTRICTION]
        return sorted(cols, key=lambda j: (rel[i, j], self.l_im_ac[i, j]))

    def weak(self, i: int) -> list[int]:
        """Constrained columns that hardly restrict segment row ``i`` (not ranked)."""
        res = self.restriction
        return [j for j, c in enumerate(self.constrained) if c and res[i, j] < MIN_RESTRICTION]

    def best(self) -> list[dict[str, Any]]:
        """Per segment, the ``top`` ranked states (:meth:`ranked`)."""
        out = []
        rel, res = self.relative, self.restriction
        for i, seg in enumerate(self.segments):
            for j in self.ranked(i)[: self.top]:
                out.append(
                    {
                        "segment": seg,
                        "state": self.states[j],
                        "L_AC": float(self.l_ac[i, j]),
                        "L_IM_AC": float(self.l_im_ac[i, j]),
                        "relative": float(rel[i, j]),
                        "restriction": float(res[i, j]),
                    }
                )
        return out

    def unmatched(self) -> list[int]:
        """Segments (1-based) whose best ranked state still costs :data:`MATCH_RELATIVE` of
        free motion or more (or that have no ranked state)."""
        rel = self.relative
        out = []
        for i, seg in enumerate(self.segments):
            r = self.ranked(i)
            if not r or rel[i, r[0]] >= MATCH_RELATIVE:
                out.append(seg)
        return out

    def winners(self) -> set[tuple[int, str]]:
        """``(segment, state)`` of each segment's best-ranked state."""
        return {(s, b) for s in self.segments if (b := self.best_state(s)) is not None}

    def best_state(self, segment: int) -> str | None:
        """The best-ranked state of a segment (1-based), or None."""
        for b in self.best():
            if b["segment"] == segment:
                return str(b["state"])
        return None

    def to_json(self) -> dict[str, Any]:
        """The ``sctlearn rank --json`` document (keys documented in ``docs/cli.md``)."""
        return {
            **self.source,
            "segments": list(self.segments),
            "states": list(self.states),
            "L_AC": [[float(v) for v in row] for row in self.l_ac],
            "L_IM_AC": [[float(v) for v in row] for row in self.l_im_ac],
            "baseline": [[float(v) for v in row] for row in self.baseline],
            "motion": [float(v) for v in self.motion],
            "best": self.best(),
            "unconstrained": [
                s for s, c in zip(self.states, self.constrained, strict=True) if not c
            ],
            "notes": [
                f"{s}: no active constraints, L_AC is 0 by definition (not ranked)"
                for s, c in zip(self.states, self.constrained, strict=True)
                if not c
            ]
            + [
                f"segment {s}: no state matches it (the best costs >= {MATCH_RELATIVE:g} of "
                "free motion)"
                for s in self.unmatched()
            ],
            "weak": [
                {"segment": seg, "states": [self.states[j] for j in self.weak(i)]}
                for i, seg in enumerate(self.segments)
            ],
            "skipped": list(self.skipped),
            "bindings": self.bindings,
            "settings": self.settings,
        }


def segments_from_document(doc: Any) -> tuple[list[SegmentData], SegmentFrame]:
    """The segments of a :class:`~sctlearn.segment.SegmentDocument` and their object frame.

    Raises
    ------
    FrameError
        When the demonstrations are in different frames.
    """
    from sctlearn.errors import FrameError

    frames = {rec.get("object") or rec.get("pose_frame") for rec in doc.demo_records}
    objects = {rec.get("object") for rec in doc.demo_records}
    if len(frames) > 1:
        raise FrameError(
            f"the demonstrations are in different frames ({', '.join(sorted(map(str, frames)))})"
        )
    obj = objects.pop() if len(objects) == 1 else None
    segs = []
    for k in range(doc.n_segments):
        demos = doc.segment_demos(k)
        segs.append(SegmentData(k, [d.poses for d in demos], [d.t for d in demos]))
    return segs, SegmentFrame(obj)


def load_library(directory: str | Path) -> tuple[list[Skill], list[dict[str, str]]]:
    """Every skill file of a folder; the invalid ones are returned as ``{"skill", "reason"}``."""
    d = Path(directory)
    if not d.is_dir():
        raise ArgumentError(f"{d}: not a directory", param="library")
    files = sorted([*d.glob("*.yaml"), *d.glob("*.yml")])
    if not files:
        raise ArgumentError(f"{d}: no skill files (*.yaml)", param="library")
    skills, skipped = [], []
    for f in files:
        try:
            skills.append(load_skill(f))
        except SctlearnError as exc:
            skipped.append({"skill": f.name, "reason": str(exc)})
    return skills, skipped


def _pair_seed(seed: int, segment: int, label: str) -> np.random.SeedSequence:
    return np.random.SeedSequence([seed, segment, zlib.crc32(label.encode())])


def _score_pair(
    skill: Skill,
    state: str,
    binding: Binding,
    seg: SegmentData,
    seed: int,
    config: ESConfig,
    max_displacements: int | None,
) -> StateScore:
    rng = np.random.default_rng(_pair_seed(seed, seg.index, f"{skill.name}.{state}"))
    return score_state(skill, state, binding, seg, rng, config, True, max_displacements)


def _dask_client(scheduler: str):
    try:
        from dask.distributed import Client
    except ImportError:  # pragma: no cover - dask is a dependency
        raise ArgumentError("dask needs dask[distributed] installed", param="backend") from None
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise ArgumentError(
            f"--scheduler {scheduler}: cannot reach the Dask scheduler within "
            f"{CONNECT_TIMEOUT:g} s ({msg[:160]})"
        ) from None


def run_parallel(
    fn, tasks: Sequence[tuple], jobs: int = 1, backend: str = "loky", scheduler: str | None = None
) -> list[Any]:
    """``[fn(*t) for t in tasks]`` in parallel with joblib (``loky`` processes, or the ``dask``
    backend on the cluster at ``scheduler``); results in task order.

    Raises
    ------
    ArgumentError
        On an unknown backend, ``jobs < 1``, ``dask`` without a scheduler, or a scheduler that
        does not answer within :data:`CONNECT_TIMEOUT` seconds.
    """
    import joblib

    if backend not in BACKENDS:
        raise ArgumentError(f"{backend!r}: expected one of {', '.join(BACKENDS)}", param="backend")
    if int(jobs) < 1:
        raise ArgumentError(f"must be >= 1, got {jobs}", param="jobs")
    if backend == "dask":
        if not scheduler:
            raise ArgumentError("dask needs a scheduler address (tcp://host:8786)", param="backend")
        client = _dask_client(scheduler)
        try:
            with joblib.parallel_config(backend="dask", client=client):
                return joblib.Parallel(n_jobs=-1)(joblib.delayed(fn)(*t) for t in tasks)
        finally:
            client.close()
    if scheduler:
        raise ArgumentError("only used with the dask backend", param="scheduler")
    if jobs == 1 or len(tasks) <= 1:
        return [fn(*t) for t in tasks]
    return joblib.Parallel(n_jobs=int(jobs), backend="loky")(joblib.delayed(fn)(*t) for t in tasks)


def rank_segments(
    segments: Sequence[SegmentData],
    frame: SegmentFrame,
    skills: Sequence[Skill],
    *,
    source: dict[str, str] | None = None,
    skipped: Sequence[dict[str, str]] = (),
    top: int = 3,
    jobs: int = 1,
    backend: str = "loky",
    scheduler: str | None = None,
    seed: int = 0,
    max_displacements: int | None = None,
    config: ESConfig = ESConfig(),
    world: WorldModel | None = None,
) -> RankResult:
    """The L_AC / L_IM+AC matrix of ``segments`` against every state of ``skills``.

    Parameters
    ----------
    segments : sequence of SegmentData
        Object-frame segments (:func:`segments_from_document`).
    frame : SegmentFrame
        The object frame they are expressed in.
    skills : sequence of Skill
        One skill (``--skill``) or a library.
    source : dict, optional
        ``{"skill": NAME}`` or ``{"library": DIR}`` for the result (default: the first skill).
    skipped : sequence of dict
        Library skills already rejected (invalid files), kept in the result.
    top : int
        States listed per segment in ``best``.
    jobs, backend, scheduler
        Parallelism: ``jobs`` local processes (``loky``), or a Dask scheduler address.
    seed : int
        Seed of the evolution strategy (each pair derives its own stream).
    max_displacements : int, optional
        L_IM+AC scores at most this many displacements per segment, evenly spaced.

    Raises
    ------
    FrameError
        For a single skill that cannot be bound in the segments' object frame.
    ArgumentError
        On bad options, an unreachable scheduler, or a library with no rankable skill.
    """
    if int(top) < 1:
        raise ArgumentError(f"must be >= 1, got {top}", param="top")
    if not segments:
        raise ArgumentError("no segments to rank")
    world = world if world is not None else default_world()
    skipped = list(skipped)
    bound: list[tuple[Skill, Binding]] = []
    for sk in skills:
        try:
            bound.append((sk, bind_skill(sk, frame, world)))
        except SctlearnError as exc:
            if len(skills) == 1 and not skipped:
                raise
            skipped.append({"skill": sk.name, "reason": str(exc)})
    if not bound:
        raise ArgumentError(
            "no skill can be ranked: "
            + "; ".join(f"{s['skill']}: {s['reason']}" for s in skipped)[:300]
        )
    from sctlearn.transfer.probe import describe

    columns = [(sk, b, st) for sk, b in bound for st in sk.states]
    tasks = [
        (sk, st, b, seg, int(seed), config, max_displacements)
        for seg in segments
        for sk, b, st in columns
    ]
    scores: list[StateScore] = run_parallel(_score_pair, tasks, jobs, backend, scheduler)
    S, Q = len(segments), len(columns)
    mats = {
        key: np.array([getattr(s, key) for s in scores], dtype=np.float64).reshape(S, Q)
        for key in ("l_ac", "l_im_ac", "baseline")
    }
    # the negatives are the segment's: their size is the same for every state
    motion = np.array([s.motion for s in scores], dtype=np.float64).reshape(S, Q).max(axis=1)
    constrained = [bool(sk.state(st).active_constraints) for sk, _, st in columns]
    src = source or {"skill": bound[0][0].name}
    return RankResult(
        source=src,
        segments=[seg.index + 1 for seg in segments],
        states=[f"{sk.name}.{st}" for sk, _, st in columns],
        constrained=constrained,
        **mats,
        motion=motion,
        top=int(top),
        skipped=skipped,
        bindings={sk.name: describe(b) for sk, b in bound},
        settings={
            "seed": int(seed),
            "max_displacements": max_displacements,
            "es": {
                "sigma0": 0.2,
                "factor": 0.6,
                "popsize": config.popsize,
                "max_generations": config.max_generations,
            },
            "object": frame.object_id,
            "baseline": {
                "negatives_per_pose": N_NEGATIVES,
                "max_poses": MAX_BASELINE_POSES,
                "min_restriction": MIN_RESTRICTION,
                "match_relative": MATCH_RELATIVE,
            },
        },
    )


def plot_heatmap(result: RankResult, path: str | Path) -> None:
    """Save the two matrices as annotated heatmaps (Table 6.2 layout: rows = segments)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    S, Q = result.l_ac.shape
    width = min(4 + 0.9 * Q, 40)
    fig, axes = plt.subplots(2, 1, figsize=(width, 1.6 + 1.3 * S * 2), constrained_layout=True)
    finite = np.concatenate([result.l_ac.ravel(), result.l_im_ac.ravel()])
    vmax = float(np.nanpercentile(finite, 95)) or 1.0
    best = result.winners()
    for ax, mat, title, is_ac in (
        (axes[0], result.l_ac, "L_AC (eq. 6.4)", True),
        (axes[1], result.l_im_ac, "L_IM+AC (eq. 6.5)", False),
    ):
        shown = np.array(mat, dtype=float)
        for j, c in enumerate(result.constrained):
            if not c:
                shown[:, j] = np.nan  # not ranked: grey
        im = ax.imshow(shown, cmap="viridis_r", vmin=0, vmax=vmax, aspect="auto")
        ax.set_title(f"{title}, m + 0.2 m/rad · rad; red = best state of the segment")
        ax.set_xticks(range(Q), result.states, rotation=35, ha="right", fontsize=8)
        ax.set_yticks(range(S), [f"segment {s}" for s in result.segments])
        for i in range(S):
            for j in range(Q):
                free = not result.constrained[j]
                if free:
                    txt = "0\n(no AC)" if is_ac else f"{mat[i, j]:.3f}\n(no AC)"
                else:
                    txt = f"{mat[i, j]:.3f}"
                bold = (result.segments[i], result.states[j]) in best
                dark = not free and mat[i, j] > 0.5 * vmax
                ax.text(
                    j,
                    i,
                    txt,
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="red" if bold else ("white" if dark else "black"),
                    fontweight="bold" if bold else "normal",
                )
        fig.colorbar(im, ax=ax, shrink=0.8)
    from sctlearn.io.atomic import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
