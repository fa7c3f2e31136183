"""Orientation from position: a KMP sampled on a grid and queried through a k-d tree (§7.4.5).

Orientations are expressed as rotation vectors about their mean, ``r = log(R̄ᵀ R)``
(exponential map), so the output is a vector space near the demonstrations. A GMM over
(position, r) is conditioned on the position (GMR, multivariate input) at ``N`` reference
positions, a KMP with a kernel on Euclidean distances (metres) is fitted on that reference, and
its mean is sampled every ``step`` (5 mm) over the demonstrations' bounding box. At run time
the orientation of a position is the sample of the nearest grid point (``scipy.spatial``
k-d tree): ``R = R̄ exp(r)``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.linalg import cho_factor, cho_solve
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation
from sklearn.mixture import GaussianMixture

from sctlearn.errors import DataError, FitError, ModelError
from sctlearn.kmp.kernels import check_kernel, kernel_matrix
from sctlearn.kmp.reference import regularize_covariances

__all__ = ["OrientationMap", "gmr_multi"]


def gmr_multi(
    gmm: GaussianMixture, x: NDArray[np.float64], n_in: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """GMR of the last dimensions given the first ``n_in`` ones.

    Parameters
    ----------
    gmm : GaussianMixture
        Full covariances over (x, y).
    x : ndarray, shape (M, I)
    n_in : int
        I.

    Returns
    -------
    mu : ndarray, shape (M, O)
    sigma : ndarray, shape (M, O, O)
    """
    m, c, pi = gmm.means_, gmm.covariances_, gmm.weights_
    mx, my = m[:, :n_in], m[:, n_in:]
    cxx, cyx, cyy = c[:, :n_in, :n_in], c[:, n_in:, :n_in], c[:, n_in:, n_in:]
    cxx_inv = np.linalg.inv(cxx)  # K small I × I blocks of the mixture
    d = x[:, None, :] - mx[None]  # (M, K, I)
    maha = np.einsum("mki,kij,mkj->mk", d, cxx_inv, d)
    logdet = np.linalg.slogdet(cxx)[1]
    logp = np.log(pi)[None] - 0.5 * (maha + logdet[None])
    logp -= logp.max(axis=1, keepdims=True)
    h = np.exp(logp)
    h /= h.sum(axis=1, keepdims=True)
    gain = cyx @ cxx_inv  # (K, O, I)
    mu_k = my[None] + np.einsum("koi,mki->mko", gain, d)
    sig_k = cyy - gain @ np.swapaxes(cyx, 1, 2)
    mu = np.einsum("mk,mko->mo", h, mu_k)
    second = np.einsum("mk,kij->mij", h, sig_k) + np.einsum("mk,mki,mkj->mij", h, mu_k, mu_k)
    return mu, second - np.einsum("mi,mj->mij", mu, mu)


@dataclass(eq=False)
class OrientationMap:
    """Position → orientation map learned from demonstrations (§7.4.5).

    Parameters
    ----------
    step : float
        Grid spacing (m), default 0.005.
    kernel : {"matern52", "rbf"}
    length_scale : float
        Kernel length scale on positions (m), default 0.05.
    lambda1 : float
        Mean regularisation of the KMP (eq. 7.1).
    n_components : int
        GMM components over (position, rotation vector).
    n_inputs : int
        Reference positions N (subsampled from the demonstrations).
    margin : float
        Extra border around the bounding box (m).
    max_grid : int
        Largest number of grid points allowed (memory guard).
    random_state : int or None

    Attributes
    ----------
    mean_rotation_ : ndarray, shape (3, 3)
    grid_ : ndarray, shape (G, 3)
    rotvecs_ : ndarray, shape (G, 3)
    lower_, upper_ : ndarray, shape (3,)
        Bounding box (m).
    """

    step: float = 0.005
    kernel: str = "matern52"
    length_scale: float = 0.05
    lambda1: float = 0.25
    n_components: int = 3
    n_inputs: int = 100
    margin: float = 0.0
    max_grid: int = 2_000_000
    random_state: int | None = 0

    def fit(self, poses: Sequence[npt.ArrayLike]) -> OrientationMap:
        """Fit on demonstrations.

        Parameters
        ----------
        poses : sequence of array_like, shape (N_h, 4, 4)
            End-effector poses per demonstration (metres), one frame.

        Returns
        -------
        OrientationMap
            ``self``.
        """
        check_kernel(self.kernel)
        if not (self.step > 0 and self.length_scale > 0 and self.lambda1 > 0):
            raise ModelError("step, length_scale and lambda1 must be positive")
        arrs = [np.asarray(p, dtype=np.float64).reshape(-1, 4, 4) for p in poses]
        if not arrs:
            raise FitError("no demonstrations to fit an orientation map on")
        allp = np.concatenate(arrs)
        if not np.all(np.isfinite(allp)):
            raise DataError("poses: NaN or inf")
        if allp.shape[0] < max(self.n_components * 10, 10):
            raise FitError(f"{allp.shape[0]} poses are too few for an orientation map")
        pos = allp[:, :3, 3]
        rot = Rotation.from_matrix(allp[:, :3, :3])
        mean = rot.mean()
        r = (mean.inv() * rot).as_rotvec()
        rng = np.random.default_rng(self.random_state)
        gmm = GaussianMixture(
            self.n_components,
            covariance_type="full",
            reg_covar=1e-8,
            random_state=self.random_state,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gmm.fit(np.column_stack([pos, r]))
        n = min(int(self.n_inputs), pos.shape[0])
        ref_x = pos[np.sort(rng.choice(pos.shape[0], n, replace=False))]
        mu, sigma = gmr_multi(gmm, ref_x, 3)
        sigma = regularize_covariances(sigma, where="orientation GMR covariances")
        k = kernel_matrix(ref_x, ref_x, self.kernel, self.length_scale, 1.0)
        blk = np.zeros((3 * n, 3 * n))
        for i in range(n):
            blk[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = sigma[i]
        try:
            chol = cho_factor(np.kron(k, np.eye(3)) + self.lambda1 * blk, lower=True)
        except np.linalg.LinAlgError:
            raise FitError("orientation KMP: K + λΣ is not positive definite") from None
        self._ref_x = ref_x
        self._weights = cho_solve(chol, mu.reshape(-1)).reshape(n, 3)
        lo, hi = pos.min(0) - self.margin, pos.max(0) + self.margin
        # every `step` from the lower corner until the upper one is covered
        counts = np.ceil((hi - lo) / self.step - 1e-9).astype(int) + 1
        axes = [a + self.step * np.arange(c) for a, c in zip(lo, counts, strict=True)]
        count = int(np.prod([len(a) for a in axes]))
        if count > self.max_grid:
            raise ModelError(
                f"orientation grid of {count} points exceeds max_grid={self.max_grid} "
                f"(increase step={self.step})"
            )
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        self.rotvecs_ = self.predict_rotvec(grid)
        self.grid_ = grid
        self.lower_, self.upper_ = lo, hi
        self.mean_rotation_ = mean.as_matrix()
        self._tree = cKDTree(grid)
        return self

    def predict_rotvec(self, positions: npt.ArrayLike) -> NDArray[np.float64]:
        """KMP mean (eq. 7.1) of the rotation vector at positions (B, 3), chunked."""
        x = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        out = np.empty((x.shape[0], 3))
        for a in range(0, x.shape[0], 20000):
            kq = kernel_matrix(x[a : a + 20000], self._ref_x, self.kernel, self.length_scale, 1.0)
            out[a : a + 20000] = kq @ self._weights
        return out

    def query(self, positions: npt.ArrayLike) -> NDArray[np.float64]:
        """Orientations (B, 3, 3) at positions (B, 3): nearest grid sample, ``R̄ exp(r)``."""
        if not hasattr(self, "_tree"):
            raise ModelError("orientation map is not fitted")
        x = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(x)):
            raise DataError("positions: NaN or inf")
        _, idx = self._tree.query(x)
        return self.mean_rotation_ @ Rotation.from_rotvec(self.rotvecs_[idx]).as_matrix()

    def apply(self, poses: npt.ArrayLike) -> NDArray[np.float64]:
        """Poses (B, 4, 4) with their rotation replaced by the map's at their position."""
        arr = np.array(poses, dtype=np.float64).reshape(-1, 4, 4)
        arr[:, :3, :3] = self.query(arr[:, :3, 3])
        return arr
