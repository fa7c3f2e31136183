"""Reusable typer options for commands that read demonstrations (``info``, ``segment``,
``fit``, …), so every command spells and documents them the same way.

Use them as annotated parameter types and turn the values into keyword arguments of
:func:`sctlearn.io.load_demonstrations` with :func:`load_kwargs`::

    from sctlearn.cli import _io_options as io_opt

    def segment(files: list[Path], pose_topic: io_opt.PoseTopic = None,
                frame: io_opt.Frame = None, ...):
        demos = load_demonstrations(files, **io_opt.load_kwargs(pose_topic=pose_topic,
                                                                frame=frame, ...))
"""

from __future__ import annotations

from typing import Annotated, Any, Optional

import typer

__all__ = [
    "PoseTopic",
    "WrenchTopic",
    "TriggerTopic",
    "GripperTopic",
    "Frame",
    "Objects",
    "TimeBase",
    "Rate",
    "Columns",
    "Format",
    "AllowTruncated",
    "Bag",
    "Key",
    "load_kwargs",
]

_PANEL = "Input selection"

PoseTopic = Annotated[
    Optional[str],  # noqa: UP045 - typer needs Optional at runtime on 3.10
    typer.Option(
        "--pose-topic",
        help="End-effector pose topic (PoseStamped or foxglove.PoseInFrame). Default: the "
        "only such topic; with several, the error lists them.",
        rich_help_panel=_PANEL,
    ),
]
WrenchTopic = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--wrench-topic",
        help="WrenchStamped topic (default: auto; '' = none).",
        rich_help_panel=_PANEL,
    ),
]
TriggerTopic = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--trigger-topic",
        help="std_msgs/Bool trigger topic (default: auto).",
        rich_help_panel=_PANEL,
    ),
]
GripperTopic = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--gripper-topic",
        help="JointState gripper topic (default: a topic named like 'gripper').",
        rich_help_panel=_PANEL,
    ),
]
Frame = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--frame",
        help="Take the end-effector pose from /tf instead of a pose topic: 'tool0' (in the "
        "root of its tf tree) or 'base:tool0' (in base).",
        rich_help_panel=_PANEL,
    ),
]
Objects = Annotated[
    Optional[list[str]],  # noqa: UP045
    typer.Option(
        "--object",
        help="A /tf frame to attach as an object pose (repeatable). "
        "Default: the frames directly under the pose frame.",
        rich_help_panel=_PANEL,
    ),
]
TimeBase = Annotated[
    str,
    typer.Option(
        "--time-base",
        help="'header' (message header stamps) or 'log' (MCAP log time).",
        rich_help_panel=_PANEL,
    ),
]
Rate = Annotated[
    Optional[float],  # noqa: UP045
    typer.Option(
        "--rate",
        metavar="HZ",
        help="Resample to HZ; for tables without a timestamp column, their sample rate.",
        rich_help_panel=_PANEL,
    ),
]
Columns = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--columns",
        help="Column names of a table, e.g. 't x y z qx qy qz qw' "
        "('_' skips a column). See docs/io.md.",
        rich_help_panel=_PANEL,
    ),
]
Format = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--format",
        help="Table preset: sturm, ccl, hrl_pr2, niekum, lasa, figueroa, andps (see docs/io.md).",
        rich_help_panel=_PANEL,
    ),
]
AllowTruncated = Annotated[
    bool,
    typer.Option(
        "--allow-truncated",
        help="Recover what precedes the cut of a truncated MCAP "
        "(with a warning) instead of failing.",
        rich_help_panel=_PANEL,
    ),
]

Bag = Annotated[
    bool,
    typer.Option(
        "--bag",
        help="Read each folder given as ONE rosbag2 recording (its .mcap files are the "
        "splits), e.g. a bag whose metadata.yaml was lost. Default: only a folder with "
        "metadata.yaml is a rosbag2; in other folders every file is its own demonstration.",
        rich_help_panel=_PANEL,
    ),
]

Key = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--key",
        metavar="NAME",
        help="Array to read from a .npz / .mat table (default: its only 2-D float array, or "
        "the --format preset's).",
        rich_help_panel=_PANEL,
    ),
]


def load_kwargs(
    *,
    pose_topic: str | None = None,
    wrench_topic: str | None = None,
    trigger_topic: str | None = None,
    gripper_topic: str | None = None,
    frame: str | None = None,
    objects: list[str] | None = None,
    time_base: str = "header",
    rate: float | None = None,
    columns: str | None = None,
    format: str | None = None,  # noqa: A002
    allow_truncated: bool = False,
    bag: bool = False,
    key: str | None = None,
) -> dict[str, Any]:
    """Keyword arguments for :func:`sctlearn.io.load_demonstration(s)` from option values."""
    return {
        "pose_topic": pose_topic,
        "wrench_topic": wrench_topic,
        "trigger_topic": trigger_topic,
        "gripper_topic": gripper_topic,
        "frame": frame,
        "objects": list(objects) if objects else None,
        "time_base": time_base,
        "rate": rate,
        "columns": columns,
        "format": format,
        "allow_truncated": allow_truncated,
        "bag": bag,
        "key": key,
    }
