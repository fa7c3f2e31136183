"""Loader for the labelled rim-wiping demonstrations of N. Figueroa (MATLAB ``.mat``).

The file ``circular_wiping_dataset.mat`` holds ``proc_data{i}`` structs with ``X`` (13 × T:
position m, quaternion x y z w, force N, torque N·m), ``dt`` (mean sample period, s) and a
top-level ``True_states`` cell with per-sample labels 1 reach, 2 wipe (contact), 3 retract.
The files carry no timestamps: ``t = k · dt``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import InputFileError
from sctlearn.io.demonstration import Demonstration, Provenance

__all__ = ["load_figueroa_wiping", "figueroa_labels"]


def _load_mat(path: str | os.PathLike[str]) -> dict:
    import scipy.io

    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"{p}: no such file")
    try:
        return scipy.io.loadmat(str(p), squeeze_me=True, struct_as_record=False)
    except (ValueError, TypeError, OSError) as exc:
        raise InputFileError(f"{p}: not a MATLAB v5 file ({exc})") from None


def load_figueroa_wiping(
    path: str | os.PathLike[str], items: list[int] | None = None
) -> list[Demonstration]:
    """Load the demonstrations of a Figueroa wiping ``.mat`` file.

    Parameters
    ----------
    path : path-like
        ``circular_wiping_dataset.mat`` (or another file with the same ``proc_data`` layout).
    items : list of int, optional
        Which demonstrations (0-based) to load; default all.

    Returns
    -------
    list of Demonstration
        Poses ``ee2world`` (m), wrench ``[f, τ]`` (N, N·m), ``t = k · dt`` (s).
    """
    m = _load_mat(path)
    if "proc_data" not in m:
        raise InputFileError(f"{path}: no 'proc_data' variable (not a Figueroa wiping file)")
    data = np.atleast_1d(m["proc_data"])
    idx = list(range(len(data))) if items is None else list(items)
    out = []
    for i in idx:
        if not 0 <= i < len(data):
            raise InputFileError(f"{path}: demo {i} out of range (file has {len(data)})")
        d = data[i]
        X = np.asarray(d.X, dtype=np.float64)
        if X.ndim != 2 or X.shape[0] != 13:
            raise InputFileError(f"{path}: proc_data[{i}].X: expected (13, T), got {X.shape}")
        q = X[3:7].T
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        n = X.shape[1]
        out.append(
            Demonstration(
                t=np.arange(n) * float(d.dt),
                poses=se3.poses_from_pq(X[0:3].T, q),
                wrench=X[7:13].T.copy(),
                source=Provenance(
                    path=str(path),
                    topics={},
                    time_base="file",
                    notes=(f"figueroa_wiping item {i} ({getattr(d, 'name', '')})",),
                ),
            )
        )
    return out


def figueroa_labels(path: str | os.PathLike[str]) -> list[NDArray[np.int64]]:
    """Per-sample phase labels (1 reach, 2 wipe, 3 retract) of every demonstration."""
    m = _load_mat(path)
    if "True_states" not in m:
        raise InputFileError(f"{path}: no 'True_states' variable")
    return [np.asarray(s, dtype=np.int64).reshape(-1) for s in np.atleast_1d(m["True_states"])]
