"""``sctlearn run`` and ``sctlearn record``: the simulated EDAN (thesis §3.4, Fig. 3.2)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import typer
from rich.table import Table

from sctlearn.cli import _options as opt
from sctlearn.cli._common import console, emit_json, handle_errors, progress
from sctlearn.errors import ArgumentError, SctlearnError

__all__ = ["register", "run", "record"]

#: Library parameter → the CLI option that sets it (library errors name the parameter; the CLI
#: names its option instead).
_FLAGS = {
    "trials": "--trials",
    "user": "--user",
    "control": "--control",
    "bindings": "--bind",
    "task": "--task",
    "rate": "--rate",
    "n_demos": "--demos",
    "controller_hz": "--controller-hz",
    "physics": "--physics",
    "adaptation": "--adapt",
}


@contextmanager
def _as_options() -> Iterator[None]:
    """Re-raise a library error ``PARAM: …`` as ``--OPTION: …`` (same type)."""
    try:
        yield
    except SctlearnError as exc:
        head, sep, rest = str(exc).partition(": ")
        if sep and head in _FLAGS:
            raise type(exc)(f"{_FLAGS[head]}{' ' if head == 'bindings' else ': '}{rest}") from None
        raise


def _parse_bindings(bind: list[str] | None) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in bind or []:
        if "=" not in item:
            raise ArgumentError(
                f"--bind {item!r}: expected ENTITY=OBJECT_ID, e.g. target=red_mug$0"
            )
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


_World = opt.option(str, "--world", "-w", help="World file or library world name.")
_User = opt.option(
    str,
    "--user",
    "-u",
    help="Simulated user: spacemouse (precise), emg (a trained EMG user: proportional, "
    "noisy, thresholded), emg_novice (an EMG user without practice) or direct "
    "(spacemouse in direct control, no skill: the baseline).",
)
_Control = opt.option(
    str | None,
    "--control",
    help="Override the scheme: shared or direct (e.g. --user emg --control direct).",
)
_Bind = opt.option(
    list[str] | None,
    "--bind",
    help="ENTITY=OBJECT_ID, repeatable (default: first free instance).",
)
_Physics = opt.option(
    str,
    "--physics",
    help="Backend: kinematic (quasi-static, fast) or mujoco (rigid-body dynamics, 1 kHz "
    "impedance control).",
)
_Record = opt.option(
    Path | None,
    "--record",
    help="Write the trials as a ROS 2 MCAP (poses, wrench, state, joints, scene).",
)
_Adapt = opt.option(
    list[str] | None,
    "--adapt",
    help="S:DX,DY,DZ, repeatable: the simulated person first adapts the start state's kmp "
    "constraint in adaptation mode, moving the directrix at phase S by (DX, DY, DZ) m "
    "(docs/kmp.md).",
)
_AdaptFrame = opt.option(
    str, "--adapt-frame", help="Frame of the --adapt displacements: world or model."
)
_AdaptEvery = opt.option(
    bool,
    "--adapt-every",
    help="Adapt in every trial (default: the first trial only; later trials use its file).",
)


def _parse_adapt(items: list[str] | None, frame: str, every: bool) -> object | None:
    """``--adapt S:DX,DY,DZ`` items → a :class:`~sctlearn.sim.trials.ScriptedAdaptation`."""
    from sctlearn.sim.trials import AdaptMove, ScriptedAdaptation

    if not items:
        return None
    moves = []
    for item in items:
        at, sep, delta = item.partition(":")
        try:
            if not sep:
                raise ValueError
            d = tuple(float(x) for x in delta.split(","))
            s_at = float(at)
        except ValueError:
            raise ArgumentError(
                f"--adapt {item!r}: expected S:DX,DY,DZ, e.g. 0.3:0,0,0.05"
            ) from None
        if len(d) != 3:
            raise ArgumentError(f"--adapt {item!r}: expected three displacements DX,DY,DZ (m)")
        try:
            moves.append(AdaptMove(s_at, d, frame))  # type: ignore[arg-type]
        except ArgumentError as exc:
            raise ArgumentError(f"--adapt {item!r}: {str(exc).partition(': ')[2]}") from None
    return ScriptedAdaptation(tuple(moves), every_trial=every)


_MaxTime = opt.option(float, "--max-time", help="Time limit per trial, simulated seconds.")
_ControllerHz = opt.option(
    float, "--controller-hz", help="Whole-body controller rate, Hz (30-1000)."
)


@handle_errors
def run(
    skill: opt.argument(
        str, "Skill file or library skill name (open_drawer, pour, …).", show_default=True
    ),
    world: _World = "kitchen",
    user: _User = "spacemouse",
    trials: opt.option(int, "--trials", "-n", help="Number of trials.") = 1,
    seed: opt.seed("Seed; trial k draws from the pair (seed, k), so results repeat exactly.") = 0,
    control: _Control = None,
    bind: _Bind = None,
    max_time: _MaxTime = 120.0,
    controller_hz: _ControllerHz = 30.0,
    physics: _Physics = "kinematic",
    record_path: _Record = None,
    adapt: _Adapt = None,
    adapt_frame: _AdaptFrame = "world",
    adapt_every: _AdaptEvery = False,
    json_out: opt.json("Print JSON.") = False,
) -> None:
    """Run a skill on the simulated EDAN with a simulated user, and report each trial.

    Each trial resets the world, lets the user (a task intention through an interface model)
    command the skill at 30 Hz, and runs the 1 kHz frame interpolator, the whole-body
    impedance controller and the world physics. A trial succeeds per the task's definition
    (drawer ≥ 0.25 m, door ≥ 60°, pour ≥ 90 % without spilling, …; see docs/sim.md).

    Example: sctlearn run pour --user emg --trials 5 --seed 1 --record /tmp/pour.mcap
    """
    from sctlearn.sim.runner import run_trials

    if trials < 1:
        raise ArgumentError(f"--trials: need at least 1 trial, got {trials}")
    adaptation = _parse_adapt(adapt, adapt_frame, adapt_every)
    with _as_options(), progress(enabled=not json_out and trials > 1) as bar:
        task = bar.add_task(f"{skill} ({user})", total=trials)
        report = run_trials(
            skill,
            world=world,
            user=user,
            trials=trials,
            seed=seed,
            control=control,
            bindings=_parse_bindings(bind),
            max_time=max_time,
            record=record_path,
            controller_hz=controller_hz,
            progress=lambda k: bar.update(task, completed=k),
            physics=physics,
            adaptation=adaptation,  # type: ignore[arg-type]
        )
    doc = report.to_dict()
    if record_path is not None:
        doc["record"] = str(record_path)
    if json_out:
        emit_json(doc)
        return
    con = console()
    table = Table(show_edge=False, pad_edge=False)
    for col in ("trial", "success", "time s", "spill ml", "max F N", "stops", "switches", "states"):
        table.add_column(col)
    for t in report.trials:
        table.add_row(
            str(t.trial),
            "yes" if t.success else "no",
            f"{t.time_s:.1f}",
            f"{t.spill_ml:.0f}",
            f"{t.max_force_n:.1f}",
            str(t.safety_stops),
            str(t.mode_switches),
            " → ".join(t.states_visited[:8]) + (" …" if len(t.states_visited) > 8 else ""),
        )
    con.print(table)
    med = report.median_time_s
    con.print(
        f"{report.skill} in {report.world}, {report.user} ({report.control}): success "
        f"{100 * report.success_rate:.0f} %, median time "
        f"{'—' if med is None else f'{med:.1f} s'}"
    )
    for t in report.trials:
        a = t.outcome.get("adaptation")
        if a:
            what = f"wrote {Path(a['model']).name}" if a["written"] else "model unchanged"
            con.print(
                f"trial {t.trial}: adapted {a['state']!r} ({a['updates']} updates, "
                f"{a['time_s']:.1f} s, entered by {a['entered_by']}); {what}"
            )
    if record_path is not None:
        con.print(f"recorded {record_path}")


_Task = opt.option(
    str, "--task", "-t", help="open_drawer, open_cabinet, pick_cup or pour.", show_default=False
)


@handle_errors
def record(
    task: _Task,
    out: opt.out("Output directory.", required=True),
    demos: opt.option(int, "--demos", "-n", help="Number of demonstrations.") = 6,
    seed: opt.seed("Seed; demo k uses seed + k.") = 0,
    world: opt.option(str, "--world", "-w", help="World file or name.") = "kitchen",
    rate: opt.option(float, "--rate", help="Recording rate, Hz (≤ 100).") = 50.0,
    json_out: opt.json("Print JSON.") = False,
) -> None:
    """Record scripted kinesthetic demonstrations with ground truth.

    A human-like demonstrator (minimum-jerk through jittered via-points, ±30 % speed, pauses,
    1 mm / 0.5° sensor noise, real contact wrench, gripper events) performs the task in the
    world; each demonstration becomes OUT/<task>_NN.mcap (ROS 2; the target object's pose on
    /tf) and OUT/truth.json holds the true phase boundaries and constraint parameters.

    Example: sctlearn record --task open_drawer --demos 6 --seed 0 --out demos/open_drawer
    """
    from sctlearn.sim.demonstrator import record_demonstrations

    with _as_options(), progress(enabled=not json_out and demos > 1) as bar:
        t = bar.add_task(f"record {task}", total=max(demos, 1))
        doc = record_demonstrations(
            task,
            demos,
            seed,
            out,
            world=world,
            rate=rate,
            progress=lambda k: bar.update(t, completed=k),
        )
    summary = {
        "task": task,
        "out": str(out),
        "truth": str(Path(out) / "truth.json"),
        "demos": [
            {
                "file": str(Path(out) / d["file"]),
                "duration_s": d["duration_s"],
                "n": d["n"],
                "phases": [p["name"] for p in d["phases"]],
            }
            for d in doc["demos"]
        ],
    }
    if json_out:
        emit_json(summary)
        return
    con = console()
    for d in summary["demos"]:
        con.print(
            f"{d['file']}: {d['duration_s']:.1f} s, {d['n']} samples, "
            f"phases {' → '.join(d['phases'])}"
        )
    con.print(f"ground truth: {summary['truth']}")


def _help(func: object) -> str:
    """The command's docstring with each paragraph on one line (typer re-wraps it)."""
    import inspect

    doc = inspect.getdoc(func) or ""
    return "\n\n".join(" ".join(par.split()) for par in doc.split("\n\n"))


def register(app: typer.Typer) -> None:
    """Add ``run`` and ``record`` to the CLI."""
    app.command("run", help=_help(run))(run)
    app.command("record", help=_help(record))(record)
