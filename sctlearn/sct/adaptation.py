"""Adaptation mode of a running skill: reshaping a ``kmp`` active constraint (thesis §7.3.2).

In adaptation mode shared control is paused and the user's commands modulate the KMP of the
active state's ``kmp`` constraint instead of moving the hand (Fig. 7.4): the command,
expressed in the model's frame, is split on the *original* directrix at the selection ŝ into
``u∥`` (moves ŝ along the path) and ``u⊥`` (nullified when ``‖u∥‖ > ‖u⊥‖``, §7.4.2), and
``u⊥`` accumulated over the step (eq. 7.4) becomes a decorrelated null-space action
(eq. 7.6/7.8) under the state's deformation pattern
(:class:`~sctlearn.kmp.nullspace.Adaptation`). The hand follows the adapted directrix at ŝ
(the red sphere of Fig. 7.8). On exit the adapted model is written to a **new** file next to
the original, ``<stem>.adapted-<n>.kmp.npz`` with the smallest free ``n ≥ 1`` (the original
and every existing file are never overwritten; the file appears atomically), and the skill
goes on with it: every constraint and KMP input mapping of the skill that used the original
file uses the new one.

Skill-file syntax (a state key; all fields optional)::

    adaptation: {trigger: long_press, hold: 1.0, pattern: single, decorrelate: true}

``trigger: long_press`` — holding the trigger for ``hold`` seconds enters (and, held again,
leaves) adaptation mode in that state; in such a state a *short* press fires the state's
``trigger`` transitions on its release instead of its rising edge. ``trigger: api`` — only
:meth:`~sctlearn.sct.SkillInstance.start_adaptation` /
:meth:`~sctlearn.sct.SkillInstance.stop_adaptation` enter and leave it (they work in any
state with a ``kmp`` constraint, with or without this key).
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import InputFileError
from sctlearn.sct.status import Event

__all__ = [
    "AdaptationSpec",
    "AdaptationStart",
    "AdaptationEnd",
    "TRIGGERS",
    "ADAPTATION_KEYS",
    "parse_adaptation",
    "adapted_model_path",
    "write_new_model",
]

#: Ways of entering adaptation mode named in a skill file.
TRIGGERS = ("long_press", "api")
ADAPTATION_KEYS = {"trigger", "hold", "pattern", "decorrelate"}


@dataclass(frozen=True)
class AdaptationSpec:
    """The ``adaptation`` key of a state.

    Attributes
    ----------
    trigger : {"long_press", "api"}
        How the mode is entered and left (see the module docstring).
    hold : float
        Seconds the trigger must be held for ``long_press``.
    pattern : str
        Deformation pattern (``patterns.json``: ``single``, ``smooth``, ``wide``, ``spaced``;
        Fig. 7.5), P = 1, 9, 11, 7 actions per command.
    decorrelate : bool
        Decorrelated actions (eq. 7.8; default) or the original NS-KMP (eq. 7.7).
    path : str
        Path in the skill file (for messages).
    """

    trigger: str = "long_press"
    hold: float = 1.0
    pattern: str = "single"
    decorrelate: bool = True
    path: str = ""


@dataclass(frozen=True, kw_only=True)
class AdaptationStart(Event):
    """Adaptation mode began in ``state`` on the model file ``model`` (as the skill names it,
    resolved), the selection ŝ at ``s_hat``."""

    type: ClassVar[str] = "adaptation_start"
    state: str
    model: str
    s_hat: float = 0.0


@dataclass(frozen=True, kw_only=True)
class AdaptationEnd(Event):
    """Adaptation mode ended; ``model`` is the file the skill goes on with (``original`` when
    nothing was changed, ``written`` False), ``n_updates`` the commands that modulated it."""

    type: ClassVar[str] = "adaptation_end"
    state: str
    original: str
    model: str
    written: bool
    n_updates: int


def parse_adaptation(d: Any, path: str, issues: Any) -> AdaptationSpec | None:
    """The state key ``adaptation`` (None when absent); problems go to ``issues``."""
    if d is None:
        return None
    if d is True or d == {}:
        return AdaptationSpec(path=path)
    if not isinstance(d, dict):
        issues.error(path, "expected {trigger: long_press|api, hold: S, pattern: NAME}")
        return None
    for k in sorted(set(d) - ADAPTATION_KEYS):
        issues.error(
            f"{path}.{k}", f"unknown adaptation key (known: {', '.join(sorted(ADAPTATION_KEYS))})"
        )
    spec = AdaptationSpec(path=path)
    trig = d.get("trigger", spec.trigger)
    if trig not in TRIGGERS:
        issues.error(f"{path}.trigger", f"expected one of {', '.join(TRIGGERS)}, got {trig!r}")
        trig = spec.trigger
    hold = d.get("hold", spec.hold)
    ok = isinstance(hold, (int, float)) and not isinstance(hold, bool) and math.isfinite(hold)
    if not (ok and hold > 0):
        issues.error(f"{path}.hold", f"expected a positive number of seconds, got {hold!r}")
        hold = spec.hold
    from sctlearn.kmp.nullspace import PATTERNS

    pat = d.get("pattern", spec.pattern)
    if not isinstance(pat, str) or pat not in PATTERNS:
        issues.error(
            f"{path}.pattern", f"unknown deformation pattern {pat!r} ({', '.join(PATTERNS)})"
        )
        pat = spec.pattern
    dec = d.get("decorrelate", spec.decorrelate)
    if not isinstance(dec, bool):
        issues.error(f"{path}.decorrelate", f"expected true or false, got {dec!r}")
        dec = spec.decorrelate
    return replace(spec, trigger=str(trig), hold=float(hold), pattern=pat, decorrelate=dec)


def _base_stem(p: Path) -> str:
    name = p.name
    for suffix in (".kmp.npz", ".npz"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    head, sep, n = name.rpartition(".adapted-")
    return head if sep and n.isdigit() else name


def adapted_model_path(original: str | os.PathLike[str], n: int = 1) -> Path:
    """``<stem>.adapted-<n>.kmp.npz`` beside ``original`` (an ``.adapted-<k>`` suffix of the
    original is replaced, so adapting an adapted model counts on)."""
    p = Path(original)
    return p.with_name(f"{_base_stem(p)}.adapted-{n}.kmp.npz")


def write_new_model(
    model: Any, original: str | os.PathLike[str], out: str | os.PathLike[str] | None = None
) -> Path:
    """Write ``model`` (a :class:`~sctlearn.kmp.io.KMPModel`) to a file that does not exist yet.

    Without ``out``: the first free :func:`adapted_model_path` of ``original``. The content is
    written to a temporary file in the same folder and hard-linked to its name, which fails
    instead of replacing a file that appeared meanwhile (the next ``n`` is then tried).

    Raises
    ------
    InputFileError
        ``out`` exists already, or the folder cannot be written.
    """
    from sctlearn.kmp.io import write_model

    orig = Path(original)
    folder = orig.parent if out is None else Path(out).parent
    fd, tmp_name = tempfile.mkstemp(prefix=".adapted.", suffix=".kmp.npz.tmp", dir=folder or ".")
    os.close(fd)
    tmp = Path(tmp_name)
    umask = os.umask(0)  # mkstemp creates 0600: the mode an ordinary open() would give
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with open(tmp, "wb") as fh:  # written here, not through a (deferrable) atomic rename
            write_model(fh, model)
        n = 1
        while True:
            target = Path(out) if out is not None else adapted_model_path(orig, n)
            try:
                os.link(tmp, target)
                return target
            except FileExistsError:
                if out is not None:
                    raise InputFileError(
                        f"{target}: exists already (an adapted model never overwrites a file)"
                    ) from None
                n += 1
    except OSError as exc:
        raise InputFileError(f"{folder}: cannot write the adapted model ({exc})") from None
    finally:
        tmp.unlink(missing_ok=True)


def follow_target(H: NDArray[np.float64], point_world: NDArray[np.float64]) -> NDArray[np.float64]:
    """``H`` (4, 4) moved to ``point_world`` (3,), orientation kept."""
    out = H.copy()
    out[:3, 3] = point_world
    return out
