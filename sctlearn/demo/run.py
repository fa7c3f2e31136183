"""The main job end to end: :func:`run_demo` learns, proves and reports (``sctlearn demo``).

Per task: ingest the bundled recordings → segment (§6.3.2) → fit every constraint model
(§6.3.3, Table 6.1) → validate the skill → simulated spacemouse, EMG and direct-control trials.
Ranking against the library (§6.3.4, Table 6.2) and building the learned skill are run when
the ``sctlearn.transfer`` package provides them; otherwise the report says, per task, that the
learned skill is not available in this version (no placeholder numbers).

The whole report is written into a temporary folder beside ``out`` and swapped in only when it
is complete, so an error or Ctrl-C leaves the previous report (or nothing) in place.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
import shutil
import signal
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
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

    Attributes
    ----------
    task : str
    stage : str
        ``ingest``, ``segment``, ``fit``, ``rank``, ``build``, ``validate``, ``trials``,
        ``report``.
    seconds : float or None
        Wall time of the finished stage.
    detail : str
        One-line result (``5 segments``, ``suggested Cone/Cylinder, …``).
    """

    task: str
    stage: str
    seconds: float | None = None
    detail: str = ""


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
        Wall time of each stage.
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
        raise ArgumentError(f"--out {out}: exists and is not a folder; refusing to replace it")
    if (out / MARKER).is_file():
        return
    if any(out.iterdir()):
        raise ArgumentError(
            f"--out {out}: folder is not empty and is not a previous 'sctlearn demo' report "
            f"(no {MARKER} marker); refusing to touch it — choose another --out"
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


# --------------------------------------------------------------------------- trials


def _run_jobs(jobs: list[TrialJob], n_jobs: int) -> list[dict[str, Any]]:
    if n_jobs <= 1 or len(jobs) <= 1:
        return [stages.run_trial_job(j) for j in jobs]
    from joblib import Parallel, delayed

    return list(
        Parallel(n_jobs=min(n_jobs, len(jobs)), backend="loky")(
            delayed(stages.run_trial_job)(j) for j in jobs
        )
    )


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


def _run_task(
    task: DemoTask,
    tmp: Path,
    out: Path,
    *,
    trials: int,
    jobs: int,
    seed: int,
    restarts: int | None,
    rank_displacements: int | None,
    root: Path | None,
    emit: Callable[[StageEvent], None],
) -> tuple[TaskSummary, dict[str, Any]]:
    """Run every stage of ``task`` into ``tmp/<task>``; the summary and the data the page
    needs (segment document, fit document, trial documents, skill files)."""
    from sctlearn.fit.pipeline import FitReport
    from sctlearn.segment.document import write_segments

    tdir = tmp / task.name
    tdir.mkdir()
    summ = TaskSummary(task=task.name)
    data: dict[str, Any] = {"task": task}

    @contextlib.contextmanager
    def stage(name: str) -> Iterator[dict[str, str]]:
        emit(StageEvent(task.name, name))
        t0 = time.perf_counter()
        info = {"detail": ""}
        yield info
        dt = time.perf_counter() - t0
        summ.stage_seconds[name] = round(dt, 3)
        emit(StageEvent(task.name, name, dt, info["detail"]))

    with stage("ingest") as info:
        demos, records = stages.ingest(task, root)
        summ.n_demos = len(demos)
        info["detail"] = f"{len(demos)} demos, object {task.object}"

    with stage("segment") as info:
        doc = stages.segment(demos, records)
        summ.segments = doc.n_segments
        summ.events = [s.event for s in doc.segments]
        write_segments(doc.relocated(out / task.name), tdir / "segments.json")
        from sctlearn.viz.segment import plot_segments

        plot_segments(doc, tdir / "segments.png")
        summ.files.update(
            segments=f"{task.name}/segments.json", segments_plot=f"{task.name}/segments.png"
        )
        info["detail"] = f"{doc.n_segments} segments ({', '.join(summ.events)})"
    data["segments"] = doc

    with stage("fit") as info:
        report, segs = stages.fit(doc, jobs=jobs, restarts=restarts, seed=seed)
        assert isinstance(report, FitReport)
        write_json(tdir / "fits.json", report.document)
        from sctlearn.viz.fit import export_meshes, plot_fits

        plot_fits(report, segs, tdir / "fits.png")
        export_meshes(report, segs, tdir / "constraints.glb")
        summ.models = [
            {"segment": s["index"], **s["suggested"]} for s in report.document["segments"]
        ]
        summ.files.update(
            fits=f"{task.name}/fits.json",
            fits_plot=f"{task.name}/fits.png",
            meshes=f"{task.name}/constraints.glb",
        )
        info["detail"] = "suggested " + ", ".join(
            f"{m['surface'] or '—'}/{m['volume'] or '—'}" for m in summ.models
        )
    data["fits"] = report.document

    if task.kmp_segment is not None and _has("sctlearn.kmp.pipeline"):
        with stage("kmp") as info:
            k = task.kmp_segment
            summ.kmp = stages.kmp(
                doc, k, tdir / f"segment{k}.kmp.npz", tdir / f"segment{k}_kmp.glb", seed=seed
            )
            summ.files.update(
                kmp=f"{task.name}/segment{k}.kmp.npz", kmp_mesh=f"{task.name}/segment{k}_kmp.glb"
            )
            inside = summ.kmp["meta"]["inside_fraction"]
            info["detail"] = (
                f"segment {k}: generalized cylinder, {min(inside):.0%}–{max(inside):.0%} of "
                "each demo inside"
            )

    if transfer_available()["rank"]:
        with stage("rank") as info:
            rank_doc = stages.rank(doc, jobs=jobs, seed=seed, max_displacements=rank_displacements)
            write_json(tdir / "rank.json", rank_doc)
            summ.files["rank"] = f"{task.name}/rank.json"
            summ.top_transferred = _top_states(rank_doc)
            info["detail"] = f"{len(rank_doc['states'])} library states; best " + ", ".join(
                f"{b['segment']}: {b['state']}" for b in summ.top_transferred
            )
        data["rank"] = rank_doc

    learned: str | None = None
    summ.learned = {"available": False, "skill": None, "reason": NOT_AVAILABLE}
    if transfer_available()["build"]:
        with stage("build") as info:
            built = stages.build(doc, report.document, task)
            rel = f"{task.name}/{task.name}.learned.yaml"
            built.write(tmp / rel)
            learned = str(tmp / rel)
            summ.learned = {"available": True, "skill": rel, "reason": ""}
            summ.files["learned_yaml"] = rel
            info["detail"] = f"{built.skill.name}: states {', '.join(built.states)}"
        data["skills_learned"] = built.skill

    with stage("validate") as info:
        summ.validation["library"] = stages.validate(task.library_skill)
        if learned is not None:
            summ.validation["learned"] = stages.validate(learned)
        info["detail"] = "; ".join(
            f"{role} {v['skill']}: {len(v['errors'])} errors, {len(v['warnings'])} warnings"
            for role, v in summ.validation.items()
        )
    from sctlearn.demo.report import skill_yaml
    from sctlearn.sct import load_skill

    lib = load_skill(task.library_skill)
    data["skills"] = {"library": lib}
    if "skills_learned" in data:
        data["skills"]["learned"] = data.pop("skills_learned")
    lib_yaml = f"{task.name}/{lib.name}.library.yaml"
    write_text(tmp / lib_yaml, skill_yaml(lib))
    summ.files["library_yaml"] = lib_yaml

    with stage("trials") as info:
        trace = tdir / "trace.mcap"
        job_list = stages.trial_jobs(task, trials, seed, learned, str(trace))
        docs = _run_jobs(job_list, jobs)
        runs = {d["key"]: d for d in docs if d["key"] != "trace"}
        write_json(tdir / "trials.json", {"task": task.name, "runs": list(runs.values())})
        summ.trials = {k: _trial_summary(d) for k, d in runs.items()}
        summ.shared_direct_ratio = {
            role: _ratio(summ.trials, role) for role in ("learned", "library")
        }
        tr = next(d for d in docs if d["key"] == "trace")
        summ.files.update(trials=f"{task.name}/trials.json", trace=f"{task.name}/trace.mcap")
        data["trace"] = {"skill": tr["skill"], "role": tr["role"], "trial": tr["trials"][0]}
        info["detail"] = ", ".join(
            f"{k} {100 * v['success_rate']:.0f} %" for k, v in summ.trials.items()
        )
    data["runs"] = runs
    return summ, data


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
        raise ArgumentError(f"--trials: need at least 1 trial, got {trials}")
    jobs = int(jobs) if jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        raise ArgumentError(f"--jobs must be >= 1, got {jobs}")
    if restarts is not None and int(restarts) < 1:
        raise ArgumentError(f"restarts must be >= 1, got {restarts}")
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
        "segment_method": "auto",
        "transfer": transfer_available(),
    }
    with _staging(out_path) as tmp:
        summaries, datas = [], []
        for t in selected:
            s, d = _run_task(
                t,
                tmp,
                out_path,
                trials=int(trials),
                jobs=jobs,
                seed=seed,
                restarts=restarts,
                rank_displacements=rank_displacements,
                root=root,
                emit=emit,
            )
            summaries.append(s)
            datas.append(d)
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
