"""Reading and writing demonstrations (MCAP, CSV/NPZ/text) and the Demonstration model.

Public API: :func:`load_demonstration`, :func:`load_demonstrations`, :func:`load_table`,
:func:`write_demonstration`, :class:`Ros2McapWriter`, :func:`inspect_recording`, and the
:class:`Demonstration` model, and :func:`check_wrench` / :func:`wrench_is_informative` (can
the wrench show contact?). See ``docs/io.md``.
"""

from sctlearn.io.checks import WrenchCheck, check_wrench, wrench_is_informative
from sctlearn.io.demonstration import Demonstration, Provenance, clean_samples
from sctlearn.io.inspect import inspect_recording
from sctlearn.io.load import expand_paths, load_demonstration, load_demonstrations
from sctlearn.io.mcap_write import Ros2McapWriter, write_demonstration
from sctlearn.io.tabular import load_table, load_tables

__all__ = [
    "Demonstration",
    "Provenance",
    "clean_samples",
    "Ros2McapWriter",
    "write_demonstration",
    "load_demonstration",
    "load_demonstrations",
    "expand_paths",
    "load_table",
    "load_tables",
    "inspect_recording",
    "WrenchCheck",
    "check_wrench",
    "wrench_is_informative",
]
