"""Data checks applied on load: finite values, unit quaternions, sorted unique stamps; and
whether a demonstration's wrench can serve contact segmentation (:func:`check_wrench`).

Measured data is repaired where the repair is safe (slightly non-unit quaternions are
normalised, unsorted stamps sorted, duplicates dropped) with a
:class:`~sctlearn.errors.DataWarning`; anything else raises :class:`~sctlearn.errors.DataError`
naming the topic (or file) and the timestamp of the first bad sample.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn._wording import plural
from sctlearn.errors import ArgumentError, DataError, DataWarning, UninformativeWrenchWarning

if TYPE_CHECKING:
    from sctlearn.io.demonstration import Demonstration

__all__ = [
    "QUAT_TOL",
    "QUAT_WARN",
    "WRENCH_CONSTANT_TOL",
    "WRENCH_MAX_HELD",
    "WrenchCheck",
    "check_quaternions",
    "check_wrench",
    "poses_from_arrays",
    "require_samples",
    "wrench_is_informative",
]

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
            f"{where}: normalised {plural(n_warn, 'quaternion')} with |norm-1| up to "
            f"{dev.max():.2g}",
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


#: A force channel whose peak-to-peak range over the whole demonstration is below this (N)
#: is constant: a live F/T sensor's noise alone spans about 0.1 N.
WRENCH_CONSTANT_TOL = 0.01
#: Largest accepted fraction of samples that carry the demonstration's most frequent wrench
#: value exactly; beyond it the sensor was holding one reading (a dropout). Live sensors and
#: the bundled demos stay below 0.01; the Figueroa fender demo 0 reaches 0.80.
WRENCH_MAX_HELD = 0.5


@dataclass(frozen=True)
class WrenchCheck:
    """Whether a demonstration's wrench can show contact, and why not.

    Attributes
    ----------
    informative : bool
        True when the wrench can serve contact segmentation (thesis §4.2.1: contact is read
        from the measured force).
    reason : str
        ``""`` when informative; else ``"no wrench"``, ``"all zero"``, ``"constant"`` or
        ``"held"`` — see :attr:`message`.
    message : str
        One line naming the demonstration (its source path, or ``name``) and the problem;
        ``""`` when informative.
    force_range : float
        Largest peak-to-peak range of the three force channels, N (0 without a wrench).
    held_fraction : float
        Fraction of samples equal to the most frequent wrench value, in [0, 1].
    """

    informative: bool
    reason: str
    message: str
    force_range: float
    held_fraction: float


def check_wrench(
    demo: Demonstration,
    *,
    name: str | None = None,
    constant_tol: float = WRENCH_CONSTANT_TOL,
    max_held: float = WRENCH_MAX_HELD,
    warn: bool = True,
) -> WrenchCheck:
    """Check that a demonstration's wrench can serve contact segmentation.

    A wrench is uninformative when it is missing, all zero, constant (every force channel's
    range below ``constant_tol``), or held at one exact value for more than ``max_held`` of
    the samples (a sensor that stopped updating for part of the demonstration).

    Parameters
    ----------
    demo
        The demonstration; ``demo.wrench`` is ``(N, 6)`` ``[fx, fy, fz, tx, ty, tz]`` in N and
        N·m, or None.
    name
        How to name the demonstration in the message (default: ``demo.source.path``, e.g.
        ``demos_fender_processed_data.mat[1]``).
    constant_tol
        Force range (N) below which the wrench counts as constant.
    max_held
        Largest accepted fraction, in (0, 1], of samples with the most frequent value.
    warn
        Emit an :class:`~sctlearn.errors.UninformativeWrenchWarning` with the message when
        the wrench is uninformative.

    Returns
    -------
    WrenchCheck

    Raises
    ------
    ArgumentError
        ``constant_tol`` negative or ``max_held`` outside (0, 1].
    """
    if not constant_tol >= 0:
        raise ArgumentError(f"constant_tol must be >= 0 N, got {constant_tol!r}")
    if not 0 < max_held <= 1:
        raise ArgumentError(f"max_held must be in (0, 1], got {max_held!r}")
    who = name or demo.source.path or "demonstration"
    W = demo.wrench
    if W is None:
        result = WrenchCheck(False, "no wrench", f"{who}: has no wrench channel", 0.0, 0.0)
    else:
        force_range = float(np.ptp(W[:, :3], axis=0).max())
        _, counts = np.unique(W, axis=0, return_counts=True)
        held = float(counts.max() / W.shape[0])
        if not np.any(W):
            reason, text = "all zero", "wrench is all zero"
        elif force_range < constant_tol:
            reason = "constant"
            text = f"wrench is constant (force range {force_range:.2g} N < {constant_tol:g} N)"
        elif held > max_held:
            reason = "held"
            text = f"wrench is held at one value for {held:.0%} of the samples (sensor dropout?)"
        else:
            reason, text = "", ""
        message = f"{who}: {text}; contact cannot be read from it" if reason else ""
        result = WrenchCheck(not reason, reason, message, force_range, held)
    if warn and not result.informative:
        warnings.warn(result.message, UninformativeWrenchWarning, stacklevel=2)
    return result


def wrench_is_informative(demo: Demonstration, **kw: object) -> bool:
    """True when ``demo``'s wrench can serve contact segmentation.

    Shorthand for ``check_wrench(demo, **kw).informative`` (which warns, naming the demo,
    when it is not); see :func:`check_wrench` for the criteria and keywords.
    """
    return check_wrench(demo, **kw).informative  # type: ignore[arg-type]
