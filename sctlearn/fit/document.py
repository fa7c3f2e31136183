"""Reading a ``fits.json`` (the document ``sctlearn fit`` writes) with its fields checked.

Every consumer (``sctlearn build``, the main job) goes through :func:`check_fits_document`, so
a hand-edited or damaged document is one path-qualified error
(``fits.json: segments[2].surfaces[0].params: Cone: aperture_angle must be finite and > 0``)
instead of a ``KeyError`` deep inside the skill builder.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from sctlearn.constraints import base as constraints
from sctlearn.errors import FitError, ModelError
from sctlearn.fit.kmp_volume import KMP, check_kmp_row
from sctlearn.textfiles import read_json

__all__ = ["check_fits_document", "read_fits"]


def _real(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _check_model_row(r: Any, where: str) -> None:
    if not isinstance(r, dict):
        raise FitError(f"{where}: expected an object with 'model', 'cost' and 'params'")
    name = r.get("model")
    if not isinstance(name, str):
        raise FitError(f"{where}.model: expected a model name, got {name!r}"[:200])
    if not (_real(r.get("cost")) and r["cost"] >= 0):
        raise FitError(f"{where}.cost: expected a finite number >= 0, got {r.get('cost')!r}"[:200])
    params = r.get("params")
    if not isinstance(params, dict):
        raise FitError(f"{where}.params: expected an object, got {params!r}"[:200])
    if name == KMP:
        check_kmp_row(params, where)
        return
    rng = params.get("range")
    if rng is not None and not (
        isinstance(rng, list) and len(rng) == 2 and all(_real(x) for x in rng) and rng[0] <= rng[1]
    ):
        raise FitError(f"{where}.params.range: expected [lo, hi] in m, got {rng!r}"[:200])
    spec = {"model": name, "params": params}
    if isinstance(r.get("projection"), str):
        spec["projection"] = r["projection"]
    try:  # the model checks its own geometry (unit vectors, positive radii, finite numbers)
        constraints.from_dict(spec)
    except ModelError as exc:
        raise FitError(f"{where}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise FitError(f"{where}.params: {name}: {exc}"[:300]) from None


def check_fits_document(d: Any, where: str | Path = "fits") -> dict[str, Any]:
    """Check the structure and every fitted model of a fits document; return it unchanged.

    Parameters
    ----------
    d
        The parsed document.
    where
        Name used in messages (usually the file path).

    Raises
    ------
    FitError
        Naming the field at fault, e.g. ``fits.json: segments[1].suggested.surface: …``.
    """
    if not isinstance(d, dict) or not isinstance(d.get("segments"), list):
        raise FitError(f"{where}: not a fits document (no 'segments' list; use 'sctlearn fit')")
    for i, row in enumerate(d["segments"]):
        w = f"{where}: segments[{i}]"
        if not isinstance(row, dict):
            raise FitError(f"{w}: expected an object")
        for key in ("index", "n_poses"):
            if not _count(row.get(key)):
                raise FitError(f"{w}.{key}: expected a non-negative integer, got {row.get(key)!r}")
        names = set()
        for table in ("surfaces", "volumes"):
            rows = row.get(table, [])
            if not isinstance(rows, list):
                raise FitError(f"{w}.{table}: expected a list, got {rows!r}"[:200])
            for j, r in enumerate(rows):
                _check_model_row(r, f"{w}.{table}[{j}]")
                names.add(r["model"])
        sug = row.get("suggested", {})
        if sug is None:
            sug = {}
        if not isinstance(sug, dict):
            raise FitError(f"{w}.suggested: expected {{surface: NAME, volume: NAME}}")
        for kind in ("surface", "volume"):
            v = sug.get(kind)
            if v is not None and (not isinstance(v, str) or v not in names):
                raise FitError(f"{w}.suggested.{kind}: {v!r} is not a model of its fit table")
    return d


def read_fits(path: str | Path) -> dict[str, Any]:
    """Read and check a ``fits.json`` (see :func:`check_fits_document`)."""
    return check_fits_document(read_json(path), path)
