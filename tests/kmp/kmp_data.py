"""Synthetic data of the KMP tests (generators with known parameters)."""

from __future__ import annotations

import numpy as np


def synthetic_demos(rng: np.random.Generator, h: int = 5, n: int = 120, noise: float = 0.005):
    """H noisy demos of a known 3-D curve ξ(s) = (0.3 s, 0.1 sin 3s, 0.05 s²) (metres)."""
    phases, values = [], []
    for _ in range(h):
        s = np.sort(rng.uniform(0, 1, n))
        s[0], s[-1] = 0.0, 1.0
        base = np.column_stack([0.3 * s, 0.1 * np.sin(3 * s), 0.05 * s**2])
        offset = rng.normal(0, noise, 3)
        values.append(base + offset + rng.normal(0, noise / 5, (n, 3)))
        phases.append(s)
    return phases, values


def correlated_reference(rng: np.random.Generator, n: int = 40, d: int = 3):
    """A reference with strongly correlated full covariances."""
    s = np.linspace(0, 1, n)
    mu = np.column_stack([0.3 * s, 0.1 * np.sin(3 * s), 0.05 * s**2])[:, :d]
    a = rng.normal(size=(n, d, d)) * 0.02
    sigma = np.einsum("nij,nkj->nik", a, a) + 1e-5 * np.eye(d)
    return s, mu, sigma
