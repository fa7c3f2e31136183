"""From demonstrations to a KMP over positions (Algorithm 4, step 2).

The demonstrations (of one segment) are aligned by DTW with
:func:`sctlearn.segment.align.align` (the phase segmentation computes, §7.3.1), and a
:class:`~sctlearn.kmp.KMP` is fitted on the end-effector positions through GMM/GMR.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sctlearn.errors import FitError
from sctlearn.io.demonstration import Demonstration
from sctlearn.kmp.kmp import KMP
from sctlearn.kmp.reference import DEFAULT_N_COMPONENTS, DEFAULT_N_INPUTS

__all__ = [
    "FittedKMP",
    "fit_demonstrations",
    "inside_fractions",
    "tightest_threshold",
    "fit_segment",
    "adapt_model",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FittedKMP:
    """A KMP fitted on demonstrations, with the phases it was fitted on.

    Attributes
    ----------
    kmp : KMP
    phases : list of ndarray, shape (N_h,)
        DTW phase of every sample of every demonstration.
    positions : list of ndarray, shape (N_h, 3)
        Positions (metres, in ``frame``).
    frame : str
        Frame of the demonstrations (poses ``ee2frame``).
    outliers : list of int
        Demonstrations the alignment reported as unrelated to the others.
    """

    kmp: KMP
    phases: list[NDArray[np.float64]]
    positions: list[NDArray[np.float64]]
    frame: str
    outliers: list[int]


def fit_demonstrations(
    demos: Sequence[Demonstration],
    *,
    kmp: KMP | None = None,
    n_components: int = DEFAULT_N_COMPONENTS,
    n_inputs: int = DEFAULT_N_INPUTS,
    random_state: int | None = 0,
) -> FittedKMP:
    """Align demonstrations by DTW and fit a KMP on their positions.

    Parameters
    ----------
    demos : sequence of Demonstration
        H demonstrations of one segment, in one frame (e.g. the target object's).
    kmp : KMP, optional
        Unfitted model with the settings to use (default ``KMP()``: thesis settings).
    n_components, n_inputs, random_state
        See :func:`sctlearn.kmp.reference.gmm_reference`.

    Returns
    -------
    FittedKMP

    Raises
    ------
    FitError
        No demonstrations, or fewer than ``n_components``.
    """
    from sctlearn.segment.align import align

    demos = list(demos)
    if not demos:
        raise FitError("no demonstrations to fit a KMP on")
    if len(demos) < n_components:
        raise FitError(
            f"{len(demos)} demonstration{'s' if len(demos) != 1 else ''} for {n_components} "
            "GMM components: need at least as many demonstrations as components"
        )
    frames = {d.frame for d in demos}
    if len(frames) > 1:
        raise FitError(f"demonstrations in different frames: {', '.join(sorted(frames))}")
    al = align(demos, features=("position",))
    model = KMP() if kmp is None else kmp
    pos = [d.positions for d in demos]
    model.fit(
        al.phase, pos, n_components=n_components, n_inputs=n_inputs, random_state=random_state
    )
    return FittedKMP(model, list(al.phase), pos, demos[0].frame, list(al.outliers))


def inside_fractions(gc: object, positions: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Fraction of the samples of each demonstration inside a generalized cylinder, (H,)."""
    return np.array([float(np.mean(gc.contains(p))) for p in positions])  # type: ignore[attr-defined]


def tightest_threshold(
    kmp: KMP,
    positions: Sequence[NDArray[np.float64]],
    inside: float = 0.95,
    step: float = 0.5,
    max_threshold: float = 100.0,
) -> float:
    """The smallest std threshold ``c`` (a multiple of ``step``) at which every demonstration
    keeps at least ``inside`` of its samples inside the generalized cylinder.

    The std threshold is a skill parameter chosen empirically (§7.4.1): a smaller one
    constrains more. This is the data rule of docs/kmp.md — as tight as the demonstrations
    allow — for a skill whose constraint must also keep the hand off nearby obstacles.

    Parameters
    ----------
    kmp : KMP
        Fitted model.
    positions : sequence of ndarray, shape (N_h, 3)
        The demonstrations, in the model's frame (m).
    inside : float
        Required share of each demonstration's samples inside, in (0, 1].
    step, max_threshold : float
        Grid of thresholds tried (``step, 2·step, …``, at most ``max_threshold``).

    Raises
    ------
    FitError
        Bad ``inside`` / ``step``, or no threshold up to ``max_threshold`` holds them.
    """
    from sctlearn.kmp.cylinder import GeneralizedCylinder

    if not (0.0 < inside <= 1.0) or not step > 0:
        raise FitError(f"inside must be in (0, 1] and step > 0, got {inside!r}, {step!r}")
    n = int(np.floor(max_threshold / step + 1e-9))
    lo, hi = 1, n  # bisection on the grid: the share inside grows with c

    def holds(k: int) -> bool:
        gc = GeneralizedCylinder(kmp, std_threshold=k * step)
        return bool(inside_fractions(gc, positions).min() >= inside)

    if not holds(hi):
        raise FitError(
            f"no std threshold up to {max_threshold:g} keeps {100 * inside:.0f} % of every "
            "demonstration inside"
        )
    while lo < hi:
        mid = (lo + hi) // 2
        if holds(mid):
            hi = mid
        else:
            lo = mid + 1
    return lo * step


def fit_segment(
    segments: str | object,
    segment: int,
    *,
    kmp: KMP | None = None,
    n_components: int = DEFAULT_N_COMPONENTS,
    n_inputs: int = DEFAULT_N_INPUTS,
    random_state: int | None = 0,
    std_threshold: float | None = None,
    object_class: str = "",
) -> tuple[object, FittedKMP]:
    """Fit a KMP model on segment ``segment`` of a ``segments.json`` (``sctlearn kmp fit``).

    Parameters
    ----------
    segments : path or SegmentDocument
    segment : int
        Segment index (negative counts from the end).
    kmp, n_components, n_inputs, random_state
        See :func:`fit_demonstrations`.
    std_threshold : float, optional
        Stored in the model (default :data:`~sctlearn.kmp.cylinder.DEFAULT_STD_THRESHOLD`).
    object_class : str
        Object class of the frame the demonstrations are expressed in.

    Returns
    -------
    model : KMPModel
    fitted : FittedKMP
    """
    from sctlearn.kmp.cylinder import DEFAULT_STD_THRESHOLD
    from sctlearn.kmp.io import KMPModel
    from sctlearn.segment.document import SegmentDocument, read_segments

    doc = segments if isinstance(segments, SegmentDocument) else read_segments(segments)
    demos = doc.segment_demos(segment)
    fitted = fit_demonstrations(
        demos,
        kmp=kmp,
        n_components=n_components,
        n_inputs=n_inputs,
        random_state=random_state,
    )
    c = DEFAULT_STD_THRESHOLD if std_threshold is None else float(std_threshold)
    meta = {
        "segment": int(segment),
        "n_demos": len(demos),
        "n_components": int(n_components),
        "demos": [str(r.get("path", "")) for r in doc.demo_records],
    }
    return KMPModel(fitted.kmp, fitted.frame, object_class, c, meta), fitted


def adapt_model(
    model: object,
    at: float,
    delta: Sequence[float],
    *,
    pattern: str = "single",
    decorrelate: bool = True,
    source: str = "",
) -> tuple[object, dict]:
    """One null-space adaptation of a model file's KMP (``sctlearn kmp adapt``).

    ``delta`` is the displacement of the mean wanted at phase ``at`` (output units, metres):
    the centre modulation ξ̂ (eq. 7.4) is solved for with
    :func:`~sctlearn.kmp.nullspace.modulation_for_displacement` and applied under the
    deformation ``pattern`` (eq. 7.7/7.8); around ``at`` the deformation follows the soft
    projector of eq. 7.3. A ``delta`` with NaN or inf is ignored with a
    :class:`~sctlearn.errors.DataWarning` and the model is returned unchanged.

    Returns
    -------
    adapted : KMPModel
        A new model (the given one is not modified).
    info : dict
        ``at``, ``delta``, ``xi`` (centre modulation), ``pattern``, ``n_actions`` (added),
        ``applied``,
        ``displacement`` (of the mean at ``at``) and ``max_displacement`` (over the path).
    """
    import warnings
    from dataclasses import replace

    from sctlearn.errors import DataWarning
    from sctlearn.kmp.kmp import check_phase
    from sctlearn.kmp.nullspace import modulation_for_displacement, pattern_actions

    kmp0 = model.kmp  # type: ignore[attr-defined]
    s_at = float(check_phase([at], "at")[0])
    xi = np.asarray(delta, dtype=np.float64).reshape(-1)
    if xi.shape != (kmp0.n_dims_,):
        from sctlearn.errors import ArgumentError

        raise ArgumentError(f"delta has {xi.size} components, the model has {kmp0.n_dims_}")
    new = kmp0.copy()
    applied = bool(np.all(np.isfinite(xi)))
    n_added = 0
    centre = np.zeros_like(xi)
    if applied:
        centre = modulation_for_displacement(kmp0, s_at, xi, pattern, decorrelate=decorrelate)
        s_hat, xi_hat = pattern_actions(s_at, centre, pattern)
        new.add_actions(s_hat, xi_hat, decorrelate=decorrelate)
        n_added = int(s_hat.size)
    else:
        warnings.warn(
            "adaptation: delta with NaN or inf ignored (model unchanged)", DataWarning, stacklevel=2
        )
    grid = np.linspace(0.0, 1.0, 201)
    disp = new.predict_mean(grid) - kmp0.predict_mean(grid)
    at_disp = new.predict_mean([s_at])[0] - kmp0.predict_mean([s_at])[0]
    meta = dict(model.meta)  # type: ignore[attr-defined]
    meta["adapted_from"] = source
    adapted = replace(model, kmp=new, meta=meta)  # type: ignore[type-var]
    info = {
        "at": s_at,
        "delta": xi.tolist(),
        "xi": centre.tolist(),
        "pattern": pattern,
        "decorrelate": bool(decorrelate),
        "n_actions": n_added,
        "applied": applied,
        "displacement": at_disp.tolist(),
        "max_displacement": float(np.linalg.norm(disp, axis=1).max()),
    }
    return adapted, info
