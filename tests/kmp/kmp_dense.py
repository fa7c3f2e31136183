"""A straightforward dense KMP written from eq. 7.1–7.3, 7.6–7.8 for parity tests.

Full Kronecker matrices, ``np.linalg.inv`` and one query at a time: slow and readable.
"""

from __future__ import annotations

import numpy as np


def kern(a, b, kernel, ell, h):
    d = np.abs(np.asarray(a, float)[:, None] - np.asarray(b, float)[None, :])
    if kernel == "rbf":
        return h**2 * np.exp(-(d**2) / (2 * ell**2))
    r = np.sqrt(5) * d / ell
    return h**2 * (1 + r + r**2 / 3) * np.exp(-r)


def blockdiag(sigma):
    n, d, _ = sigma.shape
    out = np.zeros((n * d, n * d))
    for i in range(n):
        out[i * d : (i + 1) * d, i * d : (i + 1) * d] = sigma[i]
    return out


class DenseKMP:
    def __init__(self, s, mu, sigma, kernel="matern52", ell=0.2, h=1.0, l1=0.25, l2=0.25, a=0.75):
        self.s, self.mu, self.sigma = np.asarray(s, float), np.asarray(mu, float), sigma
        self.kernel, self.ell, self.h, self.l2, self.a = kernel, ell, h, l2, a
        self.d = self.mu.shape[1]
        eye = np.eye(self.d)
        K = np.kron(kern(self.s, self.s, kernel, ell, h), eye)
        S = blockdiag(sigma)
        self.inv1 = np.linalg.inv(K + l1 * S)  # Ψ
        self.inv2 = np.linalg.inv(K + l2 * S)
        self.actions = []  # (s_hat, xi_hat, decorrelated)

    def kstar(self, q):
        return np.kron(kern([q], self.s, self.kernel, self.ell, self.h), np.eye(self.d))

    def mean(self, q):
        ks = self.kstar(q)
        out = ks @ self.inv1 @ self.mu.reshape(-1)
        for sh, xi, dec in self.actions:
            khat_star = kern([q], [sh], self.kernel, self.ell, self.h)[0, 0] * np.eye(self.d)
            Khat = np.kron(kern(self.s, [sh], self.kernel, self.ell, self.h), np.eye(self.d))
            proj = khat_star - ks @ self.inv1 @ Khat  # D x D soft null-space projector
            if dec:  # eq. 7.6: sum_j S_j proj xi_j
                for j in range(self.d):
                    S = np.zeros((self.d, self.d))
                    S[j, j] = 1
                    xij = np.zeros(self.d)
                    xij[j] = xi[j]
                    out = out + S @ proj @ xij
            else:  # eq. 7.3
                out = out + proj @ xi
        return out

    def cov(self, q):
        ks = self.kstar(q)
        kss = kern([q], [q], self.kernel, self.ell, self.h)[0, 0] * np.eye(self.d)
        return self.a * (kss - ks @ self.inv2 @ ks.T)
