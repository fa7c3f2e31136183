"""``sctlearn rank``: compare demonstrated segments with the states of a skill or a library
(L_AC eq. 6.4, L_IM+AC eq. 6.5; thesis §6.3.5, Table 6.2)."""

from __future__ import annotations

from typing import Any

import typer
from rich.table import Table

from sctlearn.cli import _options as opt
from sctlearn.cli._common import console, emit_json, handle_errors
from sctlearn.errors import ArgumentError

__all__ = ["register", "rank"]

PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def _print(res: Any, doc: dict[str, Any]) -> None:
    con = console()
    src = doc.get("skill") or doc.get("library")
    t = Table(
        title=f"L_AC / L_IM+AC of each segment against {src} (m + 0.2 m/rad · rad)",
        title_justify="left",
        show_edge=False,
    )
    t.add_column("state")
    for s in res.segments:
        t.add_column(f"segment {s}", justify="right")
    best = res.winners()
    for j, st in enumerate(res.states):
        cells = []
        for i, seg in enumerate(res.segments):
            if not res.constrained[j]:
                cells.append(f"0* / {res.l_im_ac[i, j]:.3f}")
                continue
            c = f"{res.l_ac[i, j]:.3f} / {res.l_im_ac[i, j]:.3f}"
            cells.append(f"[bold]{c}[/bold]" if (seg, st) in best else c)
        t.add_row(st, *cells)
    con.print(t)
    for note in doc["notes"]:
        con.print(f"* {note}")
    con.print(
        "[bold]best matching states[/bold] (lowest L_IM+AC relative to free motion; weak: "
        "restrict less than a quarter of it, not ranked)"
    )
    best = res.best()
    for seg, weak in zip(res.segments, doc["weak"], strict=True):
        rows = [b for b in best if b["segment"] == seg]
        txt = ", ".join(
            f"{b['state']} {b['relative']:.2f} ({b['L_AC']:.3f} / {b['L_IM_AC']:.3f})" for b in rows
        )
        more = f"; weak: {', '.join(weak['states'])}" if weak["states"] else ""
        con.print(f"  segment {seg}: {txt or 'none'}{more}")
    for s in doc["skipped"]:
        con.print(f"skipped {s['skill']}: {s['reason']}")


_Skill = opt.text("--skill", "A skill file or bundled skill name to rank against.")
_Library = opt.path("--library", "Rank against every skill file of DIR.", metavar="DIR")
_Backend = opt.option(str, "--backend", help="'loky' (local processes) or 'dask' (a cluster).")
_Scheduler = opt.text("--scheduler", "Dask scheduler, tcp://host:8786.", metavar="ADDRESS")
_MaxDisplacements = opt.option(
    int,
    "--max-displacements",
    help="L_IM+AC scores at most this many displacements per segment, evenly spaced (0 = all).",
)
_ObjectClass = opt.text(
    "--object-class", "Object-database class of the segments' object (default: from the world)."
)
_World = opt.path("--world", "World file the demos were recorded in (default kitchen).")


@handle_errors
def rank(
    segments: opt.SegmentsFile,
    skill: _Skill = None,
    library: _Library = None,
    top: opt.option(int, "--top", "-k", help="Best states listed per segment.") = 3,
    jobs: opt.jobs("Local worker processes.") = 1,
    backend: _Backend = "loky",
    scheduler: _Scheduler = None,
    seed: opt.seed("Seed of the evolution strategy.") = 0,
    max_displacements: _MaxDisplacements = 200,
    object_class: _ObjectClass = None,
    world: _World = None,
    out: opt.out("Also write the --json document here.") = None,
    plot: opt.path("--plot", "Save the two matrices as a heatmap.", "PNG") = None,
    json_out: opt.json() = False,
) -> None:
    """Rank segments against known states (Table 6.2): which states could be reused?

    For every segment and every state, L_AC (eq. 6.4) is the mean pose distance between the
    demonstrated poses and their projection by the state's active constraints; L_IM+AC
    (eq. 6.5) the mean distance between each demonstrated displacement and the closest one
    the state's input mapping and constraints allow (evolution strategy of Algorithm 3).
    States without active constraints have L_AC = 0 by definition and are not ranked.

    Example: sctlearn rank cabinet_segs.json --library library/skills --top 3 --plot rank.png
    """
    from dataclasses import replace

    from sctlearn.io.atomic import write_json
    from sctlearn.sct import load_skill
    from sctlearn.segment.document import read_segments
    from sctlearn.transfer.probe import load_world
    from sctlearn.transfer.rank import (
        BACKENDS,
        load_library,
        plot_heatmap,
        rank_segments,
        segments_from_document,
    )

    if (skill is None) == (library is None):
        raise ArgumentError("give exactly one of --skill SKILL or --library DIR")
    if backend not in BACKENDS:
        raise ArgumentError(f"--backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    if backend == "dask" and not scheduler:
        raise ArgumentError("--backend dask needs --scheduler ADDRESS (tcp://host:8786)")
    if max_displacements < 0:
        raise ArgumentError(f"--max-displacements must be >= 0, got {max_displacements}")
    if plot is not None and plot.suffix.lower() not in PLOT_SUFFIXES:
        raise ArgumentError(
            f"--plot {plot}: unknown image type {plot.suffix or '(none)'!r} "
            f"(use {', '.join(PLOT_SUFFIXES)})"
        )
    doc = read_segments(segments)
    segs, frame = segments_from_document(doc)
    if object_class is not None:
        frame = replace(frame, object_class=object_class)
    w = load_world(world)
    if skill is not None:
        skills, skipped, source = [load_skill(skill, w.odb)], [], {"skill": skill}
    else:
        skills, skipped = load_library(library)
        source = {"library": str(library)}
    res = rank_segments(
        segs,
        frame,
        skills,
        source=source,
        skipped=skipped,
        top=top,
        jobs=jobs,
        backend=backend,
        scheduler=scheduler,
        seed=seed,
        max_displacements=max_displacements or None,
        world=w,
    )
    out_doc = res.to_json()
    if out is not None:
        write_json(out, out_doc)
    if plot is not None:
        plot_heatmap(res, plot)
    if json_out:
        emit_json(out_doc)
        return
    _print(res, out_doc)


def register(app: typer.Typer) -> None:
    """Add ``rank`` to the CLI."""
    app.command("rank")(rank)
