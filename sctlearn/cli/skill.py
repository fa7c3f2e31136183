"""``sctlearn validate``, ``sctlearn show`` and ``sctlearn schema``: skill files (thesis Ch. 4)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

from sctlearn._wording import plural
from sctlearn.cli import _options as opt
from sctlearn.cli._common import emit_json, handle_errors
from sctlearn.errors import ArgumentError, InputFileError

__all__ = ["register"]


def _odb(objects: Path | None):
    from sctlearn.sct import ObjectDatabase

    return ObjectDatabase.load(objects)


_Skills = opt.argument(
    list[str],
    "Skill files or bundled skill names (e.g. open_drawer, ./my_skill.yaml).",
    show_default=True,
)
_Format = opt.option(
    str,
    "--format",
    "-f",
    help="text (states with mappings, constraints, predicates), mermaid (stateDiagram-v2), dot "
    "(Graphviz) or yaml (the flattened skill file).",
)
_Output = opt.option(
    Path | None,
    "--output",
    "-o",
    help="Write the schema to this file (atomically) instead of stdout.",
)


@handle_errors
def validate(
    skills: _Skills,
    objects: opt.path(
        "--objects", "Object database directory (default: the bundled library/objects)."
    ) = None,
    json_out: opt.json("Print a JSON report on stdout.") = False,
) -> None:
    """Check skill files and report every error; exit code 1 when any skill is invalid.

    Checked: schema, expressions, state references, frames and entities against the object
    database, constraint models and their kwargs, import cycles and name clashes after
    flattening, reachability and a path to 'exit'; warns about transition pairs A->B, B->A
    that can hold at once.

    Example: sctlearn validate open_drawer ./my_skill.yaml

    JSON: one report per skill, {"skill", "valid", "errors": [{"path", "message"}],
    "warnings": [...], "states": [...]} (a single report object when one skill is given).
    """
    from sctlearn.sct import check_skill

    odb = _odb(objects)
    reports = []
    for ref in skills:
        sk, issues = check_skill(ref, odb)
        reports.append(
            {
                "skill": ref,
                "valid": not issues.errors,
                "errors": [i.to_dict() for i in issues.errors],
                "warnings": [i.to_dict() for i in issues.warnings],
                "states": list(sk.states) if sk is not None else [],
            }
        )
    if json_out:
        emit_json(reports[0] if len(reports) == 1 else reports)
    else:
        for r in reports:
            name = r["skill"]
            if r["valid"]:
                print(f"{name}: valid ({plural(len(r['states']), 'state')})")
            for e in r["errors"]:
                print(
                    f"{name}: error: {e['path']}: {e['message']}"
                    if e["path"]
                    else f"{name}: error: {e['message']}"
                )
            for w in r["warnings"]:
                print(f"{name}: warning: {w['path']}: {w['message']}", file=sys.stderr)
    if not all(r["valid"] for r in reports):
        raise typer.Exit(code=1)


@handle_errors
def show(
    skill: opt.argument(str, "Skill file or bundled skill name.", show_default=True),
    fmt: _Format = "text",
    objects: opt.path("--objects", "Object database directory.") = None,
    json_out: opt.json("Print {skill, start, format, text} as JSON.") = False,
) -> None:
    """Draw the flattened state machine of a skill (imports expanded as in thesis §4.4.3).

    Example: sctlearn show open_drawer --format mermaid
    """
    from sctlearn.sct import load_skill
    from sctlearn.sct.render import FORMATS, render

    if fmt not in FORMATS:
        raise ArgumentError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    sk = load_skill(skill, _odb(objects))
    text = render(sk, fmt)
    if json_out:
        emit_json(
            {
                "skill": sk.name,
                "start": sk.start,
                "states": list(sk.states),
                "format": fmt,
                "text": text,
            }
        )
    else:
        sys.stdout.write(text)


@handle_errors
def schema(
    output: _Output = None,
) -> None:
    """Print the JSON Schema (draft 2020-12) of skill files, for editor validation.

    Point an editor at it, e.g. with a yaml-language-server line
    `# yaml-language-server: $schema=skill.schema.json` at the top of a skill file.

    Example: sctlearn schema --output skill.schema.json
    """
    from sctlearn.io.atomic import write_json
    from sctlearn.sct import skill_schema

    sch = skill_schema()
    if output is None:
        sys.stdout.write(json.dumps(sch, indent=2) + "\n")
        return
    if output.is_dir():
        raise InputFileError(f"{output}: is a directory")
    write_json(output, sch)
    print(f"wrote {output}", file=sys.stderr)


def register(app: typer.Typer) -> None:
    """Add ``validate``, ``show`` and ``schema`` to the CLI."""
    app.command("validate")(validate)
    app.command("show")(show)
    app.command("schema")(schema)
