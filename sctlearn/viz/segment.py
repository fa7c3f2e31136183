"""Figure of a segmentation: 3-D paths coloured by segment, and pose speed, path curvature,
rotation and contact force over the aligned phase with the segments and boundaries
(``sctlearn segment --plot``).

Uses the object-oriented matplotlib API on an Agg canvas (no global backend or pyplot
state); the file is written atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d

from sctlearn.errors import ArgumentError
from sctlearn.io.atomic import atomic_path
from sctlearn.segment.candidates import path_curvature, pose_speed
from sctlearn.segment.document import SegmentDocument
from sctlearn.segment.noise import sigma_samples

__all__ = ["plot_segments", "image_format"]


def image_format(path: str | os.PathLike[str]) -> str:
    """The matplotlib format named by ``path``'s suffix (``png`` without one).

    Raises
    ------
    ArgumentError
        If matplotlib cannot write that format (the message lists the ones it can).
    """
    from matplotlib.backend_bases import FigureCanvasBase

    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    known = FigureCanvasBase.get_supported_filetypes()
    if fmt not in known:
        raise ArgumentError(
            f"{path}: unsupported image format '.{fmt}' (use one of "
            f"{', '.join('.' + k for k in sorted(known))})"
        )
    return fmt


def _equal_3d(ax: object, pts: np.ndarray) -> None:
    """Equal scale on the three axes of a 3-D plot (a cube around the data)."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-3) * 1.05
    ax.set_xlim(mid[0] - half, mid[0] + half)  # type: ignore[attr-defined]
    ax.set_ylim(mid[1] - half, mid[1] + half)  # type: ignore[attr-defined]
    ax.set_zlim(mid[2] - half, mid[2] + half)  # type: ignore[attr-defined]
    ax.set_box_aspect((1, 1, 1))  # type: ignore[attr-defined]


def plot_segments(doc: SegmentDocument, path: str | os.PathLike[str], dpi: int = 110) -> None:
    """Draw the segmentation of ``doc`` (bound to its demonstrations) into ``path``.

    Left: the 3-D paths (equal axis scales), coloured by segment. Right, over the aligned
    phase: the pose speed (eq. 6.1), the turning angle of the path, the rotation from the
    first pose and the force magnitude of every demo (grey), with the segments as coloured
    bands (the same colour as in 3-D: colour means segment everywhere) and each boundary
    as a dashed line labelled with the signal that opened it.

    Parameters
    ----------
    doc : SegmentDocument
    path : path-like
        Output image; the format follows the suffix (``.png``, ``.pdf``, ``.svg``).
    dpi : int
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from sctlearn import se3

    demos = doc.demos
    fig = Figure(figsize=(13, 8.5), layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(4, 2, width_ratios=[1.1, 1.4])
    ax3 = fig.add_subplot(gs[:, 0], projection="3d")
    axes = [fig.add_subplot(gs[r, 1]) for r in range(4)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    cmap = [f"C{k % 10}" for k in range(doc.n_segments)]

    for i, d in enumerate(demos):
        p = d.positions
        for k, seg in enumerate(doc.segments):
            a, b = seg.ranges[i]
            q = p[a : min(b + 1, d.n)]
            ax3.plot(
                q[:, 0],
                q[:, 1],
                q[:, 2],
                color=cmap[k],
                lw=1.2,
                label=f"{k}: {seg.event}" if i == 0 else None,
            )
        ax3.scatter(*p[0], color="k", s=8, marker="o", label="start" if i == 0 else None)
    _equal_3d(ax3, np.concatenate([d.positions for d in demos]))
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    frame = doc.demo_records[0].get("pose_frame", "") if doc.demo_records else ""
    n_d, n_s = doc.n_demos, doc.n_segments
    ax3.set_title(
        f"{n_d} demo{'s' if n_d != 1 else ''}, {n_s} segment{'s' if n_s != 1 else ''} "
        f"(frame {frame})"
    )
    ax3.legend(
        loc="upper center",
        bbox_to_anchor=(0.5, -0.03),
        ncol=2,
        fontsize=8,
        title="segment: opened by",
    )

    grey = {"color": "0.25", "lw": 0.7, "alpha": 0.6}
    for i, d in enumerate(demos):
        s = doc.phase(i)
        axes[0].plot(s, pose_speed(d, 0.1), **grey)
        axes[1].plot(s, np.rad2deg(path_curvature(d).curvature) / 100.0, **grey)
        rot = np.rad2deg(se3.relative_angle(d.poses[:1, :3, :3], d.poses[:, :3, :3]))
        axes[2].plot(s, gaussian_filter1d(rot, sigma_samples(d.t, 0.05)), **grey)
        if d.wrench is not None:
            axes[3].plot(s, np.linalg.norm(d.wrench[:, :3], axis=1), **grey)
    if all(d.wrench is None for d in demos):
        axes[3].text(
            0.5, 0.5, "no wrench recorded", ha="center", va="center", transform=axes[3].transAxes
        )
    edges = [0.0] + [b.phase for b in doc.boundaries] + [1.0]
    for k in range(doc.n_segments):
        for ax in axes:
            ax.axvspan(edges[k], edges[k + 1], color=cmap[k], alpha=0.12, lw=0)
    for j, b in enumerate(doc.boundaries):
        for ax in axes:
            ax.axvline(b.phase, color="k", ls="--", lw=0.8)
        axes[0].annotate(
            b.signal,
            (b.phase, 1.0 - 0.13 * (j % 2)),
            xycoords=("data", "axes fraction"),
            xytext=(3, -2),
            textcoords="offset points",
            va="top",
            ha="left",
            fontsize=8,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "0.6", "alpha": 0.9},
        )
    axes[0].set_ylabel("pose speed\n(m/s, eq. 6.1)")
    axes[1].set_ylabel("path turn\n(deg/cm)")
    axes[2].set_ylabel("rotation from\nstart (deg)")
    axes[3].set_ylabel("|force| (N)")
    axes[3].set_xlabel("aligned phase s (DTW onto the reference demo)")
    axes[0].set_title("every demo (grey); bands: segments; dashed: boundaries", fontsize=9)
    for ax in axes:
        ax.set_xlim(0, 1)
        ax.grid(alpha=0.3)
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    out = Path(path)
    fmt = image_format(out)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)
