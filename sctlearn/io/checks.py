"""Data checks applied on load: finite values, unit quaternions, sorted unique stamps.

Measured data is repaired where the repair is safe (slightly non-unit quaternions are
normalised, unsorted stamps sorted, duplicates dropped) with a
:class:`~sctlearn.errors.DataWarning`; anything else raises :class:`~sctlearn.errors.DataError`
naming the topic (or file) and the timestamp of the first bad sample.
"""

from __future__ import annotations

import warnings

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import DataError, DataWarning

__all__ = ["QUAT_TOL", "QUAT_WARN", "check_quaternions", "poses_from_arrays", "require_samples"]

#: Largest accepted ``| |q| - 1 |``; within it quaternions are normalised with a warning.
QUAT_TOL = 1e-3
#: Deviations below this are float noise and are normalised silently.
QUAT_WARN = 1e-6


def check_quaternions(
    q: npt.ArrayLike, t: npt.ArrayLike, where: str, tol: float = QUAT_TOL
) -> NDArray[np.float64]:
    """Validate quaternions ``(N, 4)`` (x, y, z, w) and return them normalised.

    Parameters
    ----------
    q : array_like, shape (N, 4)
    t : array_like, shape (N,)
        Timestamps (s), used to name the first bad sample.
    where
        ``"<file>: topic /x"`` — prefix of messages.
    tol
        Accepted deviation of the norm from 1; beyond it a :class:`DataError` is raised.

    Raises
    ------
    DataError
        Zero-norm or far-from-unit quaternion (beyond ``tol``).
    """
    q_arr = np.asarray(q, dtype=np.float64)
    t_arr = np.asarray(t, dtype=np.float64)
    norm = np.linalg.norm(q_arr, axis=-1)
    dev = np.abs(norm - 1.0)
    bad = np.flatnonzero(dev > tol)
    if bad.size:
        i = int(bad[0])
        kind = "zero" if norm[i] < 1e-9 else f"non-unit (norm {norm[i]:.6g})"
        raise DataError(
            f"{where}: {kind} quaternion at t={t_arr[i]:.6f} s ({bad.size} such samples; "
            f"accepted |norm-1| <= {tol:g})"
        )
    n_warn = int(np.sum(dev > QUAT_WARN))
    if n_warn:
        warnings.warn(
            f"{where}: normalised {n_warn} quaternions with |norm-1| up to {dev.max():.2g}",
            DataWarning,
            stacklevel=2,
        )
    return q_arr / norm[:, None]


def poses_from_arrays(
    t: npt.ArrayLike, p: npt.ArrayLike, q: npt.ArrayLike, where: str
) -> NDArray[np.float64]:
    """Poses ``(N, 4, 4)`` from positions ``(N, 3)`` and quaternions ``(N, 4)`` after
    checking both for NaN/inf (naming the timestamp) and the quaternions for unit norm."""
    t_arr = np.asarray(t, dtype=np.float64)
    p_arr = np.asarray(p, dtype=np.float64)
    q_arr = np.asarray(q, dtype=np.float64)
    finite = np.isfinite(p_arr).all(axis=1) & np.isfinite(q_arr).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise DataError(
            f"{where}: NaN or inf in pose at t={t_arr[i]:.6f} s "
            f"({int((~finite).sum())} such samples)"
        )
    q_arr = check_quaternions(q_arr, t_arr, where)
    return se3.poses_from_pq(p_arr, q_arr)


def require_samples(n: int, where: str) -> None:
    """Raise :class:`DataError` unless there are at least two samples."""
    if n < 2:
        raise DataError(f"{where}: fewer than two samples ({n}); a demonstration needs >= 2")
