"""Feature frames of the compiled skill parts (Algorithms 1 and 2): a frame F evaluated on
the current end-effector pose, re-attaching E after F moved, and a clamped linear ramp.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.sct._fast import inv1
from sctlearn.sct.frames import FrameContext, FrameSpec


def _interp(x: float, xs: tuple[float, float], ys: tuple[float, float]) -> float:
    x0, x1 = xs
    if x1 <= x0:
        return ys[1] if x >= x1 else ys[0]
    s = min(1.0, max(0.0, (x - x0) / (x1 - x0)))
    return ys[0] + s * (ys[1] - ys[0])


class _Feature:
    """Feature frame F of Algorithms 1 and 2 on the current pose (identity shortcut for EE)."""

    def __init__(self, spec: FrameSpec, ctx: FrameContext) -> None:
        self.spec = spec
        self.ctx = ctx
        self.simple = spec.is_simple_ee()

    def of(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.simple:
            return H
        return self.ctx.pose(self.spec, H)

    def of_batch(self, H: NDArray[np.float64]) -> NDArray[np.float64]:
        """F for K poses ``H`` (K, 4, 4) → (K, 4, 4); ``H`` itself for the plain ``EE``."""
        if self.simple:
            return H
        return np.broadcast_to(self.ctx.pose_batch(self.spec, H), H.shape)


def _reattach(
    H: NDArray[np.float64], F: NDArray[np.float64], F_new: NDArray[np.float64]
) -> NDArray[np.float64]:
    """E after moving its feature frame from F to F_new: ``F_new · (F⁻¹ · E)``."""
    if F is H:
        return F_new
    return F_new @ (inv1(F) @ H)


def _reattach_batch(
    H: NDArray[np.float64], F: NDArray[np.float64], F_new: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Batched :func:`_reattach` over poses (K, 4, 4)."""
    if F is H:
        return F_new
    return F_new @ (se3.inv(F) @ H)


def _interp_batch(
    x: NDArray[np.float64], xs: tuple[float, float], ys: tuple[float, float]
) -> NDArray[np.float64]:
    """Batched :func:`_interp` over values (K,)."""
    x0, x1 = xs
    if x1 <= x0:
        return np.where(x >= x1, ys[1], ys[0])
    s = np.clip((x - x0) / (x1 - x0), 0.0, 1.0)
    return ys[0] + s * (ys[1] - ys[0])
