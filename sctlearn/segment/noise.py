"""Noise levels of recorded signals, for thresholds that scale with the data (§6.3.2).

Every detection threshold of the segmentation is a multiple of a noise level estimated from
the demonstration itself, not a constant tuned on one data set:

* :func:`white_noise_std` — standard deviation of the white measurement noise of a sampled
  signal, from the median absolute second difference (a smooth motion has second
  differences far below the noise at 50–1000 Hz, and the median ignores the few samples
  where the signal really jumps);
* :func:`smoothed_noise_std` — what is left of that noise after the Gaussian smoothing the
  detectors apply (``σ · ‖g‖₂``, ``g`` the normalised kernel).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

__all__ = [
    "white_noise_std",
    "smoothed_noise_std",
    "derivative_gain",
    "sigma_samples",
    "smooth",
]

#: MAD → standard deviation for Gaussian noise.
_MAD = 1.4826


def sigma_samples(t: NDArray[np.float64], seconds: float) -> float:
    """A time scale (s) in samples of the (median) sampling interval of ``t``."""
    if t.shape[0] < 2:
        return 0.0
    dt = float(np.median(np.diff(t)))
    return max(seconds / dt, 0.0) if dt > 0 else 0.0


def smooth(x: NDArray[np.float64], sig: float) -> NDArray[np.float64]:
    """Gaussian smoothing along axis 0 with ``sig`` samples (none when ``sig`` is 0)."""
    return gaussian_filter1d(x, sig, axis=0, mode="nearest") if sig > 0 else x


def white_noise_std(x: NDArray[np.float64]) -> NDArray[np.float64] | float:
    """Standard deviation of the white noise of ``x`` (per column), from second differences.

    Parameters
    ----------
    x : ndarray, shape (N,) or (N, D)

    Returns
    -------
    float or ndarray, shape (D,)
        ``1.4826 · median |Δ²x| / √6`` (for white noise of variance σ², ``Var Δ²x = 6σ²``).
        0 for fewer than 3 samples.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.shape[0] < 3:
        return 0.0 if x.ndim == 1 else np.zeros(x.shape[1])
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    out = _MAD * np.median(np.abs(d2), axis=0) / np.sqrt(6.0)
    return float(out) if x.ndim == 1 else out


def smoothed_noise_std(sigma: float, sig: float) -> float:
    """Noise left of white noise ``sigma`` after Gaussian smoothing with ``sig`` samples."""
    if sig <= 0:
        return float(sigma)
    r = int(np.ceil(4 * sig))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sig) ** 2)
    k /= k.sum()
    return float(sigma * np.sqrt(np.sum(k**2)))


def derivative_gain(sig: float, dt: float) -> float:
    """``‖k‖₂`` (1/s) of the kernel "Gaussian smoothing with ``sig`` samples, then central
    difference with step ``dt``": white noise ``σ`` becomes a derivative noise ``σ · ‖k‖₂``."""
    r = int(np.ceil(4 * max(sig, 1.0))) + 2
    imp = np.zeros(2 * r + 1)
    imp[r] = 1.0
    g = np.gradient(smooth(imp, sig), dt)
    return float(np.sqrt(np.sum(g**2)))
