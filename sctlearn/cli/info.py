"""``sctlearn info``: what a recording holds and which topics sctlearn would use."""

from __future__ import annotations

import warnings
from pathlib import Path

import typer

from sctlearn._wording import plural
from sctlearn.cli import _io_options as io_opt
from sctlearn.cli import _options as opt
from sctlearn.cli._common import console, emit_json, handle_errors
from sctlearn.cli._common import table as _table
from sctlearn.errors import DataWarning
from sctlearn.io.inspect import inspect_recording
from sctlearn.io.load import expand_paths

__all__ = ["register", "info"]

_ROLES = (
    ("pose_topic", "pose"),
    ("wrench_topic", "wrench"),
    ("trigger_topic", "trigger"),
    ("gripper_topic", "gripper"),
)


_Files = opt.argument(
    list[Path],
    "MCAP files, rosbag2 directories, table files (CSV, text, NPZ, MAT), or folders of these.",
)


@handle_errors
def info(
    files: _Files,
    json_out: opt.json("Print JSON instead of tables.") = False,
    pose_topic: io_opt.PoseTopic = None,
    allow_truncated: io_opt.AllowTruncated = False,
    format: io_opt.Format = None,  # noqa: A002
    columns: io_opt.Columns = None,
    rate: io_opt.Rate = None,
    bag: io_opt.Bag = False,
    key: io_opt.Key = None,
) -> None:
    """Show duration, topics (schema, encoding, count) and detected topics of each recording.

    A role (pose, wrench, trigger, gripper) is filled by schema when exactly one topic fits.

    Several candidates are listed in a warning; other commands choose with --pose-topic.

    The /tf frames are listed (parent → child, samples); without a pose topic, info says
    which --frame gives end-effector poses.

    Example: sctlearn info demos/samples/drawer_demo.mcap
    """
    reports = [
        inspect_recording(
            f,
            pose_topic=pose_topic,
            allow_truncated=allow_truncated,
            format=format,
            columns=columns,
            rate=rate,
            bag=bag,
            key=key,
        )
        for f in expand_paths(files, bag=bag)
    ]
    for r in reports:
        for note in r["warnings"]:
            warnings.warn(note, DataWarning, stacklevel=1)
    if json_out:
        emit_json({"files": reports})
        return
    con = console()
    for r in reports:
        roles = {r[k]: name for k, name in _ROLES if r[k]}
        for t in r["tf_topics"]:
            roles.setdefault(t, "tf")
        if "n_demos" in r:  # a table file
            con.print(
                f"[bold]{r['path']}[/bold] — {r['duration_s']:.3f} s, table with "
                f"{plural(r['n_demos'], 'demonstration')}"
            )
            for note in r.get("notes", []):
                con.print(f"  {note}")
            con.print(
                f"  samples: {r['n_poses']}  orientation: {r['has_orientation']}  "
                f"wrench: {r['has_wrench']}"
            )
            continue
        extra = ", truncated" if r["truncated"] else ""
        split = f", rosbag2 of {r['n_files']} split files" if r["n_files"] > 1 else ""
        con.print(
            f"[bold]{r['path']}[/bold] — {r['duration_s']:.3f} s, "
            f"{plural(len(r['topics']), 'topic')}{split}{extra}"
        )
        if r["topics"]:
            columns = {"topic": "left", "schema": "left", "encoding": "left", "count": "right"}
            table = _table({**columns, "role": "left"})
            for tp in r["topics"]:
                count = "?" if tp["count"] is None else str(tp["count"])
                table.add_row(
                    tp["name"], tp["schema"], tp["encoding"], count, roles.get(tp["name"], "")
                )
            con.print(table)
        if r["tf_frames"]:
            con.print("  tf frames (parent → child, samples):")
            for e in r["tf_frames"]:
                count = "static" if e["static"] else str(e["count"])
                con.print(f"    {e['parent']} → {e['child']}  {count}", highlight=False)
        detected = "  ".join(f"{name}: {r[k] or '—'}" for k, name in _ROLES)
        n = "—" if r["n_poses"] is None else r["n_poses"]
        con.print(f"  {detected}  poses: {n}")
        hint = _frame_hint(r)
        if hint:
            con.print(f"  {hint}", highlight=False)


def _frame_hint(r: dict) -> str:
    """For a recording without a pose topic: which --frame gives end-effector poses."""
    if r["pose_topic"] is not None or not r["tf_frames"]:
        return ""
    if r["suggested_frame"]:
        f = r["suggested_frame"]
        return f"no pose topic; the end-effector is likely tf frame {f!r}: pass --frame {f}"
    leaves = sorted({e["child"] for e in r["tf_frames"]} - {e["parent"] for e in r["tf_frames"]})
    return "no pose topic; pass --frame with the end-effector's tf frame (leaves: " + (
        ", ".join(leaves) + ")"
    )


def register(app: typer.Typer) -> None:
    """Add ``info`` to the CLI."""
    app.command("info")(info)
