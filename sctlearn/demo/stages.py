"""The stages of the main job, one function each: ingest → segment → fit → validate → trials.

Every stage is a thin call into the package that owns the work (:mod:`sctlearn.io`,
:mod:`sctlearn.segment`, :mod:`sctlearn.fit`, :mod:`sctlearn.sct`, :mod:`sctlearn.sim`) at
that package's default settings — the thesis settings (M = 20 CMA-ES restarts, α = 0.2,
β = 0.4, §6.4.1). :func:`sctlearn.demo.run_demo` chains them per task and writes the report.

The bundled tasks are registered in :data:`DEMO_TASKS`; :class:`DemoTask` also describes a
task of one's own recordings (a folder of MCAP files, the object they are about and a library
skill to compare with).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sctlearn.errors import ArgumentError, InputFileError

__all__ = [
    "DemoTask",
    "DEMO_TASKS",
    "TrialJob",
    "demos_dir",
    "parse_tasks",
    "ingest",
    "segment",
    "fit",
    "validate",
    "rank",
    "RANK_MAX_DISPLACEMENTS",
    "build",
    "kmp",
    "trial_jobs",
    "run_trial_job",
]


@dataclass(frozen=True)
class DemoTask:
    """One task of the main job.

    The bundled tasks are in :data:`DEMO_TASKS`; one of one's own recordings is a
    ``DemoTask`` given to :func:`sctlearn.demo.run_demo` (see docs/demo.md).

    Attributes
    ----------
    name : str
        Name on the command line (``open-drawer``).
    folder : str or Path
        Folder of the recordings: relative to the demos root (:func:`demos_dir`) or absolute.
        Every ``*.mcap`` in it is one demonstration.
    object : str
        World object (``/tf`` frame) the demonstrations are expressed in (object-centric SCT).
    library_skill : str
        Hand-written skill of ``library/skills`` the learned one is compared with.
    world : str
        World of the simulated trials (library world name or file).
    kmp_segment : int, optional
        Segment (0-based) whose demonstrations also get a KMP generalized cylinder
        (Chapter 7): the free-space approach of pick-cup (§7.4).
    """

    name: str
    folder: str | Path
    object: str
    library_skill: str
    world: str = "kitchen"
    kmp_segment: int | None = None

    def recordings(self, root: Path | None = None) -> list[Path]:
        """The task's MCAP files, sorted.

        Raises
        ------
        InputFileError
            If the folder does not exist or holds no ``.mcap`` file.
        """
        folder = Path(self.folder)
        if not folder.is_absolute():
            folder = (root if root is not None else demos_dir()) / folder
        if not folder.is_dir():
            raise InputFileError(f"{folder}: demonstrations folder of task {self.name!r} missing")
        files = sorted(folder.glob("*.mcap"))
        if not files:
            raise InputFileError(f"{folder}: no .mcap recordings for task {self.name!r}")
        return files


#: The four bundled tasks (``demos/<folder>``), in report order.
DEMO_TASKS: dict[str, DemoTask] = {
    t.name: t
    for t in (
        DemoTask("open-drawer", "open_drawer", "drawer_handle$0", "open_drawer"),
        DemoTask("open-cabinet", "open_cabinet", "cabinet_door$0", "open_cabinet"),
        DemoTask("pick-cup", "pick_cup", "red_mug$0", "pick", kmp_segment=0),
        DemoTask("pour", "pour", "bottle$0", "pour"),
    )
}


def demos_dir() -> Path:
    """The bundled ``demos/`` folder.

    A source checkout (or editable install) uses the ``demos/`` beside the package; a wheel
    install ships it under ``<prefix>/share/sctlearn/demos``. The environment variable
    ``SCTLEARN_DEMOS`` overrides both.
    """
    from sctlearn._paths import data_dir

    return data_dir("demos", "SCTLEARN_DEMOS")


def parse_tasks(tasks: str | Sequence[str | DemoTask] | None) -> list[DemoTask]:
    """Resolve task names (``open-drawer`` or ``open_drawer``, or ``all``) to :class:`DemoTask`.

    Raises
    ------
    ArgumentError
        For an unknown name (the message lists the valid ones) or an empty selection.
    """
    if tasks is None or tasks == "all":
        return list(DEMO_TASKS.values())
    items = [tasks] if isinstance(tasks, (str, DemoTask)) else list(tasks)
    out: list[DemoTask] = []
    for item in items:
        if isinstance(item, DemoTask):
            picked = [item]
        elif item == "all":
            picked = list(DEMO_TASKS.values())
        else:
            key = str(item).strip().replace("_", "-")
            if key not in DEMO_TASKS:
                raise ArgumentError(f"unknown task {item!r} (valid: {', '.join(DEMO_TASKS)}, all)")
            picked = [DEMO_TASKS[key]]
        out.extend(t for t in picked if t.name not in {o.name for o in out})
    if not out:
        raise ArgumentError(f"no task selected (valid: {', '.join(DEMO_TASKS)}, all)")
    return out


# --------------------------------------------------------------------------- stages


def ingest(task: DemoTask, root: Path | None = None) -> tuple[list[Any], list[dict[str, Any]]]:
    """Load the task's recordings, each expressed in the task object's frame.

    Returns
    -------
    (demos, records)
        The :class:`~sctlearn.io.demonstration.Demonstration` list and, per demo, the record
        ``segments.json`` keeps to reload it (path, object, time base), as ``sctlearn segment``
        writes them.
    """
    from sctlearn.io.load import load_demonstrations

    demos, records = [], []
    for path in task.recordings(root):
        for d in load_demonstrations([path], time_base="header", object=task.object):
            demos.append(d.to_object_frame(task.object))
            records.append({"time_base": "header", "path": str(path), "object": task.object})
    return demos, records


def segment(demos: list[Any], records: list[dict[str, Any]]) -> Any:
    """Segment the demos at the segmentation package's defaults (§6.3.2, ``method="auto"``).

    Returns
    -------
    SegmentDocument
        Bound to ``demos`` (no reload needed for plots and fits).
    """
    from sctlearn.segment.pipeline import segment_demonstrations

    doc = segment_demonstrations(demos, method="auto", records=records)
    return doc.with_demos(demos)


def fit(
    doc: Any,
    jobs: int = 1,
    restarts: int | None = None,
    seed: int = 0,
    on_progress: Callable[[int, int], None] | None = None,
    kmp: bool = False,
) -> tuple[Any, list[Any]]:
    """Fit and rank every constraint model on every segment (§6.3.3, Table 6.1).

    Parameters
    ----------
    doc : SegmentDocument
    jobs : int
        Worker processes.
    restarts : int, optional
        CMA-ES restarts M (default: the fit package's, the thesis value 20).
    seed : int
    kmp : bool
        Also fit a KMP generalized cylinder per segment (``sctlearn fit --models …,KMP``,
        Chapter 7): a volume row named ``KMP`` whose model file is ``fits.seg<K>.kmp.npz``
        (:func:`sctlearn.fit.kmp_volume.write_fits` writes it beside ``fits.json``).

    Returns
    -------
    (FitReport, segments)
        The report (its ``document`` is ``fits.json``) and the fitted
        :class:`~sctlearn.fit.pipeline.SegmentInput` list.
    """
    from sctlearn.fit.pipeline import fit_segments, segments_from_document

    segs = segments_from_document(doc)
    kw: dict[str, Any] = {"jobs": jobs, "seed": seed, "on_progress": on_progress}
    if restarts is not None:
        kw["restarts"] = restarts
    if kmp:
        from sctlearn.fit.kmp_volume import KMP
        from sctlearn.fit.pipeline import DEFAULT_MODELS

        kw.update(models=[*DEFAULT_MODELS, KMP], kmp_stem="fits")
    return fit_segments(segs, **kw), segs


#: Displacements per segment scored by L_IM+AC, evenly spaced (the default of ``sctlearn rank``).
RANK_MAX_DISPLACEMENTS = 200


def rank(
    doc: Any,
    jobs: int = 1,
    seed: int = 0,
    library: str | Path | None = None,
    max_displacements: int | None = RANK_MAX_DISPLACEMENTS,
) -> dict[str, Any]:
    """Rank the segments against every state of the skill library (§6.3.4, Table 6.2).

    Parameters
    ----------
    doc : SegmentDocument
        Bound to its demonstrations, in the task object's frame.
    jobs : int
        Worker processes over (segment, state) pairs.
    seed : int
        Seed of the evolution strategy of L_IM+AC (Algorithm 3).
    library : path, optional
        Folder of skill files (default: the bundled ``library/skills``).
    max_displacements : int, optional
        Displacements per segment scored by L_IM+AC (None: all).

    Returns
    -------
    dict
        The ``sctlearn rank --json`` document: ``library``, ``states``, ``L_AC``, ``L_IM_AC``
        (segments × states, eq. 6.4 / 6.5), ``best``, ``unconstrained``, ``skipped``, ….
    """
    from sctlearn.sct import library_dir
    from sctlearn.transfer.rank import load_library, rank_segments, segments_from_document

    segs, frame = segments_from_document(doc)
    lib = Path(library) if library is not None else library_dir() / "skills"
    skills, skipped = load_library(lib)
    res = rank_segments(
        segs,
        frame,
        skills,
        source={"library": "library/skills" if library is None else str(lib)},
        skipped=skipped,
        jobs=jobs,
        seed=seed,
        max_displacements=max_displacements,
    )
    return res.to_json()


def kmp(doc: Any, report: Any, segment: int, mesh: Path, plot: Path) -> dict[str, Any]:
    """The KMP generalized cylinder the fit stage fitted on one segment (its ``KMP`` row,
    Algorithm 4 at the kmp package's defaults: N = 100 GMR inputs, 2 components,
    λ1 = λ2 = 0.25, α = 0.75, ℓ = 0.2): write its mesh and a plot of the demonstrations
    against the DTW phase with the KMP mean and the cylinder's width (eq. 7.1 / 7.2).

    Returns
    -------
    dict
        ``kmp show --json``'s summary, with ``meta.file`` (the model file beside ``fits.json``)
        and ``meta.inside_fraction``: per demonstration the fraction of its samples inside the
        cylinder (§7.3.1).

    Raises
    ------
    FitError
        When the fit has no KMP row for the segment (the reason the fit gave is named).
    """
    from sctlearn.errors import FitError
    from sctlearn.kmp.cylinder import GeneralizedCylinder
    from sctlearn.kmp.pipeline import inside_fractions
    from sctlearn.kmp.plot import plot_kmp
    from sctlearn.segment.align import align

    seg = next(s for s in report.document["segments"] if s["index"] == segment)
    row = next((r for r in seg["volumes"] if r["model"] == "KMP"), None)
    if row is None:
        why = "; ".join(s["reason"] for s in seg.get("skipped", []) if s["model"] == "KMP")
        raise FitError(f"segment {segment}: no KMP fit ({why or 'not fitted'})")
    model = report.kmp_models[row["params"]["file"]]
    gc = GeneralizedCylinder(model.kmp, std_threshold=model.std_threshold)
    demos = doc.segment_demos(segment)
    positions = [d.positions for d in demos]
    gc.export_mesh(str(mesh))
    plot_kmp(
        model.kmp,
        plot,
        phases=list(align(demos, features=("position",)).phase),
        values=positions,
        std_threshold=model.std_threshold,
    )
    summary = model.summary()
    summary["meta"] = {
        **summary["meta"],
        "file": row["params"]["file"],
        "inside_fraction": [round(float(v), 4) for v in inside_fractions(gc, positions)],
    }
    return summary


def build(doc: Any, fits: dict[str, Any], task: DemoTask, fits_dir: Path | None = None) -> Any:
    """Build the learned skill from the segments and their fits (``sctlearn build`` with the
    suggested models, §6.4.1): one state per segment, transitions from what opened the next
    segment, no state transferred — which library states to reuse is the designer's call,
    guided by the ranking (§6.3.4), so the demo shows the ranking and builds from the fits.
    The :attr:`DemoTask.kmp_segment` state is constrained by the segment's KMP generalized
    cylinder (``--select K=KMP``, §7.3.1) when the fit has one.

    Parameters
    ----------
    doc : SegmentDocument
    fits : dict
        The ``fits.json`` document of the same segments.
    task : DemoTask
        Names the skill (``<library skill>_learned``) and its simulator task (the library
        skill's), stored as the file's ``task:`` key.
    fits_dir : Path, optional
        Folder of ``fits.json`` (its ``*.kmp.npz`` files are copied beside the skill).

    Returns
    -------
    BuiltSkill
        ``text`` (the YAML with provenance comments), ``skill`` (validated), ``states``.
    """
    from sctlearn.sct import load_skill
    from sctlearn.sim.tasks import task_for
    from sctlearn.transfer.build import build_skill

    lib = load_skill(task.library_skill)
    select = None
    k = task.kmp_segment
    if k is not None:
        rows = next((s["volumes"] for s in fits["segments"] if s["index"] == k), [])
        if any(r["model"] == "KMP" for r in rows):
            select = f"{k + 1}=KMP"
    return build_skill(
        doc,
        fits,
        select=select,
        name=f"{lib.name}_learned",
        task=task_for(lib).name,
        source=f"sctlearn demo {task.name}",
        fits_dir=fits_dir,
    )


def validate(skill: str | Path) -> dict[str, Any]:
    """Validate a skill (``sctlearn validate``): ``{"skill", "errors", "warnings"}``."""
    from sctlearn.sct import check_skill

    sk, issues = check_skill(skill)
    return {
        "skill": sk.name if sk is not None else str(skill),
        "errors": [str(e) for e in issues.errors],
        "warnings": [str(w) for w in issues.warnings],
    }


@dataclass(frozen=True)
class TrialJob:
    """One batch of simulated trials: a skill with one user and control scheme.

    A batch is one unit of work of the demo's scheduler (one worker process runs its trials
    one after the other, as ``sctlearn run --trials N`` does).

    Attributes
    ----------
    task : str
        Demo task name.
    role : {"learned", "library"}
        Which skill: the one learned from the demos or the hand-written library skill.
    skill : str
        Skill file or library skill name.
    user : {"spacemouse", "emg", "direct"}
    trials : int
    seed : int
    world : str
    record : str, optional
        Write the trials as an MCAP trace here.
    max_time : float
        Time limit of a trial, s (``sctlearn run``'s 120 s).
    first : int
        Index of the batch's first trial in its series (a series split into parts runs
        trials ``first … first + trials − 1``, each seeded as in one run).
    """

    task: str
    role: str
    skill: str
    user: str
    trials: int
    seed: int = 0
    world: str = "kitchen"
    record: str | None = None
    max_time: float = 120.0
    first: int = 0

    @property
    def key(self) -> str:
        """``role/user`` (``library/emg``), or ``trace`` for the recorded trial."""
        return "trace" if self.record else f"{self.role}/{self.user}"


def trial_jobs(
    task: DemoTask,
    trials: int,
    seed: int,
    learned: str | None,
    trace: str | None,
) -> list[TrialJob]:
    """The trial batches of a task: spacemouse and EMG trials of the learned skill (when one
    was built) and of the library skill, direct control where the simulator has a baseline,
    and one recorded spacemouse trial (of the learned skill if any) for the MCAP trace."""
    from sctlearn.sct import load_skill
    from sctlearn.sim.tasks import task_for

    jobs = []
    for role, skill in (("learned", learned), ("library", task.library_skill)):
        if skill is None:
            continue
        for user in ("spacemouse", "emg"):
            jobs.append(TrialJob(task.name, role, str(skill), user, trials, seed, task.world))
    if task_for(load_skill(task.library_skill)).direct:
        jobs.append(
            TrialJob(task.name, "direct", task.library_skill, "direct", trials, seed, task.world)
        )
    if trace is not None:
        role, skill = ("learned", learned) if learned else ("library", task.library_skill)
        jobs.append(TrialJob(task.name, role, str(skill), "spacemouse", 1, seed, task.world, trace))
    return jobs


def run_trial_job(job: TrialJob) -> dict[str, Any]:
    """Run one :class:`TrialJob` (:func:`sctlearn.sim.runner.run_trials`); the run's
    ``to_dict()`` plus ``task``, ``role`` and ``key``."""
    from sctlearn.sim.runner import run_trials

    report = run_trials(
        job.skill,
        world=job.world,
        user=job.user,
        trials=job.trials,
        seed=job.seed,
        record=job.record,
        max_time=job.max_time,
        first=job.first,
    )
    doc = report.to_dict()
    doc.update(task=job.task, role=job.role, key=job.key)
    return doc
