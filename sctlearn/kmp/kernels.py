"""Scalar kernels of the KMP (thesis §7.2.1, eq. 7.1–7.2).

The KMP treats a D-dimensional output with the kernel ``k(s_i, s_j) I_D`` (kernel ⊗ identity),
so only the scalar kernel on the inputs is needed. With ``d = ‖s_i − s_j‖``:

- RBF: ``k(d) = h² exp(−d² / (2 ℓ²))``
- Matérn ν = 5/2: ``k(d) = h² (1 + √5 d/ℓ + 5 d²/(3 ℓ²)) exp(−√5 d/ℓ)``

Kernels are looked up by name in :data:`KERNELS` (a registry, not name matching).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn.errors import ModelError

__all__ = ["KERNELS", "rbf", "matern52", "kernel_matrix", "check_kernel"]

_SQRT5 = float(np.sqrt(5.0))


def rbf(d: NDArray[np.float64], length_scale: float, h: float) -> NDArray[np.float64]:
    """Squared-exponential kernel ``h² exp(−d²/2ℓ²)`` of distances ``d`` (any shape)."""
    return (h * h) * np.exp(-0.5 * (d / length_scale) ** 2)


def matern52(d: NDArray[np.float64], length_scale: float, h: float) -> NDArray[np.float64]:
    """Matérn ν = 5/2 kernel ``h²(1 + √5d/ℓ + 5d²/3ℓ²) exp(−√5d/ℓ)`` of distances ``d``."""
    r = _SQRT5 * np.abs(d) / length_scale
    return (h * h) * (1.0 + r + r * r / 3.0) * np.exp(-r)


#: Kernel registry: name → ``f(distances, length_scale, h)``.
KERNELS: dict[str, Callable[[NDArray[np.float64], float, float], NDArray[np.float64]]] = {
    "rbf": rbf,
    "matern52": matern52,
}


def check_kernel(name: str) -> str:
    """Return ``name`` if it is a registered kernel, else raise :class:`ModelError`."""
    if not isinstance(name, str) or name not in KERNELS:
        raise ModelError(f"unknown KMP kernel {name!r} (one of {', '.join(sorted(KERNELS))})")
    return name


def kernel_matrix(
    a: npt.ArrayLike, b: npt.ArrayLike, kernel: str, length_scale: float, h: float
) -> NDArray[np.float64]:
    """Scalar kernel matrix between two sets of inputs.

    Parameters
    ----------
    a : array_like, shape (M,) or (M, I)
    b : array_like, shape (N,) or (N, I)
    kernel : {"rbf", "matern52"}
    length_scale, h : float

    Returns
    -------
    ndarray, shape (M, N)
        ``k(a_m, b_n)``.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim == 1:
        d = np.abs(a[:, None] - b[None, :])
    else:
        d = np.sqrt(np.maximum(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1), 0.0))
    return KERNELS[check_kernel(kernel)](d, float(length_scale), float(h))
