"""Typed errors and warnings of sctlearn.

Every user mistake (bad file, bad topic, bad skill, bad argument) raises a subclass of
:class:`SctlearnError` with a one-line message that names the file, topic, state or field at
fault. The CLI prints ``error: <message>`` to stderr and exits with :attr:`SctlearnError.exit_code`;
it never shows a traceback for these.

Recoverable data problems (a slightly non-unit quaternion, unsorted timestamps) are reported
with :func:`warnings.warn` using :class:`SctlearnWarning` subclasses, so library users can
filter them and the CLI can print them as ``warning: <message>``.
"""

from __future__ import annotations

__all__ = [
    "SctlearnError",
    "InputFileError",
    "TruncatedFileError",
    "TopicError",
    "UnsupportedSchemaError",
    "DataError",
    "FrameError",
    "SkillError",
    "ObjectDatabaseError",
    "WorldError",
    "FitError",
    "SegmentationError",
    "ModelError",
    "ArgumentError",
    "SctlearnWarning",
    "DataWarning",
    "UninformativeWrenchWarning",
    "SkillWarning",
    "WorldWarning",
]


class SctlearnError(Exception):
    """Base class of all errors caused by user input.

    Parameters
    ----------
    message
        One line naming what is wrong and where (file, topic, state, field).
    param
        The Python parameter at fault (``"jobs"``), if one is. The message then starts with it
        (``jobs: must be >= 1, got 0``) and the CLI shows the command-line option in its place
        (``--jobs: must be >= 1, got 0``): library messages never name command-line flags.
    """

    exit_code: int = 2

    def __init__(self, message: str, *, param: str | None = None) -> None:
        full = f"{param}: {message}" if param else message
        super().__init__(full)
        self.message = full
        self.detail = message
        self.param = param

    def __reduce__(self):  # type: ignore[no-untyped-def]
        # the keyword-only ``param`` survives pickling (errors raised in joblib workers)
        return (_rebuild, (type(self), self.detail, self.param))

    def __str__(self) -> str:  # one line, always
        return " ".join(str(self.message).split())


def _rebuild(cls: type[SctlearnError], detail: str, param: str | None) -> SctlearnError:
    return cls(detail, param=param)


class InputFileError(SctlearnError):
    """A file is missing, unreadable, or not of the expected format."""


class TruncatedFileError(InputFileError):
    """An MCAP file ends mid-record (e.g. a crashed recorder)."""


class TopicError(SctlearnError):
    """No suitable topic, several ambiguous candidates, or an unknown topic name."""


class UnsupportedSchemaError(SctlearnError):
    """A schema or message encoding that sctlearn cannot decode."""


class DataError(SctlearnError):
    """Numerically invalid data: NaN/inf, bad quaternions, too few samples, bad shapes."""


class FrameError(SctlearnError):
    """A frame that cannot be resolved (missing ``/tf`` link, unknown object frame)."""


class SkillError(SctlearnError):
    """An invalid skill file (schema, unknown state/frame/model, import cycle)."""


class ObjectDatabaseError(SctlearnError):
    """An invalid object-database entry (unknown class, inheritance cycle, bad frame)."""


class WorldError(SctlearnError):
    """An invalid world file or an entity binding that the world cannot satisfy."""


class FitError(SctlearnError):
    """Constraint fitting cannot run on the given data (degenerate, too few points)."""


class SegmentationError(SctlearnError):
    """Segmentation cannot run on the given demonstrations."""


class ModelError(SctlearnError):
    """Unknown constraint model name or invalid model parameters."""


class ArgumentError(SctlearnError):
    """An invalid combination or value of command arguments."""


class SctlearnWarning(UserWarning):
    """Base class of sctlearn warnings."""


class DataWarning(SctlearnWarning):
    """Data was repaired on load (normalised quaternion, sorted or de-duplicated stamps)."""


class UninformativeWrenchWarning(DataWarning):
    """A demonstration's wrench channel cannot show contact: missing, all zero, constant, or
    held at one value for most samples (a sensor dropout); see
    :func:`sctlearn.io.check_wrench`."""


class SkillWarning(SctlearnWarning):
    """A skill file is valid but suspicious (e.g. transitions that can both hold)."""


class WorldWarning(SctlearnWarning):
    """A world file is valid but suspicious (e.g. fixed objects whose boxes overlap)."""
