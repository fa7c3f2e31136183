"""Fit every model to every segment and rank them (what ``sctlearn fit`` runs).

Work is split into one task per (segment, model) — its M restarts run in lockstep in one
process — and run with a joblib backend when ``jobs > 1`` (:func:`run_tasks`); seeds derive
from ``(seed, segment, model, restart)`` so the result does not depend on scheduling, on the
backend or on ``jobs``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.constraints import FIT_SURFACES, FIT_VOLUMES, get_model_class
from sctlearn.errors import ArgumentError, FitError, InputFileError
from sctlearn.fit.fitting import (
    ALPHA,
    BETA,
    RESTARTS,
    SEARCH_POSES,
    ModelFit,
    RestartResult,
    best_of,
    check_fittable,
    check_options,
    fit_restarts,
    restart_seed,
)
from sctlearn.fit.kmp_volume import KMP, fit_kmp_row, kmp_file_name
from sctlearn.fit.ranking import (
    PATH_NOISE_FRACTION,
    information,
    nested_deviation,
    selection_noise,
    sort_rows,
    suggest,
)
from sctlearn.fit.specs import FitData
from sctlearn.io.demonstration import Demonstration

__all__ = [
    "SegmentInput",
    "FitReport",
    "segments_from_demos",
    "segments_from_document",
    "load_segments",
    "parse_models",
    "fit_segments",
]

log = logging.getLogger(__name__)

DEFAULT_MODELS = FIT_SURFACES + FIT_VOLUMES


@dataclass(frozen=True)
class SegmentInput:
    """The poses of one segment, concatenated over demonstrations.

    Attributes
    ----------
    index : int
    poses : (N, 4, 4)
    has_orientation : bool
        False if any contributing demonstration is position-only.
    event : str
        Event that opened the segment (from segments.json), or ``""``.
    source : str
        Where the poses came from (file names).
    document : SegmentDocument or None
        The segments document the segment is part of (its demonstrations are what a KMP is
        fitted on); None for input that was not segmented.
    """

    index: int
    poses: NDArray[np.float64]
    has_orientation: bool = True
    event: str = ""
    source: str = ""
    document: Any = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class FitReport:
    """Result of :func:`fit_segments`: the JSON document plus the fitted models.

    ``kmp_models`` maps the file name of each KMP row (``params.file``) to its
    :class:`sctlearn.kmp.io.KMPModel`; :func:`sctlearn.fit.kmp_volume.write_fits` writes
    them beside the document.
    """

    document: dict[str, Any]
    fits: dict[tuple[int, str], ModelFit]
    kmp_models: dict[str, Any] = field(default_factory=dict)

    @property
    def segments(self) -> list[dict[str, Any]]:
        return self.document["segments"]

    def best(self, segment: int, kind: str) -> ModelFit | None:
        """The suggested model fit of a segment's ``"surface"`` or ``"volume"`` class."""
        seg = next(s for s in self.segments if s["index"] == segment)
        name = seg["suggested"][kind]
        return None if name is None else self.fits[(segment, name)]


def segments_from_demos(demos: Sequence[Demonstration]) -> list[SegmentInput]:
    """One segment per demonstration (input that has not been segmented)."""
    return [
        SegmentInput(i, d.poses, d.has_orientation, "", d.source.path) for i, d in enumerate(demos)
    ]


def segments_from_document(doc: Any) -> list[SegmentInput]:
    """The segments of a :class:`sctlearn.segment.document.SegmentDocument`: segment k's poses
    are ``demo.poses[start:end]`` concatenated over the demonstrations."""
    out = []
    demos = doc.demos
    for seg in doc.segments:
        parts = [d.poses[a:b] for d, (a, b) in zip(demos, seg.ranges, strict=True)]
        parts = [p for p in parts if len(p)]
        poses = np.concatenate(parts) if parts else np.zeros((0, 4, 4))
        out.append(
            SegmentInput(
                seg.index,
                poses,
                all(d.has_orientation for d in demos),
                seg.event,
                ", ".join(Path(r.get("path", "")).name for r in doc.demo_records),
                doc,
            )
        )
    return out


def _is_segments_json(path: Path) -> bool:
    if path.suffix.lower() != ".json" or not path.is_file():
        return False
    return True


