"""KMP models in skills: the generalized cylinder of a ``kmp`` active constraint (§7.3.1).

A skill names a ``*.kmp.npz`` file (:mod:`sctlearn.kmp.io`); validation and every
:class:`~sctlearn.sct.SkillInstance` that uses it share one loaded model and one
:class:`~sctlearn.kmp.cylinder.GeneralizedCylinder` per (file, std threshold), re-read when
the file changes on disk.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from sctlearn.errors import InputFileError, ModelError
from sctlearn.kmp.cylinder import GeneralizedCylinder
from sctlearn.kmp.io import KMPModel, load_model

__all__ = ["load_cylinder"]


def load_cylinder(
    path: str | os.PathLike[str], std_threshold: float | None = None
) -> tuple[KMPModel, GeneralizedCylinder]:
    """The model in ``path`` and its generalized cylinder (cached per file version).

    Parameters
    ----------
    path : path
        A ``*.kmp.npz`` model file fitted on 3-D positions (metres).
    std_threshold : float, optional
        Std threshold ``c`` of the ellipses; default the one stored in the file.

    Raises
    ------
    InputFileError
        Missing, truncated or corrupted file (see :func:`~sctlearn.kmp.io.load_model`).
    UnsupportedSchemaError
        Another format or schema version.
    ModelError
        The model is not 3-D, or its mean does not move (no directrix).
    """
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        raise InputFileError(f"{p}: no such file") from None
    return _cached(str(p.resolve()), st.st_mtime_ns, st.st_size, std_threshold)


@lru_cache(maxsize=32)
def _cached(
    path: str, mtime_ns: int, size: int, std_threshold: float | None
) -> tuple[KMPModel, GeneralizedCylinder]:
    model = load_model(path)
    d = int(getattr(model.kmp, "n_dims_", 0))
    if d != 3:
        raise ModelError(
            f"{Path(path).name}: a kmp constraint needs a model of 3-D positions, this one has {d}"
        )
    c = model.std_threshold if std_threshold is None else float(std_threshold)
    return model, GeneralizedCylinder(model.kmp, std_threshold=c)
