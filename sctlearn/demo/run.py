"""The main job end to end: :func:`run_demo` learns, proves and reports (``sctlearn demo``).

Per task: ingest the bundled recordings → segment (§6.3.2) → fit every constraint model
(§6.3.3, Table 6.1) → validate the skill → simulated spacemouse, EMG and direct-control trials.
Ranking against the library (§6.3.4, Table 6.2) and building the learned skill are run when
the ``sctlearn.transfer`` package provides them; otherwise the report says, per task, that the
learned skill is not available in this version (no placeholder numbers).

The whole report is written into a temporary folder beside ``out`` and swapped in only when it
is complete, so an error or Ctrl-C leaves the previous report (or nothing) in place.

The work is scheduled across tasks on ``jobs`` worker processes: ingest and segment run in
this process, task after task; each task's fit (with KMP, build and validation), its ranking
and each batch of simulated trials is one unit of work. Free workers take the next unit by
priority — fits first (the learned skill's trials wait for them), then the learned skill's
trials, then rankings and the library and direct-control trials, which nothing waits for — so
the fit of one task runs while the trials of another do, and no core idles while work is left.
Every unit carries its own seeds: the results do not depend on ``jobs`` or the order.
"""

from __future__ import annotations

import contextlib
import heapq
import importlib.util
import itertools
import logging
import os
import shutil
import signal
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent import futures
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from sctlearn.demo import stages
from sctlearn.demo.stages import DemoTask, TrialJob
from sctlearn.errors import ArgumentError
from sctlearn.io.atomic import write_json, write_text

__all__ = ["run_demo", "Summary", "TaskSummary", "StageEvent", "MARKER", "check_out_dir"]

log = logging.getLogger(__name__)

#: Marker file of a report folder; only folders holding it are ever replaced.
MARKER = ".sctlearn-demo"
#: Why the learned skill is missing while ``sctlearn.transfer`` has no ranking/building API.
NOT_AVAILABLE = "learned skill: not available in this version (building a skill)"


@dataclass(frozen=True)
class StageEvent:
    """Progress of :func:`run_demo`: a stage of a task started (``seconds is None``) or ended.

    The ``progress`` callback receives one when a stage starts and one when it ends; stages
    of different tasks interleave (see the module docstring), the stages of one task come in
    their order.

    Attributes
    ----------
    task : str
    stage : str
        ``ingest``, ``segment``, ``fit``, ``rank``, ``build``, ``validate``, ``trials``,
        ``report``.
    seconds : float or None
        Wall time of the finished stage (stages of different tasks overlap).
    detail : str
        One-line result (``5 segments``, ``suggested Cone/Cylinder, …``).
    cpu_seconds : float or None
        CPU time of the finished stage, in the process(es) that ran it.
    """

    task: str
    stage: str
    seconds: float | None = None
    detail: str = ""
    cpu_seconds: float | None = None


@dataclass
class TaskSummary:
    """What :func:`run_demo` found for one task (one row of the summary table).

    Attributes
    ----------
    task : str
    n_demos : int
    segments : int
    events : list of str
        What opened each segment.
    models : list of dict
        Per segment ``{"segment", "surface", "volume"}``: the suggested model of each class.
    top_transferred : list of dict or None
        Per segment the best-matching library state, when ranking is available.
    kmp : dict or None
        The KMP generalized cylinder of :attr:`DemoTask.kmp_segment` (``sctlearn kmp show
        --json``'s summary), for tasks that have one.
    learned : dict
        ``{"available": bool, "skill": path or None, "reason": str}``.
    validation : dict
        Per skill role the ``{"skill", "errors", "warnings"}`` of :func:`stages.validate`.
    trials : dict
        Per ``role/user`` key: ``{"skill", "user", "control", "n", "success_rate",
        "median_time_s"}``.
    shared_direct_ratio : dict
        Per role (``learned``, ``library``): median spacemouse time in shared control over the
        median direct-control time, or None without a baseline.
    stage_seconds : dict
        Wall time of each stage (the trials: from the first batch started to the last done).
    stage_cpu_seconds : dict
        CPU time of each stage (the trials: summed over the batches).
    files : dict
        Report files of the task, relative to the report folder.
    """

    task: str
    n_demos: int = 0
    segments: int = 0
    events: list[str] = field(default_factory=list)
    models: list[dict[str, Any]] = field(default_factory=list)
    top_transferred: list[dict[str, Any]] | None = None
    kmp: dict[str, Any] | None = None
    learned: dict[str, Any] = field(default_factory=dict)
    validation: dict[str, Any] = field(default_factory=dict)
    trials: dict[str, Any] = field(default_factory=dict)
    shared_direct_ratio: dict[str, float | None] = field(default_factory=dict)
    stage_seconds: dict[str, float] = field(default_factory=dict)
    stage_cpu_seconds: dict[str, float] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)


