"""Shared machinery of the built-in geometric models: parameter checks and the batched
``project`` / ``distance`` built on one broadcasting kernel per model."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.constraints._kernels import EPS
from sctlearn.constraints.base import ConstraintModel, check_projection
from sctlearn.errors import ModelError

Array = NDArray[np.float64]


# ------------------------------------------------------------------ parameter checks
def vec3(value: Any, name: str, model: str) -> Array:
    """A finite 3-vector, or :class:`ModelError` naming the model and parameter."""
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ModelError(f"{model}: {name} must be 3 numbers, got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ModelError(f"{model}: {name} must be 3 finite numbers, got {value!r}")
    return arr


def unit3(value: Any, name: str, model: str) -> Array:
    """A non-zero 3-vector, normalised."""
    arr = vec3(value, name, model)
    n = float(np.linalg.norm(arr))
    if n < EPS:
        raise ModelError(f"{model}: {name} must be a non-zero vector, got {value!r}")
    return arr / n


def scalar(value: Any, name: str, model: str, lo: float = 0.0, strict: bool = True) -> float:
    """A finite number > lo (or ≥ lo when ``strict`` is False)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{model}: {name} must be a number, got {value!r}") from None
    if not np.isfinite(x) or (x <= lo if strict else x < lo):
        op = ">" if strict else ">="
        raise ModelError(f"{model}: {name} must be finite and {op} {lo:g}, got {value!r}")
    return x


def quat_matrix(value: Any, name: str, model: str) -> Array:
    """Rotation matrix ``(3, 3)`` of a quaternion (x, y, z, w)."""
    try:
        q = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ModelError(f"{model}: {name} must be a quaternion [x, y, z, w]") from None
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
        raise ModelError(
            f"{model}: {name} must be a non-zero quaternion [x, y, z, w], got {value!r}"
        )
    return se3.matrices_from_quaternions(q)


def interval(value: Any, name: str, model: str) -> tuple[float, float]:
    """``[lo, hi]`` with lo ≤ hi (infinite ends allowed); ``None`` → (−inf, inf)."""
    if value is None:
        return -np.inf, np.inf
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ModelError(f"{model}: {name} must be [lo, hi], got {value!r}") from None
    if np.isnan(lo) or np.isnan(hi) or lo > hi:
        raise ModelError(f"{model}: {name} must be [lo, hi] with lo <= hi, got {value!r}")
    return lo, hi


def quat_list(R: Array) -> list[float]:
    return [float(v) for v in se3.quaternions_from_matrices(R)]


def jsonable_interval(lo: float, hi: float) -> list[float] | None:
    if np.isinf(lo) and np.isinf(hi):
        return None
    return [float(lo), float(hi)]


# ------------------------------------------------------------------------ base class
class GeometricModel(ConstraintModel):
    """A model whose projection is one broadcasting kernel ``_kernel(p, R, **arrays)``.

    Subclasses define :meth:`_arrays` (parameters as arrays for the kernel) and the static
    ``_kernel``; ``project`` and ``distance`` are then batched over any leading dimensions.
    ``distance`` is eq. 6.1 between a pose and its projection (α = :data:`sctlearn.se3.ALPHA`),
    so for orientation-free models it is the Euclidean distance of the projection step.
    """

    #: Names of the constructor keyword arguments stored as JSON ``params``.
    param_names: ClassVar[tuple[str, ...]] = ()
    #: Number of free scalar parameters of the geometry (used to break ranking ties).
    n_params: ClassVar[int] = 0

    # -- kernel interface (also used by sctlearn.fit on whole populations)
    def _arrays(self) -> dict[str, Any]:
        """Kernel keyword arguments; by default each of :attr:`param_names` as its attribute.

        Models that store a parameter under another name (a rotation matrix for a quaternion,
        ``lo``/``hi`` for a range) override this.
        """
        return {k: getattr(self, k) for k in self.param_names}

    @staticmethod
    def _kernel(p: Array, R: Array, **arrays: Any) -> tuple[Array, Array | None]:
        raise NotImplementedError  # pragma: no cover

    def _mode(self) -> dict[str, Any]:
        """Extra non-array kernel arguments (the projection mode of volumes)."""
        return {}

    # -- public API
    def project(self, H: npt.ArrayLike) -> NDArray[np.float64]:
        """Project poses ``(..., 4, 4)`` onto the model; returns the same shape.

        See ``docs/constraints.md`` for what each model does with position and orientation.
        """
        arr = se3.check_poses(H, "poses")
        arrays = self._arrays()
        p, R = arr[..., :3, 3], arr[..., :3, :3]
        p2, R2 = self._kernel(p, R, **arrays, **self._mode())
        out = arr.copy()
        out[..., :3, 3] = p2
        if R2 is not None:
            out[..., :3, :3] = R2
        return out

    def distance(self, H: npt.ArrayLike) -> NDArray[np.float64]:
        """Eq. 6.1 distance ``(...,)`` between each pose and its projection (metres)."""
        arr = se3.check_poses(H, "poses")
        return se3.dist(arr, self.project(arr), alpha=se3.ALPHA)

    def get_params(self) -> dict[str, Any]:
        return {k: self._param_value(k) for k in self.param_names}

    def _param_value(self, key: str) -> Any:
        """JSON value of parameter ``key``: a float for a scalar, a list of floats otherwise.

        Models override this for parameters stored under another form (quaternions, ranges)
        and defer to it for the rest.
        """
        v = getattr(self, key)
        return float(v) if np.ndim(v) == 0 else [float(x) for x in v]


class VolumeModel(GeometricModel):
    """A volume model (§6.2.2) with a ``projection`` of ``surface``, ``inside`` or ``outside``."""

    kind = "volume"
    dofs = (3, 3)

    def _set_projection(self, projection: str) -> None:
        self.projection = check_projection(projection, self.name)

    def _mode(self) -> dict[str, Any]:
        return {"mode": self.projection}
