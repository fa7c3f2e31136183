"""``sctlearn build``: segments + fits (+ library states) → an SCT skill file (thesis §6.3.4)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from sctlearn.cli._common import console, emit_json, handle_errors

__all__ = ["register", "build"]


@handle_errors
def build(
    segments: Annotated[
        Path, typer.Argument(help="segments.json from 'sctlearn segment'.", show_default=False)
    ],
    fits: Annotated[
        Path,
        typer.Option(
            "--fits", help="fits.json of the same segments ('sctlearn fit').", show_default=False
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Write the skill file here.", show_default=False)
    ],
    select: Annotated[
        Optional[str],  # noqa: UP045 - typer needs Optional at runtime on 3.10
        typer.Option(
            "--select",
            metavar="LIST",
            help="Constraint per segment, e.g. '1=Cone,2=Line,3=none,4=Prismatic' (default: "
            "the suggested volume for segment 1, the suggested surface for the others).",
        ),
    ] = None,
    transfer: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(
            "--transfer",
            metavar="LIST",
            help="Copy states for segments: '1=open_drawer.approach' (library) or "
            "'1=my.yaml:approach' (a skill file).",
        ),
    ] = None,
    name: Annotated[str, typer.Option("--name", help="Skill name.")] = "learned",
    task: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(
            "--task", help="Task of the skill ('sctlearn run' uses it), e.g. open_drawer."
        ),
    ] = None,
    object_class: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--object-class", help="Class of the segments' object (default: world)."),
    ] = None,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print the built skill as JSON on stdout.")
    ] = False,
) -> None:
    """Build a skill file from segments and fitted constraints (§6.3.4, §6.4).

    One state per segment: the chosen constraint in the object frame, a translational input
    mapping scaled by the demonstrated speed, the gripper configuration, and a transition from
    what opened the next segment (distance, contact force with a margin, trigger). States
    given with --transfer are copied from the library. The file has comments saying where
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
    )
    res.write(out)
    if json_out:
        emit_json(
            {"skill": res.data, "states": res.states, "out": str(out), "warnings": res.warnings}
        )
        return
    con = console()
    con.print(f"wrote {out}: skill {name!r}, states {', '.join(res.states)}")
    for w in res.warnings:
        con.print(f"warning: {w}")


def register(app: typer.Typer) -> None:
    app.command("build")(build)
