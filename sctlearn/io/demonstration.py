"""The :class:`Demonstration` data model: one recorded demonstration of a task.

A demonstration holds the end-effector trajectory with its own timestamps (variable length;
never NaN-padded), optional wrench and gripper signals, trigger events, object poses by name,
and where it came from. Poses are ``(N, 4, 4)`` float64 ``ee2<frame>`` transforms, where
``frame`` names the frame they are expressed in (``"world"`` for raw recordings, the object
name after :meth:`Demonstration.to_object_frame`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn._wording import plural
from sctlearn.errors import DataError, DataWarning, FrameError

__all__ = ["Demonstration", "Provenance", "clean_samples"]


#: Most samples a resampled demonstration may have (about 1.3 GB of poses): a larger count is
#: a mistyped rate, refused before memory is allocated.
MAX_RESAMPLED = 10_000_000


@dataclass(frozen=True)
class Provenance:
    """Where a demonstration came from.

    Attributes
    ----------
    path : str
        Source file or rosbag2 directory ('' for in-memory data).
    topics : dict
        Role → topic name used, e.g. ``{"pose": "/tcp_pose", "wrench": "/ft"}``.
    time_base : str
        ``"header"`` (message header stamps), ``"log"`` (MCAP log time) or ``"file"``
        (timestamp column / ``--rate``).
    notes : tuple of str
        Human-readable notes made while reading (skipped channels, repairs).
    """

    path: str = ""
    topics: dict[str, str] = field(default_factory=dict)
    time_base: str = "file"
    notes: tuple[str, ...] = ()


@dataclass
class Demonstration:
    """One demonstration: timestamps, end-effector poses and optional signals.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Strictly increasing timestamps, seconds (first sample need not be 0).
    poses : ndarray, shape (N, 4, 4)
        End-effector poses ``ee2frame``, metres.
    wrench : ndarray, shape (N, 6), optional
        Force (N) and torque (N·m) ``[fx, fy, fz, tx, ty, tz]`` exerted by the environment on
        the end-effector, expressed in ``frame``.
    gripper : ndarray, shape (N,), optional
        Gripper opening (m, or the recording's joint unit).
    triggers : ndarray, shape (K,)
        Times (s) at which the binary trigger was pressed (rising edges).
    objects : dict of str → ndarray, shape (N, 4, 4)
        Object poses ``obj2frame`` sampled at ``t``.
    frame : str
        Name of the frame the poses are expressed in.
    has_orientation : bool
        False for position-only recordings (rotation parts are identity placeholders).
    source : Provenance
    """

    t: NDArray[np.float64]
    poses: NDArray[np.float64]
    wrench: NDArray[np.float64] | None = None
    gripper: NDArray[np.float64] | None = None
    triggers: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    objects: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    frame: str = "world"
    has_orientation: bool = True
    source: Provenance = field(default_factory=Provenance)

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=np.float64).reshape(-1)
        self.poses = se3.check_poses(self.poses, f"{self._where()}poses", batch=True)
        n = self.t.shape[0]
        if self.poses.shape[0] != n:
            raise DataError(
                f"{self._where()}{plural(self.poses.shape[0], 'pose')} for {plural(n, 'timestamp')}"
            )
        if n < 2:
            raise DataError(f"{self._where()}fewer than two samples ({n})")
        if not np.all(np.isfinite(self.t)):
            raise DataError(f"{self._where()}timestamps contain NaN or inf")
        if np.any(np.diff(self.t) <= 0):
            raise DataError(f"{self._where()}timestamps are not strictly increasing")
        if self.wrench is not None:
            self.wrench = np.asarray(self.wrench, dtype=np.float64)
            if self.wrench.shape != (n, 6):
                raise DataError(
                    f"{self._where()}wrench: expected ({n}, 6), got {self.wrench.shape}"
                )
        if self.gripper is not None:
            self.gripper = np.asarray(self.gripper, dtype=np.float64).reshape(-1)
            if self.gripper.shape != (n,):
                raise DataError(
                    f"{self._where()}gripper: expected ({n},), got {self.gripper.shape}"
                )
        self.triggers = np.asarray(self.triggers, dtype=np.float64).reshape(-1)
        objs = {}
        for name, P in self.objects.items():
            arr = se3.check_poses(P, f"{self._where()}object {name!r}")
            if arr.ndim == 2:
                arr = np.broadcast_to(arr, (n, 4, 4)).copy()
            if arr.shape != (n, 4, 4):
                raise DataError(
                    f"{self._where()}object {name!r}: expected ({n}, 4, 4), got {arr.shape}"
                )
            objs[name] = arr
        self.objects = objs

    def _where(self) -> str:
        src = getattr(self, "source", None)
        return f"{src.path}: " if src is not None and src.path else ""

    # ------------------------------------------------------------------ properties
    @property
    def n(self) -> int:
        """Number of samples N."""
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]``, seconds."""
        return float(self.t[-1] - self.t[0])

    @property
    def positions(self) -> NDArray[np.float64]:
        """End-effector positions ``(N, 3)``, metres."""
        return self.poses[:, :3, 3]

    @property
    def has_wrench(self) -> bool:
        return self.wrench is not None

    # ------------------------------------------------------------------ transforms
    def to_object_frame(self, obj: str | npt.ArrayLike, name: str | None = None) -> Demonstration:
        """Express the demonstration in an object's frame (object-centric; see docs/conventions.md).

        Parameters
        ----------
        obj : str or array_like, shape (4, 4) or (N, 4, 4)
            An object name from :attr:`objects`, or an explicit ``obj2frame`` pose.
        name : str, optional
            Name of the new frame (default: the object name, or ``"object"``).

        Returns
        -------
        Demonstration
            Poses ``ee2obj``, wrench rotated into the object frame, other objects ``x2obj``.
        """
        if isinstance(obj, str):
            if obj not in self.objects:
                known = ", ".join(sorted(self.objects)) or "none"
                raise FrameError(f"{self._where()}no object {obj!r} (known objects: {known})")
            obj2frame = self.objects[obj]
            new_name = name or obj
        else:
            obj2frame = se3.check_poses(obj, "object pose")
            new_name = name or "object"
        frame2obj = se3.inv(obj2frame)
        poses = se3.compose(self.poses, frame2obj)
        wrench = None
        if self.wrench is not None:
            R = np.broadcast_to(frame2obj[..., :3, :3], (self.n, 3, 3))
            wrench = np.concatenate(
                [
                    np.einsum("nij,nj->ni", R, self.wrench[:, :3]),
                    np.einsum("nij,nj->ni", R, self.wrench[:, 3:]),
                ],
                axis=1,
            )
        objects = {k: se3.compose(v, frame2obj) for k, v in self.objects.items()}
        return replace(self, poses=poses, wrench=wrench, objects=objects, frame=new_name)

    def slice(self, start: int, stop: int) -> Demonstration:
        """Samples ``start:stop`` (end exclusive) as a new demonstration."""
        if not 0 <= start < stop <= self.n or stop - start < 2:
            raise DataError(
                f"{self._where()}invalid slice [{start}, {stop}) of {plural(self.n, 'sample')}"
            )
        sl = np.s_[start:stop]
        t0, t1 = self.t[start], self.t[stop - 1]
        return replace(
            self,
            t=self.t[sl],
            poses=self.poses[sl],
            wrench=None if self.wrench is None else self.wrench[sl],
            gripper=None if self.gripper is None else self.gripper[sl],
            triggers=self.triggers[(self.triggers >= t0) & (self.triggers <= t1)],
            objects={k: v[sl] for k, v in self.objects.items()},
        )

    def resample(self, rate: float) -> Demonstration:
        """Resample to a uniform ``rate`` (Hz): linear for positions and signals, slerp for
        rotations. The first sample is kept; the last one at or before ``t[-1]``."""
        ok = isinstance(rate, (int, float, np.floating, np.integer)) and not isinstance(rate, bool)
        if not (ok and math.isfinite(rate) and rate > 0):
            raise DataError(f"resample: rate must be positive, got {rate}")
        n_new = self.duration * rate + 1
        if n_new > MAX_RESAMPLED:  # bounded before the arrays are allocated
            raise DataError(
                f"{self._where()}resampling {self.duration:.3g} s at {rate:g} Hz gives "
                f"{n_new:.3g} samples, more than {MAX_RESAMPLED:.0e}; choose a lower rate"
            )
        t_new = self.t[0] + np.arange(0.0, self.duration + 1e-9, 1.0 / rate)
        if t_new.shape[0] < 2:
            raise DataError(f"{self._where()}resampling at {rate} Hz leaves fewer than two samples")
        idx = np.clip(np.searchsorted(self.t, t_new, side="right") - 1, 0, self.n - 2)
        s = (t_new - self.t[idx]) / (self.t[idx + 1] - self.t[idx])
        s = np.clip(s, 0.0, 1.0)

        def lerp(x: NDArray[np.float64]) -> NDArray[np.float64]:
            shape = (-1,) + (1,) * (x.ndim - 1)
            return x[idx] + s.reshape(shape) * (x[idx + 1] - x[idx])

        return replace(
            self,
            t=t_new,
            poses=se3.interpolate(self.poses[idx], self.poses[idx + 1], s),
            wrench=None if self.wrench is None else lerp(self.wrench),
            gripper=None if self.gripper is None else lerp(self.gripper),
            objects={k: se3.interpolate(v[idx], v[idx + 1], s) for k, v in self.objects.items()},
        )

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary (used by ``sctlearn info``)."""
        return {
            "path": self.source.path,
            "n_poses": self.n,
            "duration_s": self.duration,
            "frame": self.frame,
            "has_orientation": self.has_orientation,
            "has_wrench": self.has_wrench,
            "has_gripper": self.gripper is not None,
            "n_triggers": int(self.triggers.shape[0]),
            "objects": sorted(self.objects),
            "topics": dict(self.source.topics),
        }


def clean_samples(
    t: npt.ArrayLike, where: str = ""
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Sort timestamps and drop duplicates, warning about each repair.

    Returns
    -------
    t_clean : ndarray, shape (M,)
    order : ndarray, shape (M,)
        Indices into the input selecting the kept samples in order.
    """
    t_arr = np.asarray(t, dtype=np.float64).reshape(-1)
    prefix = f"{where}: " if where else ""
    if not np.all(np.isfinite(t_arr)):
        bad = int(np.flatnonzero(~np.isfinite(t_arr))[0])
        raise DataError(f"{prefix}timestamp {bad} is NaN or inf")
    order = np.arange(t_arr.shape[0])
    if np.any(np.diff(t_arr) < 0):
        n_bad = int(np.sum(np.diff(t_arr) < 0))
        warnings.warn(
            f"{prefix}timestamps not sorted ({plural(n_bad, 'step')} backwards); sorted them",
            DataWarning,
            stacklevel=2,
        )
        order = np.argsort(t_arr, kind="stable")
    ts = t_arr[order]
    dup = np.concatenate([[False], np.diff(ts) == 0])
    if np.any(dup):
        warnings.warn(
            f"{prefix}{int(dup.sum())} duplicate timestamps; kept the first of each",
            DataWarning,
            stacklevel=2,
        )
        order = order[~dup]
        ts = ts[~dup]
    return ts, order
