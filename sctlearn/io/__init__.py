"""Reading and writing demonstrations (MCAP, CSV/NPZ/text) and the Demonstration model."""

from sctlearn.io.demonstration import Demonstration, Provenance, clean_samples

__all__ = ["Demonstration", "Provenance", "clean_samples"]
