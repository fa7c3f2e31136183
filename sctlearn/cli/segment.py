"""``sctlearn segment``: split demonstrations of one task into the phases that become SCT
states (thesis §6.3.2) and write ``segments.json``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Optional

import typer

from sctlearn.cli import _io_options as io_opt
from sctlearn.cli import _options as opt
from sctlearn.cli._common import console, emit_json, handle_errors, progress
from sctlearn.cli._common import table as _table
from sctlearn.errors import ArgumentError
from sctlearn.io.demonstration import Demonstration

__all__ = ["register", "segment"]


def _load(
    files: list[Path], kw: dict[str, Any], obj: str | None, bar: Any
) -> tuple[list[Demonstration], list[dict[str, Any]]]:
    """Load every demo with its reload record (file, item inside multi-demo tables)."""
    from sctlearn.io.load import expand_paths, load_demonstrations

    paths = expand_paths(files)
    task = bar.add_task("loading", total=len(paths))
    demos: list[Demonstration] = []
    records: list[dict[str, Any]] = []
    opts = {k: v for k, v in kw.items() if v is not None and v is not False}  # keep rate=0
    opts["time_base"] = kw["time_base"]
    for p in paths:
        loaded = load_demonstrations([p], **({**opts, "object": obj} if obj else opts))
        for j, d in enumerate(loaded):
            rec: dict[str, Any] = {k: v for k, v in opts.items() if k != "object"}
            rec["path"] = str(p)
            if len(loaded) > 1:
                rec["item"] = j
            if obj:
                d = d.to_object_frame(obj)
                rec["object"] = obj
            demos.append(d)
            records.append(rec)
        bar.advance(task)
    return demos, records


_Demos = opt.argument(
    list[Path],
    "Demonstrations of ONE task: MCAP files, rosbag2 directories, folders of them, or table "
    "files (5-10 demos recommended).",
)
_Method = opt.option(
    str,
    "--method",
    help="Boundary signals: 'curvature' (sharp turns of the path), 'orientation' (turns of the "
    "combined pose path: rotations start, stop, reverse or change axis), 'contact' "
    "(rising/falling edges of the force; needs a wrench), 'contact_change' (changes of force / "
    "motion direction while in contact), 'events' (gripper and trigger), or 'auto' (all that "
    "each demo has, plus hold phases: a rest every demo shares).",
)
_Object = opt.text(
    "--object",
    "Express every demo in this object's frame (a /tf frame) before segmenting (object-centric "
    "SCT); all demos must end up in one frame.",
    metavar="NAME",
)
_MinLength = opt.option(float, "--min-length", metavar="S", help="Minimum segment duration (s).")
_Window = opt.option(
    Optional[float],  # noqa: UP045 - typer needs Optional at runtime on 3.10
    "--window",
    metavar="W",
    help="Consensus window (s of the reference demo): a boundary is kept only if every demo has "
    "a matching candidate within W after DTW alignment. Default: 10 % of the reference demo's "
    "duration.",
)
_Plot = opt.path(
    "--plot",
    "Save a figure: 3-D paths coloured by segment, speed / curvature / force over the aligned "
    "phase with the boundaries (.png, .pdf, .svg).",
)
_MinTurn = opt.option(
    float,
    "--min-turn",
    metavar="DEG",
    help="Smallest turn of the path (degrees) counted as a curvature candidate.",
)


def _force_threshold(name: str, help: str) -> Any:
    """A contact-force threshold on |force| in N (default: from the data)."""
    return opt.option(Optional[float], name, metavar="N", help=help)  # noqa: UP045


_ForceOn = _force_threshold(
    "--force-on",
    "Contact threshold on |force| (N). Default: 30 % between the baseline and the contact level.",
)
_ForceOff = _force_threshold(
    "--force-off",
    "Release threshold on |force| (N), <= --force-on. Default: 20 % between baseline and contact "
    "level.",
)
_Explain = opt.option(
    bool,
    "--explain",
    help="List every candidate of every demo and whether the consensus kept or dropped it, and "
    "why (with --json: an 'explain' entry in the document).",
)


@handle_errors
@io_opt.inputs(
    "pose_topic",
    "wrench_topic",
    "trigger_topic",
    "gripper_topic",
    "frame",
    "time_base",
    "rate",
    "columns",
    "format",
    "allow_truncated",
)
def segment(
    demos: _Demos,
    method: _Method = "auto",
    obj: _Object = None,
    min_length: _MinLength = 0.5,
    window: _Window = None,
    out: opt.out("Write the segments document here (JSON).") = None,
    json_out: opt.json("Print the segments document as JSON on stdout.") = False,
    plot: _Plot = None,
    min_turn: _MinTurn = 20.0,
    force_on: _ForceOn = None,
    force_off: _ForceOff = None,
    explain: _Explain = False,
    inputs: io_opt.Inputs = None,
) -> None:
    """Split demonstrations of one task into phases (future SCT states).

    The demos are aligned with dynamic time warping onto the medoid demo.
    Candidate boundaries are found in each demo: sharp turns of the path
    and of the combined pose path (rotations; in arc length), contact-force
    edges, changes of force / motion direction in contact, gripper and
    trigger events. A boundary is kept only when every demo has one of the
    same kind within --window after alignment; segments last at least
    --min-length. --explain shows why each candidate was kept or dropped.

    Example: sctlearn segment demos/open_drawer/*.mcap --object 'drawer_handle$0'
    --out segments.json
    """
    from sctlearn.segment.document import write_segments
    from sctlearn.segment.pipeline import METHODS, segment_demonstrations

    if method not in METHODS:
        raise ArgumentError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    if plot is not None:
        from sctlearn.viz.segment import image_format

        image_format(plot)  # fail before the work, not after it
    contact_opts = {k: v for k, v in (("on", force_on), ("off", force_off)) if v is not None}
    with progress(enabled=not json_out and sys.stderr.isatty()) as bar:
        loaded, records = _load(demos, inputs or io_opt.load_kwargs(), obj, bar)
        tasks: dict[str, Any] = {}

        def on_progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total)
            bar.update(tasks[stage], completed=done)

        doc = segment_demonstrations(
            loaded,
            method=method,
            min_length=min_length,
            window=window,
            records=records,
            curvature_options={"min_turn_deg": min_turn},
            contact_options=contact_opts,
            explain=explain,
            progress=on_progress,
        )
    if out is not None:
        doc = doc.relocated(Path(out).parent)  # demo paths relative to the document
        write_segments(doc, out)
    if plot is not None:
        from sctlearn.viz.segment import plot_segments

        plot_segments(doc, plot)
    if json_out:
        emit_json(doc.to_dict())
        return
    con = console()
    ref = doc.alignment.get("reference", 0)
    con.print(
        f"[bold]{_plural(doc.n_demos, 'demo')} → {_plural(doc.n_segments, 'segment')}"
        f"[/bold] (method {doc.method}, reference demo {ref}, "
        f"window {doc.params['window_s']:.3g} s)"
    )
    table = _table(
        {
            "segment": "right",
            "opened by": "left",
            "from demo": "right",
            "duration (s) min–max": "right",
        }
    )
    for k, seg in enumerate(doc.segments):
        dur = [t1 - t0 for t0, t1 in seg.times]
        src = "" if k == 0 else str(doc.boundaries[k - 1].demo)
        table.add_row(str(k), seg.event, src, f"{min(dur):.2f}–{max(dur):.2f}")
    con.print(table)
    if explain and doc.explanation is not None:
        _print_explanation(con, doc.explanation)
    if out is not None:
        con.print(f"wrote {out}")
    if plot is not None:
        con.print(f"wrote {plot}")


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _print_explanation(con: Any, explanation: dict[str, Any]) -> None:
    """Per demo, every candidate: time, signal, strength, kept / dropped and why."""
    for rec in explanation["demos"]:
        off = f"; contact signals off: {rec['signals_off']}" if rec["signals_off"] else ""
        con.print(
            f"\n[bold]demo {rec['demo']}[/bold] {rec['path'] or ''} "
            f"(signals: {', '.join(rec['signals']) or 'none'}{off})"
        )
        columns = {"time (s)": "right", "signal": "left", "strength": "right"}
        table = _table({**columns, "status": "left", "why": "left"})
        for c in rec["candidates"]:
            table.add_row(
                f"{c['time']:.2f}",
                c["signal"],
                f"{c['strength']:.3g}",
                c["status"],
                c["reason"],
            )
        if not rec["candidates"]:
            con.print("  no candidates")
        else:
            con.print(table)


def register(app: typer.Typer) -> None:
    """Add ``segment`` to the CLI."""
    app.command("segment")(segment)
