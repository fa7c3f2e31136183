"""Dynamic time warping of demonstrations onto a common phase (thesis §6.3.2, §7.3.1).

Every demonstration is warped onto a reference demonstration, chosen automatically as the
medoid of the pairwise DTW costs. The warping defines, for every sample of every demo, a
normalised phase ``s ∈ [0, 1]``: the normalised time of the reference samples it is matched
with. Boundaries of different demos are compared in this phase (consensus, §6.3.2), and the
KMP stage uses it as its input variable (§7.3.1, Algorithm 4).

DTW runs on at most ``max_samples`` evenly spaced samples per demo (the cost is quadratic in
length); warping paths and phases are mapped back to full resolution by interpolation.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import DataWarning, SegmentationError
from sctlearn.io.demonstration import Demonstration

__all__ = ["Alignment", "align", "alignment_features", "dtw_numpy", "dtw_tslearn", "FEATURES"]

log = logging.getLogger(__name__)

#: Feature groups DTW can use; each is standardised over all demos and weighted equally.
FEATURES = ("position", "orientation", "wrench")


@dataclass(frozen=True)
class Alignment:
    """Result of :func:`align`.

    Attributes
    ----------
    reference : int
        Index of the reference demonstration (medoid of the pairwise costs, or as given).
    costs : ndarray, shape (H, H)
        Pairwise DTW cost: root-mean-square standardised feature distance along the warping
        path (0 on the diagonal).
    paths : list of ndarray, shape (L_i, 2)
        Per demo, the warping path onto the reference as pairs ``(reference sample, demo
        sample)`` of full-resolution indices (at the alignment resolution, monotone).
    phase : list of ndarray, shape (N_i,)
        Per demo, the aligned phase ``s`` of every sample, non-decreasing, in [0, 1].
    knots : list of tuple of ndarray
        Per demo, ``(indices, s)``: the phase at the downsampled samples it is interpolated
        from (stored in ``segments.json``).
    outliers : list of int
        Demos whose typical cost is far above the others' (see :func:`align`).
    features : tuple of str
    """

    reference: int
    costs: NDArray[np.float64]
    paths: list[NDArray[np.intp]]
    phase: list[NDArray[np.float64]]
    knots: list[tuple[NDArray[np.intp], NDArray[np.float64]]]
    outliers: list[int]
    features: tuple[str, ...]

    def phase_at(self, i: int, index: int | NDArray[np.intp]) -> NDArray[np.float64]:
        """Phase of sample(s) ``index`` of demo ``i``."""
        return self.phase[i][np.asarray(index)]

    def index_at(self, i: int, s: float | NDArray[np.float64]) -> NDArray[np.intp]:
        """First sample of demo ``i`` whose phase reaches ``s`` (inverse of :attr:`phase`)."""
        idx = np.searchsorted(self.phase[i], np.asarray(s, dtype=np.float64), side="left")
        return np.clip(idx, 0, self.phase[i].shape[0] - 1)

    def to_dict(self) -> dict:
        """JSON-ready summary: reference, features, costs, outliers and phase knots."""
        return {
            "reference": self.reference,
            "features": list(self.features),
            "costs": np.round(self.costs, 6).tolist(),
            "outliers": list(self.outliers),
            "phase": [{"index": k.tolist(), "s": np.round(s, 6).tolist()} for k, s in self.knots],
        }


def alignment_features(
    demos: Sequence[Demonstration],
    features: Sequence[str] = ("position",),
    time_weight: float = 0.1,
) -> list[NDArray[np.float64]]:
    """Per-demo DTW feature matrices, standardised over all demos.

    Parameters
    ----------
    demos : sequence of Demonstration
    features : sequence of str
        Groups from :data:`FEATURES`: ``position`` (3, m), ``orientation`` (first two
        rotation-matrix columns, 6; continuous, no wrap-around) and ``wrench`` (force and
        torque, 6). Each group is centred on its pooled mean and divided by its pooled RMS
        spread (one scalar per group, so the geometry inside a group is kept), then all groups
        are weighted equally.
    time_weight : float
        Weight of an extra feature, the normalised time ``(t - t0) / duration`` (default
        0.1, against a unit spread per group): a tie-breaker inside pauses. 0 disables it.

    Returns
    -------
    list of ndarray, shape (N_i, D)

    Raises
    ------
    SegmentationError
        Unknown feature, or ``wrench`` requested for demos without one (named).
    """
    unknown = [f for f in features if f not in FEATURES]
    if unknown or not features:
        raise SegmentationError(
            f"unknown alignment feature(s) {unknown or '[]'} (choose from {', '.join(FEATURES)})"
        )
    if "wrench" in features:
        missing = [_name(d, i) for i, d in enumerate(demos) if d.wrench is None]
        if missing:
            raise SegmentationError(
                f"alignment on wrench needs a wrench in every demo; missing in: "
                f"{', '.join(missing)}"
            )
    groups: list[list[NDArray[np.float64]]] = []
    for f in features:
        if f == "position":
            raw = [d.positions for d in demos]
        elif f == "orientation":
            raw = [d.poses[:, :3, :2].reshape(d.n, 6) for d in demos]
        else:
            raw = [d.wrench for d in demos]  # type: ignore[misc]
        pooled = np.concatenate(raw, axis=0)
        mean = pooled.mean(axis=0)
        scale = float(np.sqrt(np.mean(np.sum((pooled - mean) ** 2, axis=1))))
        scale = scale if scale > 1e-12 else 1.0
        groups.append([(x - mean) / scale for x in raw])
    out = [np.concatenate([g[i] for g in groups], axis=1) for i in range(len(demos))]
    if time_weight > 0:
        # a weak normalised-time feature breaks the ties DTW has inside pauses (all samples
        # of a pause look alike) by spreading them proportionally
        out = [
            np.concatenate([x, (time_weight * (d.t - d.t[0]) / d.duration)[:, None]], axis=1)
            for x, d in zip(out, demos, strict=True)
        ]
    return out


def _name(d: Demonstration, i: int) -> str:
    return f"demo {i} ({d.source.path})" if d.source.path else f"demo {i}"


def _downsample_indices(n: int, max_samples: int) -> NDArray[np.intp]:
    if n <= max_samples:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, max_samples)).astype(np.intp))


def dtw_numpy(
    a: NDArray[np.float64], b: NDArray[np.float64], radius: int | None = None
) -> tuple[NDArray[np.intp], float]:
    """DTW path and cost of two feature sequences, vectorised over anti-diagonals.

    Same definition as :func:`tslearn.metrics.dtw_path` (squared Euclidean local cost,
    steps (1,1), (1,0), (0,1), cost = sqrt of the accumulated cost, same tie-breaking); a
    parity test checks both agree. Used by default because tslearn compiles its kernels with
    numba on every new process (about 6 s), more than a whole segmentation run.

    Parameters
    ----------
    a : ndarray, shape (n, D)
    b : ndarray, shape (m, D)
    radius : int, optional
        Sakoe–Chiba band half-width in samples (scaled along the diagonal for n ≠ m).

    Returns
    -------
    path : ndarray, shape (L, 2)
        Pairs ``(i, j)`` from ``(0, 0)`` to ``(n-1, m-1)``.
    cost : float
    """
    n, m = a.shape[0], b.shape[0]
    C = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1)
    if radius is not None:
        ii = np.arange(n)[:, None] * (m - 1) / max(n - 1, 1)
        C = np.where(np.abs(ii - np.arange(m)[None, :]) <= radius + abs(n - m), C, np.inf)
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for k in range(2, n + m + 1):
        i = np.arange(max(1, k - m), min(n, k - 1) + 1)
        j = k - i
        prev = np.minimum(np.minimum(D[i - 1, j - 1], D[i - 1, j]), D[i, j - 1])
        D[i, j] = C[i - 1, j - 1] + prev
    if not np.isfinite(D[n, m]):
        raise SegmentationError("DTW band too narrow for these sequence lengths")
    path = [(n - 1, m - 1)]
    i, j = n, m
    while (i, j) != (1, 1):
        if i == 1:
            j -= 1
        elif j == 1:
            i -= 1
        else:
            step = int(np.argmin((D[i - 1, j - 1], D[i - 1, j], D[i, j - 1])))
            i, j = (i - 1, j - 1) if step == 0 else ((i - 1, j) if step == 1 else (i, j - 1))
        path.append((i - 1, j - 1))
    return np.asarray(path[::-1], dtype=np.intp), float(np.sqrt(D[n, m]))


def dtw_tslearn(
    a: NDArray[np.float64], b: NDArray[np.float64], radius: int | None = None
) -> tuple[NDArray[np.intp], float]:
    """DTW path and cost with :func:`tslearn.metrics.dtw_path` (reference backend; needs the
    optional extra ``sctlearn[tslearn]``, else :class:`SegmentationError`)."""
    try:
        from tslearn.metrics import dtw_path
    except ImportError:
        raise SegmentationError(
            "the tslearn DTW backend needs tslearn: pip install 'sctlearn[tslearn]' "
            "(or use the default numpy backend)"
        ) from None

    if radius is None:
        path, sim = dtw_path(a, b)
    else:
        path, sim = dtw_path(a, b, global_constraint="sakoe_chiba", sakoe_chiba_radius=radius)
    return np.asarray(path, dtype=np.intp), float(sim)


_BACKENDS = {"numpy": dtw_numpy, "tslearn": dtw_tslearn}


def _dtw(
    a: NDArray[np.float64], b: NDArray[np.float64], radius: int | None, backend: str
) -> tuple[NDArray[np.intp], float]:
    p, sim = _BACKENDS[backend](a, b, radius)
    # sim = sqrt(sum of squared distances): report the RMS distance per aligned step
    return p, sim / np.sqrt(p.shape[0])


def align(
    demos: Sequence[Demonstration],
    *,
    features: Sequence[str] = ("position",),
    reference: int | None = None,
    max_samples: int = 300,
    sakoe_chiba_radius: float | None = None,
    outlier_factor: float = 2.5,
    time_weight: float = 0.1,
    backend: str = "numpy",
    callback: Callable[[int, int], None] | None = None,
) -> Alignment:
    """Align demonstrations with DTW and compute their common phase ``s ∈ [0, 1]``.

    Parameters
    ----------
    demos : sequence of Demonstration
        H ≥ 1 demonstrations (same frame).
    features : sequence of str
        Feature groups (see :func:`alignment_features`).
    reference : int, optional
        Reference demo; default: the medoid, ``argmin_i Σ_j costs[i, j]``.
    max_samples : int
        DTW runs on at most this many evenly spaced samples per demo (default 300).
    sakoe_chiba_radius : float, optional
        Sakoe–Chiba band half-width as a fraction of the downsampled length (e.g. ``0.1``);
        default: unconstrained DTW.
    outlier_factor : float
        With H ≥ 3, a demo whose lower-median cost to the others exceeds ``outlier_factor``
        times the median of these values over all demos is reported as an outlier (a
        :class:`~sctlearn.errors.DataWarning` naming it): it probably shows another task.
        Default 2.5: on the LASA kinesthetic sets, demos of one task stay below 1.6× (2.1×
        seen on synthetic sets of 5) and a demo of another task lands at 2.5–13.6× in 22 of
        30 task pairs (see ``docs/segment.md``).
    time_weight : float
        See :func:`alignment_features`.
    backend : {"numpy", "tslearn"}
        DTW implementation: :func:`dtw_numpy` (default, no JIT start-up cost) or
        :func:`tslearn.metrics.dtw_path`; both give the same paths and costs.
    callback : callable, optional
        ``callback(done, total)`` after each DTW computation (progress bars).

    Returns
    -------
    Alignment
    """
    demos = list(demos)
    h = len(demos)
    if h == 0:
        raise SegmentationError("no demonstrations to align")
    if max_samples < 2:
        raise SegmentationError(f"max_samples must be at least 2, got {max_samples}")
    if backend not in _BACKENDS:
        raise SegmentationError(f"unknown DTW backend {backend!r} (numpy or tslearn)")
    feats = alignment_features(demos, features, time_weight)
    sub = [_downsample_indices(d.n, max_samples) for d in demos]
    xs = [f[i] for f, i in zip(feats, sub, strict=True)]
    radius = None
    if sakoe_chiba_radius is not None:
        radius = max(1, int(round(sakoe_chiba_radius * max(len(x) for x in xs))))

    total = h * (h - 1) // 2
    costs = np.zeros((h, h))
    paths_ds: dict[tuple[int, int], NDArray[np.intp]] = {}
    done = 0
    for i in range(h):
        for j in range(i + 1, h):
            p, c = _dtw(xs[i], xs[j], radius, backend)
            costs[i, j] = costs[j, i] = c
            paths_ds[(i, j)] = p
            done += 1
            if callback is not None:
                callback(done, total)

    tiny = 1e-12 * max(float(costs.max()), 1e-12)
    for i, j in zip(*np.nonzero(np.triu(costs <= tiny, k=1)), strict=True):
        warnings.warn(
            f"{_name(demos[int(j)], int(j))} aligns exactly onto "
            f"{_name(demos[int(i)], int(i))} (DTW cost 0: the same recording given twice?)",
            DataWarning,
            stacklevel=2,
        )
    outliers: list[int] = []
    if h >= 3:
        others = np.sort(costs + np.diag(np.full(h, np.inf)), axis=1)[:, : h - 1]
        typical = others[:, (h - 2) // 2]  # lower median of the costs to the other demos
        # identical demos (cost 0) would make every other demo look like an outlier
        distinct = typical[typical > tiny]
        level = float(np.median(distinct)) if distinct.size else 0.0
        outliers = [int(i) for i in np.flatnonzero(typical > outlier_factor * max(level, 1e-12))]
        for i in outliers:
            warnings.warn(
                f"{_name(demos[i], i)} looks unrelated to the others: its DTW cost "
                f"{typical[i]:.3g} is {typical[i] / max(level, 1e-12):.1f}x the typical "
                f"{level:.3g} (another task mixed in?)",
                DataWarning,
                stacklevel=2,
            )
    if reference is None:
        score = costs.sum(axis=1)
        if outliers and len(outliers) < h:
            score[outliers] = np.inf
        ref = int(np.argmin(score))
    else:
        if not 0 <= reference < h:
            raise SegmentationError(f"reference demo {reference} out of range (0..{h - 1})")
        ref = int(reference)
    log.debug("DTW reference demo %d, costs %s", ref, np.round(costs, 3))

    ref_demo = demos[ref]
    s_ref = (ref_demo.t[sub[ref]] - ref_demo.t[0]) / ref_demo.duration
    paths: list[NDArray[np.intp]] = []
    phase: list[NDArray[np.float64]] = []
    knots: list[tuple[NDArray[np.intp], NDArray[np.float64]]] = []
    for i, d in enumerate(demos):
        if i == ref:
            p = np.stack([np.arange(len(sub[i]))] * 2, axis=1)
        elif ref < i:
            p = paths_ds[(ref, i)]
        else:
            p = paths_ds[(i, ref)][:, ::-1]
        # phase of each downsampled demo sample: mean normalised time of its reference matches
        m = len(sub[i])
        s_ds = np.bincount(p[:, 1], weights=s_ref[p[:, 0]], minlength=m) / np.bincount(
            p[:, 1], minlength=m
        )
        s_ds = np.clip(np.maximum.accumulate(s_ds), 0.0, 1.0)
        knots.append((sub[i], s_ds))
        phase.append(np.interp(np.arange(d.n), sub[i], s_ds))
        paths.append(np.stack([sub[ref][p[:, 0]], sub[i][p[:, 1]]], axis=1))
    return Alignment(
        reference=ref,
        costs=costs,
        paths=paths,
        phase=phase,
        knots=knots,
        outliers=outliers,
        features=tuple(features),
    )
