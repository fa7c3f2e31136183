"""Reference trajectory distribution {s_n, μ_n, Σ_n} from demonstrations (thesis §7.2.1,
§7.3.1, Algorithm 4 step 2).

DTW-aligned demonstrations of one segment give pairs (s, ξ) with the phase ``s ∈ [0, 1]``
(``sctlearn.segment.align``); a Gaussian mixture over (s, ξ) (scikit-learn) is conditioned on
``s`` by Gaussian mixture regression (GMR) at ``N`` evenly spaced phases. Defaults N = 100 and
two components, as in §7.4.1.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from sklearn.mixture import GaussianMixture

from sctlearn.errors import DataError, DataWarning, FitError

__all__ = [
    "Reference",
    "gmm_reference",
    "gmr",
    "regularize_covariances",
    "check_demos",
    "DEFAULT_N_INPUTS",
    "DEFAULT_N_COMPONENTS",
]

log = logging.getLogger(__name__)

#: Number of GMR inputs N (§7.4.1).
DEFAULT_N_INPUTS = 100
#: Number of GMM components (§7.4.1).
DEFAULT_N_COMPONENTS = 2
#: Relative eigenvalue floor of a covariance (times the mean variance of the reference).
COV_FLOOR = 1e-6
#: A demonstration farther from the GMR mean than this many times the median of the others
#: is reported as probably showing another task ...
OTHER_TASK_FACTOR = 4.0
#: ... if it is also this fraction of the motion's size (the bounding-box diagonal of the GMR
#: mean) away: demonstrations of one task that agree to millimetres and start a few
#: centimetres apart are not another task.
OTHER_TASK_EXTENT = 0.25


@dataclass(frozen=True)
class Reference:
    """A reference trajectory distribution.

    Attributes
    ----------
    s : ndarray, shape (N,)
        Inputs (phase), increasing, in [0, 1].
    mu : ndarray, shape (N, D)
        Means, units of the outputs (metres for positions).
    sigma : ndarray, shape (N, D, D)
        Covariances, symmetric positive definite.
    n_components : int
        GMM components (0 for a reference given directly).
    n_demos : int
        Demonstrations it was computed from (0 for a reference given directly).
    """

    s: NDArray[np.float64]
    mu: NDArray[np.float64]
    sigma: NDArray[np.float64]
    n_components: int = 0
    n_demos: int = 0


def regularize_covariances(
    sigma: npt.ArrayLike, *, floor: float = COV_FLOOR, where: str = "sigma"
) -> NDArray[np.float64]:
    """Symmetrise covariances and lift eigenvalues below a floor (with a warning).

    Parameters
    ----------
    sigma : array_like, shape (N, D, D)
    floor : float
        Relative floor: eigenvalues below ``floor · mean(trace Σ_n / D)`` are raised to it.
    where : str
        Name used in messages.

    Returns
    -------
    ndarray, shape (N, D, D)
        Symmetric positive definite covariances (unchanged when they already were).

    Warns
    -----
    DataWarning
        When at least one covariance was singular or not positive definite.
    """
    sig = np.array(sigma, dtype=np.float64)
    if not np.all(np.isfinite(sig)):
        raise DataError(f"{where}: covariances contain NaN or inf")
    sig = 0.5 * (sig + np.swapaxes(sig, -1, -2))
    d = sig.shape[-1]
    w, v = np.linalg.eigh(sig)
    scale = float(np.mean(np.trace(sig, axis1=-2, axis2=-1))) / d
    tol = floor * scale if scale > 0 else floor
    bad = w.min(axis=-1) < tol
    if np.any(bad):
        warnings.warn(
            f"{where}: {int(bad.sum())} of {sig.shape[0]} covariances are singular or not "
            f"positive definite; eigenvalues below {tol:.3g} raised to it",
            DataWarning,
            stacklevel=2,
        )
        w = np.maximum(w, tol)
        fixed = np.einsum("nij,nj,nkj->nik", v, w, v)
        sig = np.where(bad[:, None, None], fixed, sig)
    return sig


def check_demos(
    phases: Sequence[npt.ArrayLike], values: Sequence[npt.ArrayLike]
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """Validate per-demo phases ``(N_h,)`` in [0, 1] and values ``(N_h, D)``; return arrays."""
    if len(phases) != len(values):
        raise DataError(f"{len(phases)} phase arrays for {len(values)} demonstrations")
    ps: list[NDArray[np.float64]] = []
    vs: list[NDArray[np.float64]] = []
    dim = None
    for h, (s, x) in enumerate(zip(phases, values, strict=True)):
        s = np.asarray(s, dtype=np.float64).reshape(-1)
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[0] != s.shape[0]:
            raise DataError(
                f"demonstration {h}: values of shape {x.shape} for {s.shape[0]} phases "
                "(expected (N_h, D))"
            )
        if dim is None:
            dim = x.shape[1]
        elif x.shape[1] != dim:
            raise DataError(f"demonstration {h}: {x.shape[1]} output dimensions, expected {dim}")
        if s.shape[0] < 2:
            raise DataError(f"demonstration {h}: {s.shape[0]} samples (need at least 2)")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(x))):
            raise DataError(f"demonstration {h}: NaN or inf in phase or values")
        if s.min() < -1e-9 or s.max() > 1 + 1e-9:
            raise DataError(
                f"demonstration {h}: phase outside [0, 1] ({s.min():.3g}..{s.max():.3g})"
            )
        ps.append(np.clip(s, 0.0, 1.0))
        vs.append(x)
    return ps, vs


def gmr(gmm: GaussianMixture, s: npt.ArrayLike) -> tuple[NDArray[np.float64], ...]:
    """Gaussian mixture regression of ξ given the first (input) dimension of ``gmm``.

    Parameters
    ----------
    gmm : GaussianMixture
        Fitted over (s, ξ), ``covariance_type="full"``.
    s : array_like, shape (N,)

    Returns
    -------
    mu : ndarray, shape (N, D)
    sigma : ndarray, shape (N, D, D)
        Mixture of the conditionals: ``Σ h_k (Σ_k + μ_k μ_kᵀ) − μ μᵀ``.
    """
    s = np.asarray(s, dtype=np.float64).reshape(-1)
    m, c, pi = gmm.means_, gmm.covariances_, gmm.weights_
    ms, mx = m[:, 0], m[:, 1:]
    css, cxs, cxx = c[:, 0, 0], c[:, 1:, 0], c[:, 1:, 1:]
    # responsibilities h_k(s) ∝ π_k N(s | μ_s,k, σ²_s,k), in log space for stability
    logp = np.log(pi)[None] - 0.5 * (
        np.log(2 * np.pi * css)[None] + (s[:, None] - ms[None]) ** 2 / css[None]
    )
    logp -= logp.max(axis=1, keepdims=True)
    resp = np.exp(logp)
    resp /= resp.sum(axis=1, keepdims=True)
    gain = cxs / css[:, None]  # (K, D)
    mu_k = mx[None] + (s[:, None, None] - ms[None, :, None]) * gain[None]  # (N, K, D)
    sig_k = cxx - np.einsum("ki,kj->kij", gain, cxs)  # (K, D, D)
    mu = np.einsum("nk,nkd->nd", resp, mu_k)
    second = np.einsum("nk,kij->nij", resp, sig_k) + np.einsum("nk,nki,nkj->nij", resp, mu_k, mu_k)
    sigma = second - np.einsum("ni,nj->nij", mu, mu)
    return mu, sigma


def gmm_reference(
    phases: Sequence[npt.ArrayLike],
    values: Sequence[npt.ArrayLike],
    *,
    n_components: int = DEFAULT_N_COMPONENTS,
    n_inputs: int = DEFAULT_N_INPUTS,
    random_state: int | None = 0,
    reg_covar: float = 1e-8,
) -> Reference:
    """Reference distribution from aligned demonstrations by GMM + GMR (Algorithm 4, step 2).

    Parameters
    ----------
    phases : sequence of array_like, shape (N_h,)
        Per demonstration, the DTW-aligned phase of each sample, in [0, 1].
    values : sequence of array_like, shape (N_h, D)
        Per demonstration, the outputs (e.g. positions in the object frame, metres).
    n_components : int
        GMM components K (default 2, §7.4.1). Needs at least K demonstrations.
    n_inputs : int
        Number N of evenly spaced phases the GMR is evaluated at (default 100).
    random_state : int or None
        Seed of the GMM initialisation.
    reg_covar : float
        Added to the GMM covariance diagonals (scikit-learn's ``reg_covar``).

    Returns
    -------
    Reference

    Raises
    ------
    FitError
        Fewer demonstrations than components, or fewer than 2 inputs.
    DataError
        Bad shapes, NaN/inf, phases outside [0, 1].

    Warns
    -----
    DataWarning
        A demonstration far from the others (another task mixed in?), or GMR covariances that
        had to be regularised.
    """
    ps, vs = check_demos(phases, values)
    h = len(ps)
    if not isinstance(n_components, (int, np.integer)) or n_components < 1:
        raise FitError(f"n_components must be a positive integer, got {n_components!r}")
    if h < n_components:
        raise FitError(
            f"{h} demonstration{'s' if h != 1 else ''} for {n_components} GMM components: "
            "need at least as many demonstrations as components"
        )
    if not isinstance(n_inputs, (int, np.integer)) or n_inputs < 2:
        raise FitError(f"n_inputs must be an integer >= 2, got {n_inputs!r}")
    data = np.concatenate([np.column_stack([s, x]) for s, x in zip(ps, vs, strict=True)])
    gmm = GaussianMixture(
        n_components=int(n_components),
        covariance_type="full",
        reg_covar=reg_covar,
        random_state=random_state,
        n_init=1,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sklearn ConvergenceWarning: the GMR is checked below
        gmm.fit(data)
    s_ref = np.linspace(0.0, 1.0, int(n_inputs))
    mu, sigma = gmr(gmm, s_ref)
    sigma = regularize_covariances(sigma, where="GMR covariances")
    _warn_other_task(ps, vs, gmm)
    return Reference(s_ref, mu, sigma, int(n_components), h)


def _warn_other_task(
    ps: list[NDArray[np.float64]], vs: list[NDArray[np.float64]], gmm: GaussianMixture
) -> None:
    """Warn about a demonstration much farther from the GMR mean than the others, and far on
    the scale of the motion itself."""
    h = len(ps)
    if h < 3:
        return
    dist = np.empty(h)
    for i, (s, x) in enumerate(zip(ps, vs, strict=True)):
        mu, _ = gmr(gmm, s)
        dist[i] = float(np.sqrt(np.mean(np.sum((x - mu) ** 2, axis=1))))
    path, _ = gmr(gmm, np.linspace(0.0, 1.0, 50))
    size = float(np.linalg.norm(path.max(axis=0) - path.min(axis=0)))
    for i in range(h):
        others = np.median(np.delete(dist, i))
        if dist[i] > OTHER_TASK_FACTOR * max(others, 1e-12) and dist[i] > OTHER_TASK_EXTENT * size:
            warnings.warn(
                f"demonstration {i} is {dist[i] / max(others, 1e-12):.1f}x farther from the "
                f"mean than the others (RMS {dist[i]:.3g}): another task mixed in?",
                DataWarning,
                stacklevel=3,
            )
