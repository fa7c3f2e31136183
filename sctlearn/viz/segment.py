"""Figure of a segmentation: 3-D paths coloured by segment, and speed, path curvature and
contact force over the aligned phase with the boundaries (``sctlearn segment --plot``).

Uses the object-oriented matplotlib API on an Agg canvas (no global backend or pyplot
state); the file is written atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from sctlearn.errors import ArgumentError
from sctlearn.io.atomic import atomic_path
from sctlearn.segment.candidates import path_curvature, path_speed
from sctlearn.segment.document import SegmentDocument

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


def plot_segments(doc: SegmentDocument, path: str | os.PathLike[str], dpi: int = 110) -> None:
    """Draw the segmentation of ``doc`` (bound to its demonstrations) into ``path``.

    Parameters
    ----------
    doc : SegmentDocument
    path : path-like
        Output image; the format follows the suffix (``.png``, ``.pdf``, ``.svg``).
    dpi : int
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    demos = doc.demos
    fig = Figure(figsize=(12, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(3, 2, width_ratios=[1.1, 1.4])
    ax3 = fig.add_subplot(gs[:, 0], projection="3d")
    axes = [fig.add_subplot(gs[r, 1]) for r in range(3)]
    cmap = [f"C{k % 10}" for k in range(doc.n_segments)]

    for d, rec_i in zip(demos, range(doc.n_demos), strict=True):
        p = d.positions
        for k, seg in enumerate(doc.segments):
            a, b = seg.ranges[rec_i]
            q = p[a : min(b + 1, d.n)]
            ax3.plot(
                q[:, 0],
                q[:, 1],
                q[:, 2],
                color=cmap[k],
                lw=1.2,
                label=f"{k}: {seg.event}" if rec_i == 0 else None,
            )
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    frame = doc.demo_records[0].get("pose_frame", "") if doc.demo_records else ""
    ax3.set_title(f"{doc.n_demos} demos, {doc.n_segments} segments (frame {frame})")
    ax3.legend(loc="upper left", fontsize=8, title="segment: opened by")

    for i, d in enumerate(demos):
        s = doc.phase(i)
        axes[0].plot(s, path_speed(d, 0.1), lw=0.8, alpha=0.8)
        axes[1].plot(s, np.rad2deg(path_curvature(d).curvature) / 100.0, lw=0.8, alpha=0.8)
        if d.wrench is not None:
            axes[2].plot(s, np.linalg.norm(d.wrench[:, :3], axis=1), lw=0.8, alpha=0.8)
    if all(d.wrench is None for d in demos):
        axes[2].text(
            0.5, 0.5, "no wrench recorded", ha="center", va="center", transform=axes[2].transAxes
        )
    for b in doc.boundaries:
        for ax in axes:
            ax.axvline(b.phase, color="k", ls="--", lw=0.8)
        axes[0].annotate(
            b.signal,
            (b.phase, 1.0),
            xycoords=("data", "axes fraction"),
            rotation=90,
            va="top",
            ha="right",
            fontsize=7,
        )
    axes[0].set_ylabel("speed (m/s)")
    axes[1].set_ylabel("turn (deg/cm)")
    axes[2].set_ylabel("|force| (N)")
    axes[2].set_xlabel("aligned phase s (DTW onto the reference demo)")
    for ax in axes:
        ax.set_xlim(0, 1)
        ax.grid(alpha=0.3)
    out = Path(path)
    fmt = image_format(out)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)
