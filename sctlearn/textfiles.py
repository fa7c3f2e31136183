"""Reading the text documents sctlearn takes as input: UTF-8, bounded YAML, bounded JSON.

Every skill, object, world, segments, fits and rosbag2 ``metadata.yaml`` file passes through
here before any other code sees it, so three classes of hostile or damaged input become one
typed, one-line error instead of a crash or a hang:

- bytes that are not UTF-8 (``UnicodeDecodeError`` deep in a reader);
- YAML aliases that expand into a structure far larger than the file (a "billion laughs"
  document of a few hundred bytes that later code walks for minutes at gigabytes of memory);
- nesting deeper than any real document has (``RecursionError`` in the parser or later).

The limits are module constants with documented defaults; a real skill file nests about 8
levels and expands to a few thousand nodes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from sctlearn.errors import InputFileError, SctlearnError

__all__ = [
    "MAX_DEPTH",
    "MAX_NODES",
    "MAX_BYTES",
    "read_text",
    "load_yaml",
    "load_json",
    "read_yaml",
    "read_json",
]

#: Deepest nesting of mappings/sequences accepted in a YAML or JSON document.
MAX_DEPTH = 64
#: Most nodes (scalars, sequences, mappings) a YAML document may expand to, aliases counted
#: at every use.
MAX_NODES = 200_000
#: Largest text document read (bytes); recordings are binary and never pass through here.
MAX_BYTES = 64 * 1024 * 1024


def read_text(path: str | Path, error: type[SctlearnError] = InputFileError) -> str:
    """The UTF-8 text of ``path``.

    Parameters
    ----------
    path
        File to read.
    error
        Error class raised for a file that is not UTF-8 text or too large.

    Raises
    ------
    InputFileError
        ``PATH: no such file`` or ``PATH: cannot read (REASON)``.
    error
        ``PATH: not UTF-8 text (byte 0xNN at offset K)`` or ``PATH: larger than … bytes``.
    """
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_BYTES:
            raise error(f"{p}: {size} bytes, over the {MAX_BYTES}-byte limit for a text file")
        data = p.read_bytes()
    except FileNotFoundError:
        raise InputFileError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise InputFileError(f"{p}: is a directory, not a file") from None
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = data[exc.start : exc.start + 1].hex()
        raise error(f"{p}: not UTF-8 text (byte 0x{bad} at offset {exc.start})") from None


class _BoundedLoader(yaml.SafeLoader):
    """``SafeLoader`` that refuses documents nested deeper than :data:`MAX_DEPTH`."""

    def compose_node(self, parent: Any, index: Any) -> Any:  # type: ignore[override]
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise _TooDeep(mark.line + 1)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _TooDeep(Exception):
    def __init__(self, line: int) -> None:
        self.line = line


def _expanded_size(node: yaml.Node) -> int:
    """Nodes of the document with every alias expanded, computed on the shared graph in
    linear time (a memo keyed by node identity), stopping early past :data:`MAX_NODES`."""
    memo: dict[int, int] = {}

    def size(n: yaml.Node) -> int:
        key = id(n)
        if key in memo:
            return memo[key]
        memo[key] = MAX_NODES + 1  # a cycle (recursive alias) counts as too large
        if isinstance(n, yaml.MappingNode):
            total = 1 + sum(size(k) + size(v) for k, v in n.value)
        elif isinstance(n, yaml.SequenceNode):
            total = 1 + sum(size(v) for v in n.value)
        else:
            total = 1
        total = min(total, MAX_NODES + 1)
        memo[key] = total
        return total

    return size(node)


def _yaml_message(where: str, exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = getattr(exc, "problem", None) or "invalid YAML"
    return f"{where}: YAML syntax error{at}: {problem}"


def load_yaml(text: str, where: str | Path, error: type[SctlearnError] = InputFileError) -> Any:
    """Parse one YAML document safely (``yaml.SafeLoader`` types only), within the limits.

    Parameters
    ----------
    text
        The document.
    where
        Name used in messages (usually the file path).
    error
        Error class raised.

    Raises
    ------
    error
        ``WHERE: YAML syntax error at line L, column C: PROBLEM``; ``WHERE: nested deeper than
        64 levels (line L)``; ``WHERE: aliases expand to more than 200000 nodes``.
    """
    try:
        loader = _BoundedLoader(text)
    except yaml.reader.ReaderError as exc:  # a control character the YAML reader refuses
        raise error(f"{where}: not YAML text ({exc.reason} at character {exc.position})") from None
    try:
        try:
            node = loader.get_single_node()
        except _TooDeep as exc:
            msg = f"{where}: nested deeper than {MAX_DEPTH} levels (line {exc.line})"
            raise error(msg) from None
        except yaml.YAMLError as exc:
            raise error(_yaml_message(str(where), exc)) from None
        except RecursionError:
            raise error(f"{where}: nested deeper than {MAX_DEPTH} levels") from None
        if node is None:
            return None
        if _expanded_size(node) > MAX_NODES:
            raise error(
                f"{where}: YAML aliases are recursive or expand to more than {MAX_NODES} nodes"
            )
        try:
            return loader.construct_document(node)
        except yaml.YAMLError as exc:
            raise error(_yaml_message(str(where), exc)) from None
        except RecursionError:
            raise error(f"{where}: nested deeper than {MAX_DEPTH} levels") from None
    finally:
        loader.dispose()


def _json_depth_ok(text: str) -> int:
    """Deepest bracket nesting of a JSON text, ignoring brackets inside strings."""
    depth = deepest = 0
    in_str = esc = False
    for ch in text:
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > MAX_DEPTH:
                    return deepest
        elif ch in "]}":
            depth -= 1
    return deepest


def _reject_constant(name: str) -> float:
    raise ValueError(f"non-standard JSON number {name}")


def load_json(text: str, where: str | Path, error: type[SctlearnError] = InputFileError) -> Any:
    """Parse a JSON document within :data:`MAX_DEPTH`.

    ``NaN`` and ``Infinity`` literals are refused (they are not JSON); sctlearn writes
    non-finite numbers as the strings ``"inf"`` / ``"-inf"``.

    Raises
    ------
    error
        ``WHERE: not JSON (line L: MSG)`` or ``WHERE: nested deeper than 64 levels``.
    """
    if _json_depth_ok(text) > MAX_DEPTH:
        raise error(f"{where}: nested deeper than {MAX_DEPTH} levels")
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{where}: not JSON (line {exc.lineno}: {exc.msg})") from None
    except ValueError as exc:
        raise error(f"{where}: not JSON ({exc})") from None
    except RecursionError:
        raise error(f"{where}: nested deeper than {MAX_DEPTH} levels") from None


def read_yaml(path: str | Path, error: type[SctlearnError] = InputFileError) -> Any:
    """:func:`read_text` then :func:`load_yaml`, errors naming ``path``."""
    return load_yaml(read_text(path, error), path, error)


def read_json(path: str | Path, error: type[SctlearnError] = InputFileError) -> Any:
    """:func:`read_text` then :func:`load_json`, errors naming ``path``."""
    return load_json(read_text(path, error), path, error)