def load_segments(
    path: str | Path,
    *,
    object: str | None = None,
    **load_options: Any,  # noqa: A002
) -> list[SegmentInput]:
    """Segments from a ``segments.json``, a demonstration file (one segment) or a folder of
    demonstrations (one segment per file).

    Parameters
    ----------
    path
        The input.
    object
        For demonstration files: express each in this object's frame (a /tf frame, as
        ``sctlearn segment --object``) before fitting. A ``segments.json`` carries its own
        frame, so giving ``object`` with one is an :class:`ArgumentError`.
    load_options
        Passed to :func:`sctlearn.io.load_demonstration`.
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such file or directory")
    if _is_segments_json(p):
        if object is not None:
            raise ArgumentError(
                f"{p.name}: a segments file carries its own frame; object applies to "
                "demonstration files (segment with --object instead)"
            )
        from sctlearn.segment.document import read_segments

        return segments_from_document(read_segments(p))
    from sctlearn.io import load_demonstration, load_demonstrations  # type: ignore[attr-defined]

    if object is not None:
        objs = list(load_options.get("objects") or [])
        load_options["objects"] = objs if object in objs else [*objs, object]
    if p.is_dir() and not (p / "metadata.yaml").is_file():
        demos = list(load_demonstrations(p, **load_options))
    else:
        demos = [load_demonstration(p, **load_options)]
    if object is not None:
        demos = [d.to_object_frame(object) for d in demos]
    return segments_from_demos(demos)


def parse_models(models: str | Sequence[str] | None) -> tuple[str, ...]:
    """Canonical model names from ``"plane,prismatic"`` or a list; None → the nine of §6.2.

    ``KMP`` (any case) adds the generalized cylinder of a KMP as a volume
    (:mod:`sctlearn.fit.kmp_volume`); it is never part of the default.

    Raises :class:`sctlearn.errors.ModelError` (listing the valid names) for unknown names
    and :class:`FitError` for models that cannot be fitted (``Sphere``, ``Box``).
    """
    if models is None:
        return DEFAULT_MODELS
    items = models.split(",") if isinstance(models, str) else list(models)
    names: list[str] = []
    for item in items:
        item = item.strip()
        if not item:
            continue
        if item.upper() == KMP:
            if KMP not in names:
                names.append(KMP)
            continue
        cls = get_model_class(item)
        if cls.name not in DEFAULT_MODELS:
            raise FitError(f"{cls.name} cannot be fitted (fittable: {', '.join(DEFAULT_MODELS)})")
        if cls.name not in names:
            names.append(cls.name)
    if not names:
        raise ArgumentError("no model named", param="models")
    return tuple(names)


@dataclass(frozen=True)
class FitTask:
    """One unit of work: all M restarts of one model on one segment."""

    segment: int
    model: str
    data: FitData
    seeds: tuple[np.random.SeedSequence, ...]
    options: dict[str, Any]


@dataclass(frozen=True)
class TaskResult:
    """What a worker sends back for a :class:`FitTask`."""

    segment: int
    model: str
    restarts: list[RestartResult]
    best: RestartResult
    seconds: float


def run_task(task: FitTask) -> TaskResult:
    """Fit one model to one segment (:func:`sctlearn.fit.fitting.fit_restarts`)."""
    t0 = time.perf_counter()
    restarts, best = fit_restarts(task.model, task.data, task.seeds, **task.options)
    return TaskResult(task.segment, task.model, restarts, best, time.perf_counter() - t0)


def check_backend(backend: str, jobs: int, scheduler: str | None) -> None:
    """The checks :func:`run_tasks` makes before any work (``sctlearn rank``'s rules).

    Raises
    ------
    ArgumentError
        An unknown backend, ``jobs < 1``, ``dask`` without a scheduler, or a scheduler with
        ``loky``.
    """
    from sctlearn.transfer.rank import BACKENDS

    if backend not in BACKENDS:
        raise ArgumentError(f"{backend!r}: expected one of {', '.join(BACKENDS)}", param="backend")
    if int(jobs) < 1:
        raise ArgumentError(f"must be >= 1, got {jobs}", param="jobs")
    if backend == "dask" and not scheduler:
        raise ArgumentError("dask needs a scheduler address (tcp://host:8786)", param="backend")
    if backend != "dask" and scheduler:
        raise ArgumentError("only used with the dask backend", param="scheduler")


def run_tasks(
    tasks: Sequence[FitTask],
    jobs: int = 1,
    backend: str = "loky",
    on_result: Callable[[int, TaskResult], None] | None = None,
    scheduler: str | None = None,
    **backend_options: Any,
) -> list[TaskResult]:
    """Run fit tasks in this process, in local worker processes, or on a Dask cluster.

    Parameters
    ----------
    tasks
        From :func:`fit_segments`'s planning step; results are independent of the order
        and the backend (every task carries its own seeds).
    jobs
        Local workers (``n_jobs`` of joblib's ``loky`` backend); 1 runs here, sequentially.
    backend
        ``"loky"`` (local processes) or ``"dask"``: the tasks go to the cluster at
        ``scheduler`` through joblib's ``dask`` backend, by the same function ``sctlearn rank``
        uses (:func:`sctlearn.transfer.rank.run_parallel`).
    on_result
        Called as ``on_result(i, result)``: in completion order for ``loky``, after the
        cluster has returned every result for ``dask``.
    scheduler
        Dask scheduler address (``tcp://host:8786``); only with ``backend="dask"``.
    backend_options
        Passed to :func:`joblib.parallel_config` (``loky`` with ``jobs > 1``).

    Raises
    ------
    ArgumentError
        See :func:`check_backend`; also a scheduler that does not answer within
        :data:`sctlearn.transfer.rank.CONNECT_TIMEOUT` seconds.
    """
    check_backend(backend, jobs, scheduler)
    out: list[TaskResult] = []
    if backend == "dask":
        from sctlearn.transfer.rank import run_parallel

        out = run_parallel(run_task, [(t,) for t in tasks], jobs, backend, scheduler)
        for i, r in enumerate(out):
            if on_result is not None:
                on_result(i, r)
        return out
    if int(jobs) == 1 or len(tasks) <= 1:
        for i, task in enumerate(tasks):
            r = run_task(task)
            out.append(r)
            if on_result is not None:
                on_result(i, r)
        return out
    from joblib import Parallel, delayed, parallel_config

    with parallel_config(backend=backend, n_jobs=int(jobs), **backend_options):
        gen = Parallel(return_as="generator")(delayed(run_task)(t) for t in tasks)
        for i, r in enumerate(gen):
            out.append(r)
            if on_result is not None:
                on_result(i, r)
    return out


def fit_segments(
    segments: Sequence[SegmentInput],
    *,
    models: str | Sequence[str] | None = None,
    restarts: int = RESTARTS,
    alpha: float = ALPHA,
    beta: float = BETA,
    seed: int = 0,
    jobs: int = 1,
    projection: str = "inside",
    max_poses: int | None = None,
    maxfevals: int | None = None,
    search_poses: int | None = SEARCH_POSES,
    on_progress: Callable[[int, int], None] | None = None,
    on_result: Callable[[TaskResult], None] | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    backend_options: dict[str, Any] | None = None,
    kmp_stem: str = "fits",
    kmp_object_class: str | None = None,
) -> FitReport:
    """Fit and rank the models on every segment (thesis §6.3.3, Table 6.1).

    Parameters
    ----------
    segments
        From :func:`load_segments` (or built in memory).
    models
        Model names (default: the nine of §6.2).
    restarts, alpha, beta
        M, α and β of §6.4.1 (defaults 20, 0.2, 0.4).
    seed
        Base seed; results are identical for any ``jobs``.
    jobs
        Worker processes (joblib); 1 runs in this process.
    projection
        Projection of volume models while fitting and in the output (default ``inside``).
    max_poses, maxfevals, search_poses
        See :func:`sctlearn.fit.fitting.fit_model`.
    on_progress
        Called as ``on_progress(done, total)`` after each fitted (segment, model).
    on_result
        Called with each :class:`TaskResult` (segment, model, restarts, seconds) as it
        arrives, after ``on_progress``.
    backend, scheduler
        ``"loky"`` (``jobs`` local processes) or ``"dask"`` with a scheduler address
        (``tcp://host:8786``): the same code path as ``sctlearn rank`` (see
        :func:`run_tasks`); the document does not depend on the backend.
    backend_options
        Options of :func:`joblib.parallel_config` for the ``loky`` loop.
    kmp_stem, kmp_object_class
        With ``KMP`` among the models: the model files are named
        ``<kmp_stem>.seg<K>.kmp.npz`` (the stem of the fits file they go beside), and
        carry this object class (:func:`sctlearn.fit.kmp_volume.fit_kmp_row`).

    Returns
    -------
    FitReport
        ``document`` is the JSON of ``docs/fit.md``: ``{"settings", "segments": [{"index",
        "n_poses", "surfaces", "volumes", "suggested", "skipped", ...}]}``.
    """
    check_options(restarts, alpha, beta, projection)
    check_backend(backend, jobs, scheduler)
    names = parse_models(models)
    if not segments:
        raise FitError("no segments to fit")
    datas: dict[int, FitData] = {}
    skipped: dict[int, list[dict[str, str]]] = {}
    opts = {
        "alpha": alpha,
        "beta": beta,
        "projection": projection,
        "maxfevals": maxfevals,
        "search_poses": search_poses,
    }
    tasks: list[FitTask] = []
    for seg in segments:
        data = FitData.from_poses(seg.poses, seg.has_orientation, max_poses)
        datas[seg.index] = data
        skipped[seg.index] = []
        for name in names:
            if name == KMP:
                continue
            try:
                check_fittable(name, data)
            except FitError as exc:
                skipped[seg.index].append({"model": name, "reason": str(exc)})
                continue
            seeds = tuple(restart_seed(seed, seg.index, name, k) for k in range(int(restarts)))
            tasks.append(FitTask(seg.index, name, data, seeds, opts))

    kmp_rows: dict[int, dict[str, Any]] = {}
    kmp_models: dict[str, Any] = {}
    if KMP in names:
        for seg in segments:
            file = kmp_file_name(kmp_stem, seg.index)
            try:
                row, model = fit_kmp_row(
                    seg.document,
                    seg.index,
                    datas[seg.index],
                    beta=beta,
                    file=file,
                    object_class=kmp_object_class,
                    seed=seed,
                )
            except FitError as exc:
                skipped[seg.index].append({"model": KMP, "reason": str(exc)})
                continue
            kmp_rows[seg.index], kmp_models[file] = row, model
    if not tasks and not kmp_rows:
        reasons = [f"segment {k}: {r['reason']}" for k, rs in skipped.items() for r in rs]
        more = f" (and {len(reasons) - 6} more)" if len(reasons) > 6 else ""
        raise FitError(f"every model was skipped: {'; '.join(reasons[:6])}{more}")
    total = len(tasks)
    results: dict[tuple[int, str], TaskResult] = {}
    t_start = time.perf_counter()

    def collect(i: int, r: TaskResult) -> None:
        results[(r.segment, r.model)] = r
        if on_progress is not None:
            on_progress(i + 1, total)
        if on_result is not None:
            on_result(r)

    run_tasks(tasks, jobs, backend, collect, scheduler, **(backend_options or {}))
    wall = time.perf_counter() - t_start
    seconds = {k: r.seconds for k, r in results.items()}

    fits: dict[tuple[int, str], ModelFit] = {}
    seg_docs = []
    for seg in segments:
        data = datas[seg.index]
        H = se3.make_pose(data.R, data.p)
        scale = selection_noise(H, data.noise_pos, data.noise_rot, data.has_orientation)
        surfaces, volumes = [], []
        for name in names:
            key = (seg.index, name)
            if key not in results:
                continue
            fit = best_of(
                name,
                data,
                results[key].restarts,
                results[key].best,
                alpha=alpha,
                beta=beta,
                projection=projection,
                seconds=seconds[key],
            )
            fits[key] = fit
            cls = get_model_class(name)
            info = information(
                fit.model, H, data.noise_pos, data.noise_rot, data.has_orientation, scale=scale
            )
            row: dict[str, Any] = {
                "model": name,
                "cost": fit.cost,
                "bic": info["bic"],
                "loglik": info["loglik"],
                "params": fit.model.get_params(),
                "dofs": list(cls.dofs),
                "n_params": cls.n_params,  # type: ignore[attr-defined]
                "best_restart": fit.best_restart,
                "fit_seconds": round(fit.seconds, 4),
            }
            if cls.kind == "volume":
                row["projection"] = projection
                row["volume"] = fit.model.volume()
                nested = nested_deviation(fit.model, H)
                if nested:
                    row["nested"] = nested
                volumes.append(row)
            else:
                surfaces.append(row)
        if seg.index in kmp_rows:
            volumes.append(kmp_rows[seg.index])
        surfaces, volumes = sort_rows(surfaces), sort_rows(volumes)
        seg_docs.append(
            {
                "index": seg.index,
                "event": seg.event,
                "source": seg.source,
                "n_poses": data.n,
                "position_only": not data.has_orientation,
                "surfaces": surfaces,
                "volumes": volumes,
                "noise": {
                    "position_m": float(data.noise_pos),
                    "rotation_rad": float(data.noise_rot),
                    "selection_position_m": scale[0],
                    "selection_rotation_rad": scale[1],
                },
                "suggested": {
                    "surface": suggest(surfaces),
                    "volume": suggest(volumes, data.noise_pos),
                },
                "skipped": skipped[seg.index],
                "fit_seconds": round(sum(v for (s, _), v in seconds.items() if s == seg.index), 4),
            }
        )
    document = {
        "settings": {
            "models": list(names),
            "restarts": int(restarts),
            "alpha": alpha,
            "beta": beta,
            "seed": seed,
            "jobs": int(jobs),
            "backend": backend,
            "volume_projection": projection,
            "max_poses": max_poses,
            "search_poses": search_poses,
            "suggestion": "bic+nested",
            "path_noise_fraction": PATH_NOISE_FRACTION,
            "wall_seconds": round(wall, 3),
        },
        "segments": seg_docs,
    }
    return FitReport(document=document, fits=fits, kmp_models=kmp_models)


def segment_from_poses(
    poses: npt.ArrayLike, index: int = 0, has_orientation: bool = True
) -> SegmentInput:
    """A :class:`SegmentInput` from raw poses (convenience for scripts and tests)."""
    return SegmentInput(index, np.asarray(poses, dtype=np.float64), has_orientation)