@dataclass
class Summary:
    """Result of :func:`run_demo`; :meth:`to_dict` is ``summary.json`` (``--json``)."""

    out: str
    tasks: list[TaskSummary]
    settings: dict[str, Any]
    wall_seconds: float
    version: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "version": self.version,
            "out": self.out,
            "settings": self.settings,
            "wall_seconds": round(self.wall_seconds, 3),
            "tasks": [asdict(t) for t in self.tasks],
        }


# --------------------------------------------------------------------------- output folder


def check_out_dir(out: Path) -> None:
    """Refuse an ``out`` that exists and is not a previous report (nothing is touched).

    Raises
    ------
    ArgumentError
        ``out`` is a file, or a non-empty folder without the :data:`MARKER` file.
    """
    if not out.exists():
        return
    if not out.is_dir():
        raise ArgumentError(
            f"{out}: exists and is not a folder; refusing to replace it", param="out"
        )
    if (out / MARKER).is_file():
        return
    if any(out.iterdir()):
        raise ArgumentError(
            f"{out}: folder is not empty and is not a previous 'sctlearn demo' report "
            f"(no {MARKER} marker); refusing to touch it — choose another folder",
            param="out",
        )


@contextlib.contextmanager
def _staging(out: Path) -> Iterator[Path]:
    """A temporary folder beside ``out``; swapped in for ``out`` when the block succeeds,
    removed when it fails or is interrupted."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes 0700; a report is an ordinary folder
    try:
        yield tmp
        _swap(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def _swap(tmp: Path, out: Path) -> None:
    """Replace ``out`` by ``tmp`` with two renames, SIGINT held back in between."""
    blocked = False
    if hasattr(signal, "pthread_sigmask"):
        with contextlib.suppress(ValueError, OSError):  # not the main thread
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            blocked = True
    try:
        old = None
        if out.exists():
            check_out_dir(out)  # still a report (or empty) just before replacing it
            old = out.parent / f".{out.name}.old-{uuid.uuid4().hex[:8]}"
            os.replace(out, old)
        os.replace(tmp, out)
    finally:
        if blocked:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


# --------------------------------------------------------------------------- learned skill


def _has(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ImportError:
        return False


def transfer_available() -> dict[str, bool]:
    """Which parts of skill transfer this version has: ``rank`` (``sctlearn.transfer.rank``) and
    ``build`` (``sctlearn.transfer.build``)."""
    return {"rank": _has("sctlearn.transfer.rank"), "build": _has("sctlearn.transfer.build")}


def _top_states(rank_doc: dict[str, Any]) -> list[dict[str, Any]]:
    """Per segment its best-ranked library state (the first of ``best``)."""
    out: dict[Any, dict[str, Any]] = {}
    for b in rank_doc.get("best", []):
        out.setdefault(b["segment"], b)
    return list(out.values())


# --------------------------------------------------------------------------- work units

#: Priority classes of the work units (lower runs first): what unlocks more work goes first —
#: the fit of a task (its learned skill's trials wait for it), then those trials, then the
#: ranking and the library / direct-control trials, which nothing waits for.
PRIORITY = {"fit": 0, "learned": 1, "trace": 1, "rank": 2, "library": 3, "direct": 3}

#: Trials per unit of work: a batch of ``--trials`` trials is queued in parts of at most this
#: many (each part seeds its trials as the whole batch would), so the last units are short and
#: both workers stay busy to the end.
TRIAL_PART = 3


def _timed(fn: Callable[..., Any], *args: Any) -> tuple[Any, float, float]:
    """``fn(*args)`` with its wall and CPU seconds (of the process that ran it)."""
    t0, c0 = time.perf_counter(), time.process_time()
    res = fn(*args)
    return res, time.perf_counter() - t0, time.process_time() - c0


class _Scheduler:
    """Work units on ``jobs`` worker processes (loky, reused across calls), in priority order.

    At most ``jobs`` units are in flight, so the priority queue decides what a freed worker
    runs next; a unit's ``done`` callback (run here, in the calling process) may add units.
    With ``jobs == 1`` the units run in this process, in the same order.
    """

    def __init__(self, jobs: int) -> None:
        self.jobs = jobs
        self._heap: list[tuple[Any, ...]] = []
        self._seq = itertools.count()
        self._running: dict[Any, Callable[[Any], None]] = {}
        self._ex: Any = None
        if jobs > 1:  # before any work, so that abort() always finds the workers to stop
            from joblib.externals.loky import get_reusable_executor

            self._ex = get_reusable_executor(max_workers=jobs)

    def add(
        self,
        priority: tuple[int, int],
        fn: Callable[..., Any],
        args: tuple[Any, ...],
        done: Callable[[tuple[Any, float, float]], None],
        started: Callable[[], None] | None = None,
    ) -> None:
        heapq.heappush(self._heap, (priority, next(self._seq), fn, args, done, started))

    def _pop(self) -> tuple[Callable[..., Any], tuple[Any, ...], Callable[[Any], None]]:
        _, _, fn, args, done, started = heapq.heappop(self._heap)
        if started is not None:
            started()
        return fn, args, done

    def pump(self, block: bool = False) -> None:
        """Start queued units on free workers and handle the finished ones; with ``block``,
        until every unit (including those added meanwhile) is done."""
        if self.jobs == 1:
            while block and self._heap:
                fn, args, done = self._pop()
                done(_timed(fn, *args))
            return
        while True:
            while self._heap and len(self._running) < self.jobs:
                fn, args, done = self._pop()
                self._running[self._ex.submit(_timed, fn, *args)] = done
            if not self._running:
                return
            finished, _ = futures.wait(
                self._running, timeout=None if block else 0, return_when=futures.FIRST_COMPLETED
            )
            if not finished:
                return
            for fut in finished:
                self._running.pop(fut)(fut.result())

    def abort(self) -> None:
        """Drop the queue and stop the workers (error or Ctrl-C)."""
        self._heap.clear()
        for fut in self._running:
            fut.cancel()
        self._running.clear()
        if self._ex is not None:
            self._ex.shutdown(wait=False, kill_workers=True)
            self._ex = None


def _learn_unit(
    task: DemoTask,
    doc: Any,
    tmp: Path,
    restarts: int | None,
    seed: int,
    build: bool,
) -> dict[str, Any]:
    """The fit stage of a task and what follows from it (KMP, build, validate), in one worker:
    ``tmp/<task>/fits.json`` with its plot and meshes, the KMP model of
    :attr:`DemoTask.kmp_segment`, the learned skill file. Returns the summary fields, the fit
    document, the learned skill and per stage ``(name, wall s, CPU s, detail)``."""
    from sctlearn.fit.kmp_volume import write_fits
    from sctlearn.viz.fit import export_meshes, plot_fits

    tdir = tmp / task.name
    out: dict[str, Any] = {"stages": [], "files": {}, "kmp": None, "skill": None}

    def clock() -> Callable[[str, str], None]:
        t0, c0 = time.perf_counter(), time.process_time()

        def stop(name: str, detail: str) -> None:
            out["stages"].append((name, time.perf_counter() - t0, time.process_time() - c0, detail))

        return stop

    stop = clock()
    k = task.kmp_segment if _has("sctlearn.kmp.pipeline") else None
    report, segs = stages.fit(doc, jobs=1, restarts=restarts, seed=seed, kmp=k is not None)
    write_fits(report, tdir / "fits.json")
    plot_fits(report, segs, tdir / "fits.png")
    export_meshes(report, segs, tdir / "constraints.glb")
    out["models"] = [{"segment": s["index"], **s["suggested"]} for s in report.document["segments"]]
    out["fits"] = report.document
    out["files"].update(
        fits=f"{task.name}/fits.json",
        fits_plot=f"{task.name}/fits.png",
        meshes=f"{task.name}/constraints.glb",
    )
    stop(
        "fit",
        "suggested "
        + ", ".join(f"{m['surface'] or '—'}/{m['volume'] or '—'}" for m in out["models"]),
    )

    if k is not None:
        stop = clock()
        mesh, plot = f"segment{k}_kmp.glb", f"segment{k}_kmp.png"
        out["kmp"] = stages.kmp(doc, report, k, tdir / mesh, tdir / plot)
        out["files"].update(
            kmp=f"{task.name}/{out['kmp']['meta']['file']}",
            kmp_mesh=f"{task.name}/{mesh}",
            kmp_plot=f"{task.name}/{plot}",
        )
        inside = out["kmp"]["meta"]["inside_fraction"]
        stop(
            "kmp",
            f"segment {k}: generalized cylinder, {min(inside):.0%}–{max(inside):.0%} of "
            "each demo inside",
        )

    out["learned"] = {"available": False, "skill": None, "reason": NOT_AVAILABLE}
    learned = None
    if build:
        stop = clock()
        built = stages.build(doc, report.document, task, fits_dir=tdir)
        rel = f"{task.name}/{task.name}.learned.yaml"
        built.write(tmp / rel)
        learned = str(tmp / rel)
        out["learned"] = {"available": True, "skill": rel, "reason": ""}
        out["files"]["learned_yaml"] = rel
        out["skill"] = built.skill
        if out["kmp"] is not None:
            out["kmp"]["learned_state"] = built.states[k] if built.files else None
        stop("build", f"{built.skill.name}: states {', '.join(built.states)}")

    stop = clock()
    out["validation"] = {"library": stages.validate(task.library_skill)}
    if learned is not None:
        out["validation"]["learned"] = stages.validate(learned)
    stop(
        "validate",
        "; ".join(
            f"{role} {v['skill']}: {len(v['errors'])} errors, {len(v['warnings'])} warnings"
            for role, v in out["validation"].items()
        ),
    )
    return out


def _rank_unit(doc: Any, seed: int, displacements: int | None) -> dict[str, Any]:
    """The rank stage of a task in one worker (``sctlearn rank --json``'s document)."""
    return stages.rank(doc, jobs=1, seed=seed, max_displacements=displacements)


# --------------------------------------------------------------------------- trials


def _trial_summary(doc: dict[str, Any]) -> dict[str, Any]:
    return {
        "skill": doc["skill"],
        "user": doc["user"],
        "control": doc["control"],
        "n": len(doc["trials"]),
        "success_rate": doc["success_rate"],
        "median_time_s": doc["median_time_s"],
    }


def _ratio(trials: dict[str, Any], role: str) -> float | None:
    shared = trials.get(f"{role}/spacemouse", {}).get("median_time_s")
    direct = trials.get("direct/direct", {}).get("median_time_s")
    if shared is None or not direct:
        return None
    return round(shared / direct, 4)


# --------------------------------------------------------------------------- one task


class _TaskRun:
    """The stages of one task: ingest and segment here, then the fit, rank and trial units
    on the scheduler; the summary and the data the page needs fill in as units finish."""

    def __init__(
        self,
        index: int,
        task: DemoTask,
        tmp: Path,
        out: Path,
        opts: dict[str, Any],
        emit: Callable[[StageEvent], None],
    ) -> None:
        self.index, self.task, self.tmp, self.out, self.opts, self.emit = (
            index,
            task,
            tmp,
            out,
            opts,
            emit,
        )
        self.summ = TaskSummary(task=task.name)
        self.data: dict[str, Any] = {"task": task}
        self.tdir = tmp / task.name
        self._trial_docs: list[dict[str, Any]] = []
        self._trials_left = 0
        self._trials_t0: float | None = None
        self._trials_cpu = 0.0

    def _ended(self, name: str, wall: float, cpu: float | None, detail: str) -> None:
        self.summ.stage_seconds[name] = round(wall, 3)
        if cpu is not None:
            self.summ.stage_cpu_seconds[name] = round(cpu, 3)
        self.emit(StageEvent(self.task.name, name, wall, detail, cpu))

    @contextlib.contextmanager
    def _stage(self, name: str) -> Iterator[dict[str, str]]:
        self.emit(StageEvent(self.task.name, name))
        t0, c0 = time.perf_counter(), time.process_time()
        info = {"detail": ""}
        yield info
        self._ended(name, time.perf_counter() - t0, time.process_time() - c0, info["detail"])

    def start(self, sched: _Scheduler) -> None:
        """Ingest and segment (here), then queue the fit, rank and library trial units."""
        from sctlearn.segment.document import write_segments
        from sctlearn.viz.segment import plot_segments

        task, summ = self.task, self.summ
        self.tdir.mkdir()
        with self._stage("ingest") as info:
            demos, records = stages.ingest(task, self.opts["root"])
            summ.n_demos = len(demos)
            info["detail"] = f"{len(demos)} demos, object {task.object}"
        with self._stage("segment") as info:
            doc = stages.segment(demos, records)
            summ.segments = doc.n_segments
            summ.events = [s.event for s in doc.segments]
            write_segments(doc.relocated(self.out / task.name), self.tdir / "segments.json")
            plot_segments(doc, self.tdir / "segments.png")
            summ.files.update(
                segments=f"{task.name}/segments.json", segments_plot=f"{task.name}/segments.png"
            )
            info["detail"] = f"{doc.n_segments} segments ({', '.join(summ.events)})"
        self.data["segments"] = doc
        self._library_files()

        avail = transfer_available()
        o = self.opts
        sched.add(
            (PRIORITY["fit"], self.index),
            _learn_unit,
            (task, doc, self.tmp, o["restarts"], o["seed"], avail["build"]),
            self._learned,
            lambda: self.emit(StageEvent(task.name, "fit")),
        )
        if avail["rank"]:
            sched.add(
                (PRIORITY["rank"], self.index),
                _rank_unit,
                (doc, o["seed"], o["rank_displacements"]),
                self._ranked,
                lambda: self.emit(StageEvent(task.name, "rank")),
            )
        self._sched = sched
        # the library and direct-control trials need nothing learned: queue them now
        trace = None if avail["build"] else str(self.tdir / "trace.mcap")
        self._queue_trials(stages.trial_jobs(self.task, o["trials"], o["seed"], None, trace))
        if avail["build"]:
            self._trials_left += 3  # learned spacemouse, EMG and the trace, once built

    def _library_files(self) -> None:
        from sctlearn.demo.report import skill_yaml
        from sctlearn.sct import load_skill

        lib = load_skill(self.task.library_skill)
        self.data["skills"] = {"library": lib}
        rel = f"{self.task.name}/{lib.name}.library.yaml"
        write_text(self.tmp / rel, skill_yaml(lib))
        self.summ.files["library_yaml"] = rel

    def _queue_trials(self, jobs: list[TrialJob]) -> None:
        for job in jobs:
            job = replace(job, max_time=self.opts["max_trial_s"])
            parts = [job] if job.record else _trial_parts(job, TRIAL_PART)
            self._trials_left += len(parts)
            for part in parts:
                self._sched.add(
                    (PRIORITY["trace" if job.record else job.role], self.index),
                    stages.run_trial_job,
                    (part,),
                    self._trial_done,
                    self._trial_started,
                )

    def _learned(self, res: tuple[dict[str, Any], float, float]) -> None:
        out = res[0]
        summ = self.summ
        summ.models, summ.kmp, summ.learned = out["models"], out["kmp"], out["learned"]
        summ.validation = out["validation"]
        summ.files.update(out["files"])
        self.data["fits"] = out["fits"]
        if out["skill"] is not None:
            self.data["skills"]["learned"] = out["skill"]
        for i, (name, wall, cpu, detail) in enumerate(out["stages"]):
            if i:
                self.emit(StageEvent(self.task.name, name))
            self._ended(name, wall, cpu, detail)
        learned = out["learned"]["skill"]
        if learned is not None:
            self._trials_left -= 3
            path = str(self.tmp / learned)
            jobs = stages.trial_jobs(self.task, self.opts["trials"], self.opts["seed"], path, None)
            jobs = [j for j in jobs if j.role == "learned"]
            jobs.append(replace(jobs[0], trials=1, record=str(self.tdir / "trace.mcap")))
            self._queue_trials(jobs)

    def _ranked(self, res: tuple[dict[str, Any], float, float]) -> None:
        rank_doc, wall, cpu = res
        write_json(self.tdir / "rank.json", rank_doc)
        self.summ.files["rank"] = f"{self.task.name}/rank.json"
        self.summ.top_transferred = _top_states(rank_doc)
        self.data["rank"] = rank_doc
        self._ended(
            "rank",
            wall,
            cpu,
            f"{len(rank_doc['states'])} library states; best "
            + ", ".join(f"{b['segment']}: {b['state']}" for b in self.summ.top_transferred),
        )

    def _trial_started(self) -> None:
        if self._trials_t0 is None:
            self._trials_t0 = time.perf_counter()
            self.emit(StageEvent(self.task.name, "trials"))

    def _trial_done(self, res: tuple[dict[str, Any], float, float]) -> None:
        self._trial_docs.append(res[0])
        self._trials_cpu += res[2]
        self._trials_left -= 1
        if self._trials_left == 0:
            self._trials_finished()

    def _trials_finished(self) -> None:
        summ, name = self.summ, self.task.name
        order = {k: i for i, k in enumerate(("learned", "library", "direct"))}
        docs = sorted(self._trial_docs, key=lambda d: (order[d["role"]], d["user"]))
        runs = _join_parts([d for d in docs if d["key"] != "trace"])
        write_json(self.tdir / "trials.json", {"task": name, "runs": list(runs.values())})
        summ.trials = {k: _trial_summary(d) for k, d in runs.items()}
        summ.shared_direct_ratio = {
            role: _ratio(summ.trials, role) for role in ("learned", "library")
        }
        tr = next(d for d in docs if d["key"] == "trace")
        summ.files.update(trials=f"{name}/trials.json", trace=f"{name}/trace.mcap")
        self.data["trace"] = {"skill": tr["skill"], "role": tr["role"], "trial": tr["trials"][0]}
        self.data["runs"] = runs
        assert self._trials_t0 is not None
        self._ended(
            "trials",
            time.perf_counter() - self._trials_t0,
            self._trials_cpu,
            ", ".join(f"{k} {100 * v['success_rate']:.0f} %" for k, v in summ.trials.items()),
        )


def _trial_parts(job: TrialJob, size: int) -> list[TrialJob]:
    """``job`` as consecutive parts of at most ``size`` trials (trial indices kept)."""
    return [
        replace(job, first=job.first + k, trials=min(size, job.trials - k))
        for k in range(0, job.trials, size)
    ]


def _join_parts(docs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The run documents of trial parts joined per ``key``, trials in index order, with the
    success rate and median time of the whole batch (as one ``sctlearn run`` reports them)."""
    from sctlearn.sim.results import RunReport, TrialResult

    by_key: dict[str, list[dict[str, Any]]] = {}
    for d in docs:
        by_key.setdefault(d["key"], []).append(d)
    runs = {}
    for key, parts in by_key.items():
        trials = sorted((t for d in parts for t in d["trials"]), key=lambda t: t["trial"])
        d0 = parts[0]
        report = RunReport(
            d0["skill"], d0["world"], d0["user"], d0["control"], [TrialResult(**t) for t in trials]
        )
        runs[key] = {**d0, **report.to_dict()}
    return runs


# --------------------------------------------------------------------------- public API


def run_demo(
    tasks: str | Sequence[str | DemoTask] | None = "all",
    out: str | os.PathLike[str] = "sctlearn-demo",
    trials: int = 10,
    jobs: int | None = None,
    *,
    seed: int = 0,
    restarts: int | None = None,
    rank_displacements: int | None = stages.RANK_MAX_DISPLACEMENTS,
    max_trial_s: float = 120.0,
    demos_root: str | os.PathLike[str] | None = None,
    progress: Callable[[StageEvent], None] | None = None,
) -> Summary:
    """Learn skills from the bundled recordings, prove them in simulated trials, write the
    report (what ``sctlearn demo`` runs).

    Parameters
    ----------
    tasks : str or sequence, default "all"
        ``open-drawer``, ``open-cabinet``, ``pick-cup``, ``pour``, ``all``, or
        :class:`~sctlearn.demo.stages.DemoTask` objects for one's own recordings.
    out : path, default "sctlearn-demo"
        Report folder. Must not exist, be empty, or hold a previous report (marker file
        :data:`MARKER`); it is replaced as a whole when the new report is complete.
    trials : int, default 10
        Simulated trials per skill, user and control scheme; trial ``k`` uses seed
        ``(seed, k)`` exactly as ``sctlearn run --seed``.
    jobs : int, optional
        Worker processes for fitting and for the trial batches (default: all cores).
    seed : int
        Seed of the fits and the trials.
    restarts : int, optional
        CMA-ES restarts M (default: the thesis value 20 of ``sctlearn fit``). Tests lower it;
        the command does not.
    rank_displacements : int, optional
        Displacements per segment scored by L_IM+AC (default 200, as ``sctlearn rank``; None:
        all). Tests lower it; the command does not.
    max_trial_s : float, default 120
        Time limit of one simulated trial, s (``sctlearn run``'s); a trial that has not
        finished by then fails. Tests lower it; the command does not.
    demos_root : path, optional
        Folder holding ``<task folder>/*.mcap`` (default: :func:`stages.demos_dir`).
    progress : callable, optional
        Called with a :class:`StageEvent` when each stage of each task starts and ends.

    Returns
    -------
    Summary
        Also written as ``summary.json`` in the report.

    Raises
    ------
    ArgumentError
        Unknown task (the valid ones are listed), ``trials < 1``, ``jobs < 1``, or ``out`` is
        not a report folder; raised before any work, nothing is written.
    KeyboardInterrupt
        Passed on after removing the partial report; the previous one is intact.
    """
    t_start = time.perf_counter()
    selected = stages.parse_tasks(tasks)
    if int(trials) < 1:
        raise ArgumentError(f"need at least 1 trial, got {trials}", param="trials")
    jobs = int(jobs) if jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        raise ArgumentError(f"must be >= 1, got {jobs}", param="jobs")
    if restarts is not None and int(restarts) < 1:
        raise ArgumentError(f"restarts must be >= 1, got {restarts}")
    if not float(max_trial_s) > 0:
        raise ArgumentError(f"max_trial_s must be > 0, got {max_trial_s}")
    out_path = Path(out)
    check_out_dir(out_path)
    root = Path(demos_root) if demos_root is not None else None
    for t in selected:  # every input exists before any work
        t.recordings(root)
    emit = progress or (lambda ev: None)

    from sctlearn import __version__
    from sctlearn.demo.report import write_report

    settings = {
        "tasks": [t.name for t in selected],
        "trials": int(trials),
        "jobs": jobs,
        "seed": seed,
        "restarts": restarts if restarts is not None else _default_restarts(),
        "rank_displacements": rank_displacements,
        "max_trial_s": float(max_trial_s),
        "segment_method": "auto",
        "transfer": transfer_available(),
    }
    opts = {
        "root": root,
        "trials": int(trials),
        "seed": seed,
        "restarts": restarts,
        "rank_displacements": rank_displacements,
        "max_trial_s": float(max_trial_s),
    }
    with _staging(out_path) as tmp:
        runs = [_TaskRun(i, t, tmp, out_path, opts, emit) for i, t in enumerate(selected)]
        sched = None
        try:
            sched = _Scheduler(jobs)
            for r in runs:  # ingest and segment here while the workers fit and run trials
                r.start(sched)
                sched.pump()
            sched.pump(block=True)
        except BaseException:
            if sched is not None:
                sched.abort()
            raise
        summaries, datas = [r.summ for r in runs], [r.data for r in runs]
        emit(StageEvent("all", "report"))
        t0 = time.perf_counter()
        summary = Summary(
            out=str(out_path),
            tasks=summaries,
            settings=settings,
            wall_seconds=time.perf_counter() - t_start,
            version=__version__,
        )
        write_report(tmp, summary, datas)
        summary.wall_seconds = time.perf_counter() - t_start
        write_json(tmp / "summary.json", summary.to_dict())
        write_json(tmp / MARKER, {"tool": "sctlearn demo", "version": __version__})
        emit(StageEvent("all", "report", time.perf_counter() - t0, f"{out_path}/index.html"))
    return summary


def _default_restarts() -> int:
    from sctlearn.fit.fitting import RESTARTS

    return int(RESTARTS)
