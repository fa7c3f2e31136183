"""Figures of a fitted KMP: demonstrations, mean and the generalized cylinder's width."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sctlearn.io.atomic import atomic_path
from sctlearn.kmp.kmp import KMP

__all__ = ["plot_kmp"]


def plot_kmp(
    kmp: KMP,
    path: str | os.PathLike[str],
    *,
    phases: Sequence[NDArray[np.float64]] = (),
    values: Sequence[NDArray[np.float64]] = (),
    std_threshold: float = 1.0,
    labels: Sequence[str] = ("x (m)", "y (m)", "z (m)"),
) -> None:
    """Write a PNG: each output dimension against the phase, demos in grey, the KMP mean
    (eq. 7.1) and ``± std_threshold`` standard deviations of eq. 7.2 (Fig. 7.10 left)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = np.linspace(0.0, 1.0, 201)
    mean, cov = kmp.predict(s)
    std = np.sqrt(np.maximum(np.diagonal(cov, axis1=1, axis2=2), 0.0))
    d = kmp.n_dims_
    fig, axs = plt.subplots(d, 1, figsize=(7, 2.2 * d), sharex=True, squeeze=False)
    for j in range(d):
        ax = axs[j, 0]
        for ph, v in zip(phases, values, strict=False):
            ax.plot(ph, v[:, j], color="0.6", lw=0.8)
        ax.plot(s, mean[:, j], color="C0", lw=2, label="KMP mean")
        ax.fill_between(
            s,
            mean[:, j] - std_threshold * std[:, j],
            mean[:, j] + std_threshold * std[:, j],
            color="C0",
            alpha=0.2,
            label=f"±{std_threshold:g} std",
        )
        if kmp.action_s_.size:
            ax.plot(kmp.action_s_, np.interp(kmp.action_s_, s, mean[:, j]), "r.", ms=5)
        ax.set_ylabel(labels[j] if j < len(labels) else f"ξ{j}")
    axs[0, 0].legend(loc="best", fontsize=8)
    axs[-1, 0].set_xlabel("phase s")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
