"""Reading and writing demonstrations (MCAP, CSV/NPZ/text) and the Demonstration model."""

from sctlearn.io.demonstration import Demonstration, Provenance, clean_samples
from sctlearn.io.mcap_write import Ros2McapWriter, write_demonstration

__all__ = [
    "Demonstration",
    "Provenance",
    "clean_samples",
    "Ros2McapWriter",
    "write_demonstration",
]
