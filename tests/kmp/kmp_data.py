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


def lasa_demos(path):
    """Positions (T, 3) of the demos of one LASA kinesthetic 3-D .mat file (rows 1-3 of data{i})."""
    import scipy.io

    data = scipy.io.loadmat(str(path), simplify_cells=True)["data"]
    return [np.asarray(d, float)[:3].T.copy() for d in data]


def andps_demos(path):
    """The 4 pouring demos of andps_pouring: (positions (T, 3), euler (T, 3)) each; the file
    concatenates them, split where the position jumps by more than 5 cm (its SOURCE.txt)."""
    arr = np.load(str(path))
    jumps = np.flatnonzero(np.linalg.norm(np.diff(arr[:, 3:6], axis=0), axis=1) > 0.05) + 1
    return [(a[:, 3:6].copy(), a[:, 0:3].copy()) for a in np.split(arr, jumps)]


def demonstrations(positions, dt=0.01, rotations=None, frame="world"):
    """Demonstration objects from position arrays (identity orientation unless given)."""
    from sctlearn.io.demonstration import Demonstration

    out = []
    for i, p in enumerate(positions):
        poses = np.tile(np.eye(4), (len(p), 1, 1))
        poses[:, :3, 3] = p
        has_rot = rotations is not None
        if has_rot:
            poses[:, :3, :3] = rotations[i]
        out.append(
            Demonstration(
                t=dt * np.arange(len(p)), poses=poses, frame=frame, has_orientation=has_rot
            )
        )
    return out
