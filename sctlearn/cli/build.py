"""``sctlearn build``: segments + fits (+ library states) → an SCT skill file (thesis §6.3.4)."""

from __future__ import annotations

from pathlib import Path

import typer

from sctlearn.cli import _options as opt
from sctlearn.cli._common import console, emit_json, handle_errors

__all__ = ["register", "build"]


_Fits = opt.option(
    Path, "--fits", help="fits.json of the same segments ('sctlearn fit').", show_default=False
)
_Select = opt.text(
    "--select",
    "Constraint per segment, e.g. '1=Cone,2=Line,3=none,4=KMP' (default: the suggested "
    "surface for segments in contact with the object, the suggested volume for the others).",
    metavar="LIST",
)
_Transfer = opt.text(
    "--transfer",
    "Copy states for segments: '1=open_drawer.approach' (library) or '1=my.yaml:approach' "
    "(a skill file).",
    metavar="LIST",
)
_Task = opt.text("--task", "Task of the skill ('sctlearn run' uses it), e.g. open_drawer.")
_ObjectClass = opt.text("--object-class", "Class of the segments' object (default: world).")


@handle_errors
def build(
    segments: opt.SegmentsFile,
    fits: _Fits,
    out: opt.out("Write the skill file here.", required=True),
    select: _Select = None,
    transfer: _Transfer = None,
    name: opt.option(str, "--name", help="Skill name.") = "learned",
    task: _Task = None,
    object_class: _ObjectClass = None,
    json_out: opt.json("Print the built skill as JSON on stdout.") = False,
) -> None:
    """Build a skill file from segments and fitted constraints (§6.3.4, §6.4).

    One state per segment: the chosen constraint in the object frame (with room for the
    perception error; anchored at the hand where a contact starts the segment), a
    translational input mapping scaled by the demonstrated speed, the gripper configuration,
    and a transition from what opened the next segment (distance, contact force with a
    margin, trigger). States given with --transfer are copied with their transitions. A KMP
    model (--select K=KMP) is copied beside the skill. The file has comments saying where
    each number came from, and validates.

    Example: sctlearn build segs.json --fits fits.json --name my_drawer --task open_drawer
    --out my_drawer.yaml
    """
    from sctlearn.fit.document import read_fits
    from sctlearn.segment.document import read_segments
    from sctlearn.transfer.build import build_skill

    doc = read_segments(segments)
    fdoc = read_fits(fits)  # every field and fitted model checked
    res = build_skill(
        doc,
        fdoc,
        select=select,
        transfer=transfer,
        name=name,
        task=task,
        object_class=object_class,
        source=f"{segments.name} + {fits.name}",
        fits_dir=fits.parent,
    )
    written = res.write(out)
    if json_out:
        emit_json(
            {
                "skill": res.data,
                "states": res.states,
                "out": str(out),
                "files": [str(w) for w in written],
                "warnings": res.warnings,
            }
        )
        return
    con = console()
    con.print(
        f"wrote {', '.join(map(str, written))}: skill {name!r}, states {', '.join(res.states)}"
    )
    for w in res.warnings:
        con.print(f"warning: {w}")


def register(app: typer.Typer) -> None:
    app.command("build")(build)
