"""Reusable typer options for commands that read demonstrations (``info``, ``segment``,
``fit``, …), so every command spells and documents them the same way.

A command takes the ones it needs with :func:`inputs`; they stand in its ``--help`` where its
``inputs`` parameter stands, and it receives their values as that one parameter, the
keyword arguments of :func:`sctlearn.io.load_demonstrations` (see :func:`load_kwargs`)::

    from sctlearn.cli import _io_options as io_opt

    @io_opt.inputs("pose_topic", "frame", "rate")
    def segment(files: list[Path], inputs: io_opt.Inputs = None, ...):
        demos = load_demonstrations(files, **inputs)

The option types (``PoseTopic``, ``Frame``, …) can also be used one by one as annotated
parameter types.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any, Optional, TypeVar

from sctlearn.cli._options import option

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
    "inputs",
    "Inputs",
]

F = TypeVar("F", bound=Callable[..., Any])

_PANEL = "Input selection"


def _input(tp: Any, name: str, help: str, metavar: str | None = None) -> Any:
    """An option of the "Input selection" help panel."""
    return option(tp, name, metavar=metavar, help=help, rich_help_panel=_PANEL)


_TEXT = Optional[str]  # noqa: UP045 - typer needs Optional at runtime on 3.10

PoseTopic = _input(
    _TEXT,
    "--pose-topic",
    "End-effector pose topic (PoseStamped or foxglove.PoseInFrame). Default: the only such "
    "topic; with several, the error lists them.",
)
WrenchTopic = _input(_TEXT, "--wrench-topic", "WrenchStamped topic (default: auto; '' = none).")
TriggerTopic = _input(_TEXT, "--trigger-topic", "std_msgs/Bool trigger topic (default: auto).")
GripperTopic = _input(
    _TEXT, "--gripper-topic", "JointState gripper topic (default: a topic named like 'gripper')."
)
Frame = _input(
    _TEXT,
    "--frame",
    "Take the end-effector pose from /tf instead of a pose topic: 'tool0' (in the root of its "
    "tf tree) or 'base:tool0' (in base).",
)
Objects = _input(
    Optional[list[str]],  # noqa: UP045
    "--object",
    "A /tf frame to attach as an object pose (repeatable). Default: the frames directly under "
    "the pose frame.",
)
TimeBase = _input(str, "--time-base", "'header' (message header stamps) or 'log' (MCAP log time).")
Rate = _input(
    Optional[float],  # noqa: UP045
    "--rate",
    "Resample to HZ; for tables without a timestamp column, their sample rate.",
    metavar="HZ",
)
Columns = _input(
    _TEXT,
    "--columns",
    "Column names of a table, e.g. 't x y z qx qy qz qw' ('_' skips a column). See docs/io.md.",
)
Format = _input(
    _TEXT,
    "--format",
    "Table preset: sturm, ccl, hrl_pr2, niekum, lasa, figueroa, andps (see docs/io.md).",
)
AllowTruncated = _input(
    bool,
    "--allow-truncated",
    "Recover what precedes the cut of a truncated MCAP (with a warning) instead of failing.",
)
Bag = _input(
    bool,
    "--bag",
    "Read each folder given as ONE rosbag2 recording (its .mcap files are the splits), e.g. a "
    "bag whose metadata.yaml was lost. Default: only a folder with metadata.yaml is a rosbag2; "
    "in other folders every file is its own demonstration.",
)
Key = _input(
    _TEXT,
    "--key",
    "Array to read from a .npz / .mat table (default: its only 2-D float array, or the "
    "--format preset's).",
    metavar="NAME",
)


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


#: The type of a command's ``inputs`` parameter (see :func:`inputs`).
Inputs = Optional[dict[str, Any]]  # noqa: UP045


def _option(name: str) -> tuple[Any, Any]:
    """Option type (``pose_topic`` → :data:`PoseTopic`) and default of a :func:`load_kwargs`
    keyword."""
    return globals()[name.title().replace("_", "")], _DEFAULTS[name].default


_DEFAULTS = inspect.signature(load_kwargs).parameters


def inputs(*names: str) -> Callable[[F], F]:
    """Give a command the input-selection options ``names`` (keywords of :func:`load_kwargs`).

    The options replace the command's ``inputs`` parameter in its signature (so typer lists
    them there, in the order given); when the command runs, their values arrive as
    ``inputs=load_kwargs(...)``, a dict for :func:`sctlearn.io.load_demonstrations` holding
    every keyword (those not given here at their defaults).

    Raises
    ------
    ValueError
        An unknown option name, or a command without an ``inputs`` parameter.
    """
    unknown = [n for n in names if n not in _DEFAULTS]
    if unknown:
        raise ValueError(f"unknown input option(s) {unknown}; known: {', '.join(_DEFAULTS)}")

    def decorate(func: F) -> F:
        sig = inspect.signature(func, eval_str=True)
        if "inputs" not in sig.parameters:
            raise ValueError(f"{func.__name__} has no 'inputs' parameter")
        params: list[inspect.Parameter] = []
        for p in sig.parameters.values():
            if p.name != "inputs":
                params.append(p)
                continue
            for n in names:
                tp, default = _option(n)
                params.append(inspect.Parameter(n, p.kind, annotation=tp, default=default))

        @functools.wraps(func)
        def command(*args: Any, **kwargs: Any) -> Any:
            values = {n: kwargs.pop(n) for n in names if n in kwargs}
            return func(*args, inputs=load_kwargs(**values), **kwargs)

        command.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
        command.__annotations__ = {p.name: p.annotation for p in params}
        command.__annotations__["return"] = sig.return_annotation
        return command  # type: ignore[return-value]

    return decorate
