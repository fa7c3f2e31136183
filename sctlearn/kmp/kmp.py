"""Kernelized Movement Primitives with via-points and null-space actions (thesis §7.2).

Notation (§7.2.1): reference inputs ``s_n``, means ``μ_n ∈ R^D``, covariances ``Σ_n``,
``N`` inputs; the block kernel ``k(s_i, s_j) I_D`` (kernel ⊗ identity);
``K = [k(s_i, s_j) I_D]`` (ND × ND); ``Σ = blockdiag(Σ_1 … Σ_N)``; for a query ``s*``,
``k* = [k(s*, s_1) I_D … k(s*, s_N) I_D]`` (D × ND) and ``k** = k(s*, s*) I_D``.

- Mean (eq. 7.1): ``E[ξ(s*)] = k* (K + λ1 Σ)⁻¹ μ``
- Covariance (eq. 7.2): ``Cov[ξ(s*)] = α (k** − k* (K + λ2 Σ)⁻¹ k*ᵀ)``

``λ2`` and ``α`` change only the covariance; ``λ1`` only the mean. Both systems are solved
through Cholesky factors computed once at fit time (never an explicit inverse): the mean
weights ``Ψμ`` with ``Ψ = (K + λ1 Σ)⁻¹``, and the covariance as ``α (k** − VᵀV)`` with
``V = L2⁻¹ k*ᵀ`` (``L2 L2ᵀ = K + λ2 Σ``; ``L2⁻¹`` by triangular substitution once per model,
then applied to ``k*ᵀ = kᵀ ⊗ I`` block-wise), batched over all queries.

Null-space actions (eq. 7.3, 7.6–7.8, :mod:`sctlearn.kmp.nullspace`) change only the mean and
are kept as data (``action_s_``, ``action_xi_``, ``action_decorrelated_``), so an adapted
model is saved and reloaded exactly.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.linalg import cho_factor, cho_solve, solve_triangular

from sctlearn.errors import DataError, FitError, ModelError
from sctlearn.kmp.kernels import check_kernel, kernel_matrix
from sctlearn.kmp.reference import (
    DEFAULT_N_COMPONENTS,
    DEFAULT_N_INPUTS,
    Reference,
    gmm_reference,
    regularize_covariances,
)

__all__ = ["KMP", "check_phase", "PHASE_TOLERANCE"]

#: Queries within this distance outside [0, 1] are clamped; farther ones are an error.
PHASE_TOLERANCE = 1e-9
#: Default via-point covariance, relative to the mean variance of the reference (§7.2.2).
VIA_POINT_RELATIVE_COV = 1e-6


def check_phase(s: npt.ArrayLike, name: str = "s_star") -> NDArray[np.float64]:
    """Validate phases: finite, 1-D, inside [0, 1].

    The phase of an aligned demonstration is in [0, 1] by construction (§7.3.1), so a query
    outside it is a caller's mistake and raises :class:`~sctlearn.errors.DataError` (values
    within :data:`PHASE_TOLERANCE` of the interval are clamped onto it; round-off).
    """
    a = np.asarray(s, dtype=np.float64)
    if a.ndim == 0:
        a = a[None]
    if a.ndim != 1:
        raise DataError(f"{name}: expected shape (M,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DataError(f"{name}: NaN or inf in the phase")
    if a.size and (a.min() < -PHASE_TOLERANCE or a.max() > 1.0 + PHASE_TOLERANCE):
        raise DataError(
            f"{name}: phase outside [0, 1] ({a.min():.6g}..{a.max():.6g}); queries are not clamped"
        )
    return np.clip(a, 0.0, 1.0)


def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"KMP {name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise ModelError(f"KMP {name} must be positive and finite, got {value!r}")
    return v


@dataclass(eq=False, repr=False)
class KMP:
    """Kernelized Movement Primitive (eq. 7.1–7.2) over a 1-D phase input.

    Parameters
    ----------
    kernel : {"matern52", "rbf"}
        Scalar kernel (:mod:`sctlearn.kmp.kernels`): RBF ``h² exp(−d²/2ℓ²)`` or Matérn
        ν = 5/2 ``h²(1 + √5d/ℓ + 5d²/3ℓ²) exp(−√5d/ℓ)``. Default Matérn (§7.4.1).
    length_scale : float
        ℓ, in phase units (default 0.2).
    h : float
        Kernel amplitude (default 1).
    lambda1 : float
        λ1 > 0, regularisation of the mean (eq. 7.1), default 0.25.
    lambda2 : float
        λ2 > 0, regularisation of the covariance (eq. 7.2), default 0.25.
    alpha : float
        α > 0, covariance scaling (eq. 7.2), default 0.75.

    Attributes
    ----------
    s_ : ndarray, shape (N,)
    mu_ : ndarray, shape (N, D)
    sigma_ : ndarray, shape (N, D, D)
        The reference (covariances regularised when needed).
    reference_ : Reference
    n_inputs_, n_dims_ : int
    action_s_ : ndarray, shape (P,)
    action_xi_ : ndarray, shape (P, D)
    action_decorrelated_ : ndarray of bool, shape (P,)
        Null-space actions applied so far (eq. 7.3 / 7.6; several: eq. 7.7 / 7.8).

    Examples
    --------
    >>> import numpy as np
    >>> from sctlearn.kmp import KMP
    >>> s = np.linspace(0, 1, 50)
    >>> mu = np.column_stack([s, np.sin(3 * s), np.zeros_like(s)])
    >>> sigma = np.tile(1e-4 * np.eye(3), (50, 1, 1))
    >>> mean, cov = KMP().fit_reference(s, mu, sigma).predict([0.0, 0.5, 1.0])
    >>> mean.shape, cov.shape
    ((3, 3), (3, 3, 3))
    """

    kernel: str = "matern52"
    length_scale: float = 0.2
    h: float = 1.0
    lambda1: float = 0.25
    lambda2: float = 0.25
    alpha: float = 0.75

    # ------------------------------------------------------------------ params
    def get_params(self) -> dict[str, Any]:
        """The constructor parameters as a dict (JSON-ready)."""
        out: dict[str, Any] = {"kernel": self.kernel}
        out.update({name: float(getattr(self, name)) for name in self._numeric_params()})
        return out

    def _numeric_params(self) -> list[str]:
        return [f.name for f in fields(self) if f.name != "kernel"]

    def _check_params(self) -> None:
        check_kernel(self.kernel)
        for name in self._numeric_params():
            _positive(name, getattr(self, name))

    def _k(self, a: npt.ArrayLike, b: npt.ArrayLike) -> NDArray[np.float64]:
        return kernel_matrix(a, b, self.kernel, float(self.length_scale), float(self.h))

    def _check_fitted(self) -> None:
        if not hasattr(self, "s_"):
            raise ModelError("KMP is not fitted: call fit() or fit_reference() first")

    # ------------------------------------------------------------------ fitting
    def fit_reference(self, s: npt.ArrayLike, mu: npt.ArrayLike, sigma: npt.ArrayLike) -> KMP:
        """Fit on a given reference distribution (bypassing the GMM).

        Parameters
        ----------
        s : array_like, shape (N,)
            Inputs (phase) in [0, 1].
        mu : array_like, shape (N, D)
        sigma : array_like, shape (N, D, D)
            Covariances; non-positive-definite ones are regularised with a
            :class:`~sctlearn.errors.DataWarning`.

        Returns
        -------
        KMP
            ``self``.
        """
        self._check_params()
        s_arr = check_phase(s, "s")
        mu_arr = np.asarray(mu, dtype=np.float64)
        if mu_arr.ndim == 1:
            mu_arr = mu_arr[:, None]
        n = s_arr.shape[0]
        if n < 2:
            raise FitError(f"a KMP needs at least 2 reference inputs, got {n}")
        if mu_arr.ndim != 2 or mu_arr.shape[0] != n:
            raise DataError(f"mu: expected shape ({n}, D), got {mu_arr.shape}")
        d = mu_arr.shape[1]
        sig = np.asarray(sigma, dtype=np.float64)
        if sig.shape != (n, d, d):
            raise DataError(f"sigma: expected shape ({n}, {d}, {d}), got {sig.shape}")
        if not np.all(np.isfinite(mu_arr)):
            raise DataError("mu: NaN or inf in the reference means")
        sig = regularize_covariances(sig, where="reference covariances")
        return self._set_reference(Reference(s_arr, mu_arr, sig))

    def fit(
        self,
        phases: Sequence[npt.ArrayLike],
        values: Sequence[npt.ArrayLike],
        *,
        n_components: int = DEFAULT_N_COMPONENTS,
        n_inputs: int = DEFAULT_N_INPUTS,
        random_state: int | None = 0,
    ) -> KMP:
        """Fit from aligned demonstrations through GMM/GMR (Algorithm 4, step 2).

        Parameters
        ----------
        phases : sequence of array_like, shape (N_h,)
            Per demonstration, the DTW phase of each sample in [0, 1]
            (:func:`sctlearn.segment.align.align`).
        values : sequence of array_like, shape (N_h, D)
            Per demonstration, the outputs (e.g. positions, metres).
        n_components, n_inputs, random_state
            See :func:`sctlearn.kmp.reference.gmm_reference`.

        Returns
        -------
        KMP
            ``self``.
        """
        self._check_params()
        ref = gmm_reference(
            phases,
            values,
            n_components=n_components,
            n_inputs=n_inputs,
            random_state=random_state,
        )
        return self._set_reference(ref)

    def _set_reference(self, ref: Reference) -> KMP:
        self.reference_ = ref
        self.s_ = ref.s
        self.mu_ = ref.mu
        self.sigma_ = ref.sigma
        self.n_inputs_, self.n_dims_ = ref.mu.shape
        n, d = self.n_inputs_, self.n_dims_
        kk = np.kron(self._k(ref.s, ref.s), np.eye(d))
        blk = np.zeros((n * d, n * d))
        for i in range(n):
            blk[i * d : (i + 1) * d, i * d : (i + 1) * d] = ref.sigma[i]
        try:
            self._chol1 = cho_factor(kk + float(self.lambda1) * blk, lower=True)
            self._chol2 = np.linalg.cholesky(kk + float(self.lambda2) * blk)
        except np.linalg.LinAlgError:
            raise FitError(
                "K + λΣ is not positive definite (duplicate inputs with tiny covariances?)"
            ) from None
        #: Ψ μ of eq. 7.1 / 7.3, shape (N, D)
        self.weights_ = cho_solve(self._chol1, ref.mu.reshape(-1)).reshape(n, d)
        self.action_s_ = np.zeros(0)
        self.action_xi_ = np.zeros((0, d))
        self.action_decorrelated_ = np.zeros(0, dtype=bool)
        self._correction = np.zeros((n, d))
        return self

    def solve_psi(self, b: npt.ArrayLike) -> NDArray[np.float64]:
        """``Ψ b`` with ``Ψ = (K + λ1 Σ)⁻¹`` through the stored Cholesky factor (O(N²D²))."""
        self._check_fitted()
        return cho_solve(self._chol1, np.asarray(b, dtype=np.float64), check_finite=False)

    # ------------------------------------------------------------------ prediction
    def predict_mean(self, s_star: npt.ArrayLike) -> NDArray[np.float64]:
        """Mean ``E[ξ(s*)]`` (eq. 7.1, with the null-space actions of eq. 7.3/7.6–7.8).

        Parameters
        ----------
        s_star : array_like, shape (M,)
            Phases in [0, 1] (outside: :class:`~sctlearn.errors.DataError`).

        Returns
        -------
        ndarray, shape (M, D)
        """
        self._check_fitted()
        q = check_phase(s_star)
        mean = self._k(q, self.s_) @ (self.weights_ - self._correction)
        if self.action_s_.size:
            mean += self._k(q, self.action_s_) @ self.action_xi_
        return mean

    def predict_cov(self, s_star: npt.ArrayLike) -> NDArray[np.float64]:
        """Covariance ``α (k** − k* (K + λ2 Σ)⁻¹ k*ᵀ)`` (eq. 7.2), shape (M, D, D)."""
        self._check_fitted()
        q = check_phase(s_star)
        n, d, m = self.n_inputs_, self.n_dims_, q.shape[0]
        kq = self._k(q, self.s_)  # (M, N)
        kss = self._k(q[:1], q[:1])[0, 0] if m else 0.0  # stationary kernel: k(s, s) = h²
        if getattr(self, "_chol2_inv", None) is None:
            # L2⁻¹ by triangular substitution, once per model; V = L2⁻¹ k*ᵀ then exploits
            # k*ᵀ = kᵀ ⊗ I: column (m, a) of k*ᵀ is k(s_n, s*_m) at rows (n, a)
            self._chol2_inv = solve_triangular(
                self._chol2, np.eye(n * d), lower=True, check_finite=False
            ).reshape(n * d, n, d)
        linv = self._chol2_inv
        out = np.empty((m, d, d))
        eye = np.eye(d)
        chunk = 2048
        for a in range(0, m, chunk):
            kc = kq[a : a + chunk]
            # v[m, a, r] = Σ_n L2⁻¹[r, (n, a)] k(s*_m, s_n)
            v = np.stack([kc @ linv[:, :, j].T for j in range(d)], axis=1)  # (c, D, ND)
            out[a : a + kc.shape[0]] = kss * eye - v @ np.swapaxes(v, 1, 2)
        return float(self.alpha) * out

    def predict(self, s_star: npt.ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean (eq. 7.1/7.3) and covariance (eq. 7.2) at the queries.

        Parameters
        ----------
        s_star : array_like, shape (M,)
            Phases in [0, 1]; a query outside raises :class:`~sctlearn.errors.DataError`.

        Returns
        -------
        mean : ndarray, shape (M, D)
        cov : ndarray, shape (M, D, D)
        """
        return self.predict_mean(s_star), self.predict_cov(s_star)

    # ------------------------------------------------------------------ adaptation
    def with_via_points(
        self,
        s_bar: npt.ArrayLike,
        mu_bar: npt.ArrayLike,
        sigma_bar: npt.ArrayLike | None = None,
        *,
        mode: str = "extend",
    ) -> KMP:
        """A new KMP whose mean passes through via-points (§7.2.2).

        Parameters
        ----------
        s_bar : array_like, shape (P,)
            Phases of the via-points.
        mu_bar : array_like, shape (P, D)
            Desired values.
        sigma_bar : array_like, shape (P, D, D) or (D, D), optional
            Their covariances (small: the smaller, the closer the mean passes). Default
            ``1e-6 ·`` the mean variance of the reference times identity.
        mode : {"extend", "replace"}
            ``extend`` appends the via-points to the reference; ``replace`` substitutes the
            reference point of closest phase (one per via-point).

        Returns
        -------
        KMP
            A refitted copy (``O((N D)³)``); null-space actions are carried over.
        """
        self._check_fitted()
        sb = check_phase(s_bar, "s_bar")
        p, d = sb.shape[0], self.n_dims_
        mb = np.asarray(mu_bar, dtype=np.float64).reshape(p, d)
        if sigma_bar is None:
            scale = float(np.mean(np.trace(self.sigma_, axis1=1, axis2=2))) / d
            sg = np.tile(VIA_POINT_RELATIVE_COV * scale * np.eye(d), (p, 1, 1))
        else:
            sg = np.asarray(sigma_bar, dtype=np.float64)
            sg = np.broadcast_to(sg, (p, d, d)).copy()
        s, mu, sig = self.s_.copy(), self.mu_.copy(), self.sigma_.copy()
        if mode == "extend":
            s, mu, sig = np.concatenate([s, sb]), np.vstack([mu, mb]), np.concatenate([sig, sg])
        elif mode == "replace":
            idx = np.argmin(np.abs(s[None, :] - sb[:, None]), axis=1)
            s[idx], mu[idx], sig[idx] = sb, mb, sg
        else:
            raise ModelError(f"unknown via-point mode {mode!r} (extend or replace)")
        new = type(self)(**self.get_params()).fit_reference(s, mu, sig)
        if self.action_s_.size:
            new.add_actions(self.action_s_, self.action_xi_, decorrelate=self.action_decorrelated_)
        return new

    def add_actions(
        self,
        s_hat: npt.ArrayLike,
        xi_hat: npt.ArrayLike,
        *,
        decorrelate: bool | npt.ArrayLike = True,
    ) -> KMP:
        """Apply null-space actions in place (eq. 7.3; decorrelated eq. 7.6; several 7.7/7.8).

        Parameters
        ----------
        s_hat : array_like, shape (P,)
            Phases ŝ_i where the modulations apply.
        xi_hat : array_like, shape (P, D)
            Modulations ξ̂_i (output units). NaN/inf are an error here; the interactive
            :class:`~sctlearn.kmp.nullspace.Adaptation` drops them with a warning.
        decorrelate : bool or array_like of bool, shape (P,)
            True: eq. 7.6/7.8 (an action on one DoF moves only that DoF); False: the original
            NS-KMP of eq. 7.3/7.7.

        Returns
        -------
        KMP
            ``self``. The covariance is unchanged.
        """
        from sctlearn.kmp.nullspace import action_correction

        self._check_fitted()
        sh = check_phase(s_hat, "s_hat")
        p, d = sh.shape[0], self.n_dims_
        xi = np.asarray(xi_hat, dtype=np.float64)
        if xi.shape != (p, d):
            raise DataError(f"xi_hat: expected shape ({p}, {d}), got {xi.shape}")
        if not np.all(np.isfinite(xi)):
            raise DataError("xi_hat: NaN or inf in the null-space action")
        dec = np.broadcast_to(np.asarray(decorrelate, dtype=bool), (p,)).copy()
        self._correction = self._correction + action_correction(self, sh, xi, dec)
        # the mean is linear in ξ̂: an action at the phase (and of the kind) of an earlier one
        # is merged into it, so repeated commands at one ŝ do not grow the action list
        new = np.ones(p, dtype=bool)
        for i in range(p):
            same = np.flatnonzero(
                (np.abs(self.action_s_ - sh[i]) <= 1e-12) & (self.action_decorrelated_ == dec[i])
            )
            if same.size:
                self.action_xi_[same[0]] += xi[i]
                new[i] = False
        self.action_s_ = np.concatenate([self.action_s_, sh[new]])
        self.action_xi_ = np.vstack([self.action_xi_, xi[new]])
        self.action_decorrelated_ = np.concatenate([self.action_decorrelated_, dec[new]])
        return self

    def mean_from_kernels(
        self, k_ref: NDArray[np.float64], k_act: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Mean from precomputed kernels ``k(s*, s_n)`` (M, N) and ``k(s*, ŝ_i)`` (M, P).

        For callers that query the same phases repeatedly (the generalized cylinder after
        every adaptation step): ``k_ref`` does not change with null-space actions.
        """
        mean = k_ref @ (self.weights_ - self._correction)
        if self.action_s_.size:
            mean += k_act @ self.action_xi_
        return mean

    def without_actions(self) -> KMP:
        """A copy with every null-space action removed (the model as learned)."""
        new = self.copy()
        d = new.n_dims_
        new.action_s_ = np.zeros(0)
        new.action_xi_ = np.zeros((0, d))
        new.action_decorrelated_ = np.zeros(0, dtype=bool)
        new._correction = np.zeros_like(new.weights_)
        return new

    def copy(self) -> KMP:
        """An independent copy (factors are shared read-only)."""
        new = copy.copy(self)
        for name in ("action_s_", "action_xi_", "action_decorrelated_", "_correction"):
            if hasattr(self, name):
                setattr(new, name, getattr(self, name).copy())
        return new

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"KMP({args})"
