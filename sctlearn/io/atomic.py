"""Atomic file output: write to a temporary file beside the target, then rename.

A crash or an error mid-write never leaves a half-written file, and an existing file is only
replaced once the new content is complete.

A command that writes several files (``segment --out X.json --plot X.png``) wraps its work in
:func:`output_group`: every :func:`atomic_path` inside it defers its rename, and the group
renames them all at the end behind a small journal. A kill at any moment then leaves either
the old set of files or the new set: before the journal exists nothing was replaced; once it
exists, the next writer in that folder finishes the renames. Temporaries are named
``.<name>.<pid>.<random>.tmp``; those of a process that no longer runs are removed by the next
write into the same folder.
"""

from __future__ import annotations

import contextlib
import contextvars
import json
import os
import re
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = [
    "atomic_path",
    "atomic_open",
    "output_group",
    "recover_outputs",
    "write_json",
    "write_text",
    "to_jsonable",
]

_JOURNAL = ".sctlearn-commit"
_TMP_RE = re.compile(r"^\..+\.(\d+)\.[^.]+\.tmp$")
_OLD_TMP_RE = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")  # before PIDs were in the name
_OLD_TMP_AGE_S = 3600.0


class _Group:
    def __init__(self) -> None:
        self.pending: list[tuple[Path, Path]] = []

    def discard(self) -> None:
        for tmp, _ in self.pending:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        self.pending.clear()

    def commit(self) -> None:
        if len(self.pending) <= 1:
            for tmp, target in self.pending:
                os.replace(tmp, target)
            self.pending.clear()
            return
        pairs = [[str(t.resolve()), str(g.resolve())] for t, g in self.pending]
        dirs = sorted({g.parent.resolve() for _, g in self.pending})
        journals = [d / f"{_JOURNAL}.{os.getpid()}.json" for d in dirs]
        for j in journals:  # the journal itself is written atomically
            fd, tmp = tempfile.mkstemp(
                prefix=f"{_JOURNAL}.{os.getpid()}.", suffix=".part", dir=j.parent
            )
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(pairs, fh)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, j)
        for tmp, target in pairs:
            os.replace(tmp, target)
        for j in journals:
            with contextlib.suppress(FileNotFoundError):
                j.unlink()
        self.pending.clear()


_GROUP: contextvars.ContextVar[_Group | None] = contextvars.ContextVar("_GROUP", default=None)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover_outputs(folder: str | os.PathLike[str]) -> None:
    """Finish the interrupted output groups of dead processes in ``folder`` and remove their
    temporaries (called by every :func:`atomic_path`; harmless to call at any time)."""
    d = Path(folder)
    try:
        entries = list(d.iterdir())
    except OSError:
        return
    for j in entries:
        if not j.name.startswith(_JOURNAL + "."):
            continue
        try:
            pid = int(j.name.split(".")[2])
        except (IndexError, ValueError):
            continue
        if _alive(pid):
            continue
        if j.suffix == ".part":  # killed while writing the journal: nothing was renamed
            with contextlib.suppress(FileNotFoundError):
                j.unlink()
            continue
        try:
            pairs = json.loads(j.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            pairs = []
        for tmp, target in pairs if isinstance(pairs, list) else []:
            with contextlib.suppress(OSError, TypeError):
                if Path(tmp).exists():
                    os.replace(tmp, target)
        for sibling in Path(j.parent).glob(f"{_JOURNAL}.{pid}.json"):
            with contextlib.suppress(FileNotFoundError):
                sibling.unlink()
        for _tmp, target in pairs if isinstance(pairs, list) else []:  # its other folders
            with contextlib.suppress(OSError, TypeError):
                (Path(target).parent / j.name).unlink()
    now = time.time()
    for f in entries:
        m = _TMP_RE.match(f.name)
        stale = m is not None and not _alive(int(m.group(1)))
        if m is None and _OLD_TMP_RE.match(f.name):
            with contextlib.suppress(OSError):
                stale = now - f.stat().st_mtime > _OLD_TMP_AGE_S
        if stale:
            with contextlib.suppress(OSError):
                f.unlink()


@contextlib.contextmanager
def output_group() -> Iterator[_Group]:
    """Make every :func:`atomic_path` in the block part of one all-or-nothing output.

    On success the files replace their targets together (journaled); on an exception, or
    after ``group.discard()`` (a command that failed without raising), none does and the
    temporaries are removed. Nested groups belong to the outermost one.
    """
    outer = _GROUP.get()
    if outer is not None:
        yield outer
        return
    group = _Group()
    token = _GROUP.set(group)
    try:
        yield group
    except BaseException:
        group.discard()
        raise
    finally:
        _GROUP.reset(token)
    group.commit()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds
    (inside :func:`output_group`, when the group ends).

    Use this for writers that take a file name (matplotlib, trimesh, mcap).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    recover_outputs(target.parent)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.{os.getpid()}.", suffix=".tmp", dir=target.parent
    )
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp creates 0600; give the result the mode an ordinary open() would (umask applied)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)
    group = _GROUP.get()
    keep = False
    try:
        yield tmp_path
        if group is not None:
            group.pending.append((tmp_path, target))
            keep = True
        else:
            os.replace(tmp_path, target)
    finally:
        if not keep and tmp_path.exists():
            tmp_path.unlink()


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO]:
    """Open a temporary file for writing that replaces ``path`` when the block succeeds."""
    if "w" not in mode:
        raise ValueError("atomic_open is for writing ('w' or 'wb')")
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Atomically write ``text`` (UTF-8) to ``path``."""
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def write_json(path: str | os.PathLike[str], obj: Any, indent: int = 2) -> None:
    """Atomically write ``obj`` as JSON (NumPy scalars and arrays converted) to ``path``."""
    write_text(path, json.dumps(to_jsonable(obj), indent=indent) + "\n")


def to_jsonable(obj: Any) -> Any:
    """Recursively convert NumPy arrays/scalars, tuples and Paths into JSON-ready values."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, float) and (obj != obj or obj in (float("inf"), float("-inf"))):
        return None if obj != obj else ("inf" if obj > 0 else "-inf")
    return obj
