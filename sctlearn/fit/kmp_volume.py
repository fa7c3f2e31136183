"""The KMP generalized cylinder (§7.3.1, Algorithm 4) as a row of a fits document's volumes.

``sctlearn fit --models …,KMP`` fits, per segment of a ``segments.json``, a KMP on the
segment's demonstrations (:func:`sctlearn.kmp.pipeline.fit_segment`, the same fit as
``sctlearn kmp fit``), grows its generalized cylinder and scores it with the volume cost of
eq. 6.3 — mean pose distance (eq. 6.1; the tube's projection keeps the orientation) plus
``β·volume`` — on the poses the CMA-ES volumes are scored on, so it ranks beside them. The
model is written beside ``fits.json`` as ``<fits stem>.seg<K>.kmp.npz`` (:func:`write_fits`,
one output group with the document).

The KMP row has no BIC: the tube is not a parametric density of the poses on the footing of
:func:`sctlearn.fit.ranking.information` (its width is ``c`` standard deviations of the same
data, so ``ln V`` would reward it for the data it was grown from), and it is never the
suggested volume. Choosing it is the designer's call (``sctlearn build --select K=KMP``).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sctlearn import se3
from sctlearn.errors import FitError, ModelError, SegmentationError
from sctlearn.fit.specs import FitData

__all__ = ["KMP", "kmp_file_name", "fit_kmp_row", "check_kmp_row", "write_fits"]

#: Name of the generalized-cylinder row in ``--models`` and in the document.
KMP = "KMP"


def kmp_file_name(stem: str, segment: int) -> str:
    """``<stem>.seg<K>.kmp.npz``: the model file of segment ``K`` beside ``<stem>.json``."""
    return f"{stem}.seg{int(segment)}.kmp.npz"


def _gmm_params(n_components: int, dims: int = 4) -> int:
    """Free parameters of the GMM the KMP reference comes from (phase + 3 positions):
    weights, means and full covariances, ``K·(1 + D + D(D+1)/2) − 1``."""
    return n_components * (1 + dims + dims * (dims + 1) // 2) - 1


def fit_kmp_row(
    document: Any,
    segment: int,
    data: FitData,
    *,
    beta: float,
    file: str,
    object_class: str | None = None,
    std_threshold: float | None = None,
    seed: int = 0,
) -> tuple[dict[str, Any], Any]:
    """Fit the KMP of one segment and the fits-document row of its generalized cylinder.

    Parameters
    ----------
    document : SegmentDocument or None
        The segments document the segment comes from (None: the input was not segmented,
        and a KMP cannot be fitted — :class:`FitError`).
    segment : int
        Segment index.
    data : FitData
        The segment's poses as the CMA-ES models see them (the cost is on ``data.idx``).
    beta : float
        β of eq. 6.3 (m⁻²).
    file : str
        Name of the model file, relative to the folder of ``fits.json``.
    object_class, std_threshold, seed
        Stored in the model (``std_threshold`` default
        :data:`sctlearn.kmp.cylinder.DEFAULT_STD_THRESHOLD`); ``seed`` seeds the GMM.

    Returns
    -------
    row : dict
        ``{"model": "KMP", "cost", "bic": None, "loglik": None, "params": {"file",
        "std_threshold", "n_reference", "frame", "object_class"}, "dofs": [3, 3], "n_params",
        "projection": "inside", "volume", "fit_seconds"}``.
    model : KMPModel
        To be saved as ``file`` (:func:`write_fits`).

    Raises
    ------
    FitError
        No segments document, fewer demonstrations than GMM components, or a KMP whose mean
        does not move (no directrix), each prefixed ``KMP:``.
    """
    from sctlearn.kmp.cylinder import GeneralizedCylinder
    from sctlearn.kmp.pipeline import fit_segment

    if document is None:
        raise FitError(
            "KMP: needs the demonstrations of a segments.json segment "
            "(this input has one recording per segment)"
        )
    t0 = time.perf_counter()
    try:
        model, _ = fit_segment(
            document,
            segment,
            object_class=object_class or "",
            std_threshold=std_threshold,
            random_state=seed,
        )
        gc = GeneralizedCylinder(model.kmp, std_threshold=model.std_threshold)
    except (FitError, ModelError, SegmentationError) as exc:
        raise FitError(f"KMP: {exc}") from None
    idx = data.idx
    H = se3.make_pose(data.R[idx], data.p[idx])
    row = {
        "model": KMP,
        "cost": gc.cost(H, beta=beta),
        "bic": None,
        "loglik": None,
        "params": {
            "file": file,
            "std_threshold": float(model.std_threshold),
            "n_reference": int(model.kmp.n_inputs_),
            "frame": str(model.frame),
            "object_class": model.object_class or None,
        },
        "dofs": [3, 3],
        "n_params": _gmm_params(int(model.meta.get("n_components", 2))),
        "projection": "inside",
        "volume": gc.volume(),
        "fit_seconds": round(time.perf_counter() - t0, 4),
    }
    return row, model


def check_kmp_row(params: Mapping[str, Any], where: str) -> None:
    """Check the ``params`` of a KMP row (the model file itself need not exist).

    Raises
    ------
    FitError
        Naming the field at fault.
    """
    import math

    f = params.get("file")
    if not isinstance(f, str) or not f.endswith(".kmp.npz") or Path(f).is_absolute():
        raise FitError(f"{where}.params.file: expected a relative *.kmp.npz name, got {f!r}"[:200])
    c = params.get("std_threshold")
    if not (isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) and c > 0):
        raise FitError(f"{where}.params.std_threshold: expected a number > 0, got {c!r}"[:200])
    n = params.get("n_reference")
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 2):
        raise FitError(f"{where}.params.n_reference: expected an integer >= 2, got {n!r}"[:200])
    if not isinstance(params.get("frame"), str):
        raise FitError(f"{where}.params.frame: expected a frame name")
    oc = params.get("object_class")
    if oc is not None and not isinstance(oc, str):
        raise FitError(f"{where}.params.object_class: expected a class name or null")


def write_fits(report: Any, out: str | Path) -> list[Path]:
    """Write ``fits.json`` and the ``*.kmp.npz`` models its KMP rows name, all or nothing
    (one :func:`sctlearn.io.atomic.output_group`). Returns the paths written."""
    from sctlearn.io.atomic import output_group, write_json
    from sctlearn.kmp.io import save_model

    out = Path(out)
    written = [out]
    with output_group():
        write_json(out, report.document)
        for name, model in sorted(report.kmp_models.items()):
            path = out.parent / name
            save_model(path, model)
            written.append(path)
    return written
