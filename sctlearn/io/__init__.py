"""Reading and writing demonstrations (MCAP, CSV/NPZ/text) and the Demonstration model.

Public API: :func:`load_demonstration`, :func:`load_demonstrations`, :func:`load_table`,
:func:`write_demonstration`, :class:`Ros2McapWriter`, :func:`inspect_recording`, and the
:class:`Demonstration` model. See ``docs/io.md``.
"""

from sctlearn.io.demonstration import Demonstration, Provenance, clean_samples
from sctlearn.io.load import load_demonstration, load_demonstrations
from sctlearn.io.mcap_write import Ros2McapWriter, write_demonstration

__all__ = [
    "Demonstration",
    "Provenance",
    "clean_samples",
    "Ros2McapWriter",
    "write_demonstration",
    "load_demonstration",
    "load_demonstrations",
]
