"""Phase labels of the rim-wiping demonstrations of N. Figueroa (MATLAB ``.mat``).

The demonstrations themselves are read by :func:`sctlearn.io.load_demonstrations` (table
preset ``figueroa``); ``circular_wiping_dataset.mat`` also holds a top-level ``True_states``
cell with per-sample labels 1 reach, 2 wipe (contact), 3 retract, which this module reads
(used to measure the contact segmentation).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import InputFileError

__all__ = ["figueroa_labels"]


def _load_mat(path: str | os.PathLike[str]) -> dict:
    import scipy.io

    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"{p}: no such file")
    try:
        return scipy.io.loadmat(str(p), squeeze_me=True, struct_as_record=False)
    except (ValueError, TypeError, OSError) as exc:
        raise InputFileError(f"{p}: not a MATLAB v5 file ({exc})") from None


def figueroa_labels(path: str | os.PathLike[str]) -> list[NDArray[np.int64]]:
    """Per-sample phase labels (1 reach, 2 wipe, 3 retract) of every demonstration."""
    m = _load_mat(path)
    if "True_states" not in m:
        raise InputFileError(f"{path}: no 'True_states' variable")
    return [np.asarray(s, dtype=np.int64).reshape(-1) for s in np.atleast_1d(m["True_states"])]
