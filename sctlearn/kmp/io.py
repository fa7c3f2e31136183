"""``*.kmp.npz`` model files (schema version 1).

A model file is a NumPy ``.npz`` archive of plain arrays (no pickles; read with
``allow_pickle=False``):

============================  =============  ==============================================
key                           shape / dtype  content
============================  =============  ==============================================
``format``                    str            ``"sctlearn.kmp"``
``schema_version``            int64          :data:`SCHEMA_VERSION`
``settings``                  str (JSON)     KMP parameters (kernel, ℓ, h, λ1, λ2, α)
``s``, ``mu``, ``sigma``      (N,) (N,D)     reference distribution (eq. 7.1–7.2)
                              (N,D,D)
``action_s``, ``action_xi``,  (P,) (P,D)     null-space actions applied (eq. 7.3, 7.6–7.8)
``action_decorrelated``       (P,) bool
``frame``                     str            frame the positions are expressed in
``object_class``              str            object class of that frame ("" if none)
``std_threshold``             float64        std threshold of the generalized cylinder
``meta``                      str (JSON)     provenance: demos, segment, adapted_from, …
============================  =============  ==============================================

Reloading refits the KMP on the stored reference and re-applies the actions, so a reloaded
model predicts the same means and covariances (round-off of the factorisation).
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from sctlearn.errors import InputFileError, SctlearnError, UnsupportedSchemaError
from sctlearn.io.atomic import atomic_path
from sctlearn.kmp.cylinder import DEFAULT_STD_THRESHOLD
from sctlearn.kmp.kmp import KMP

__all__ = ["SCHEMA_VERSION", "KMPModel", "save_model", "write_model", "load_model"]

#: Version of the ``*.kmp.npz`` layout written by this release.
SCHEMA_VERSION = 1
FORMAT = "sctlearn.kmp"
_KEYS = (
    "format",
    "schema_version",
    "settings",
    "s",
    "mu",
    "sigma",
    "action_s",
    "action_xi",
    "action_decorrelated",
    "frame",
    "object_class",
    "std_threshold",
    "meta",
)


@dataclass
class KMPModel:
    """A KMP with what a skill needs to use it.

    Attributes
    ----------
    kmp : KMP
        Fitted (possibly adapted) model.
    frame : str
        Frame the positions are expressed in (e.g. ``"target"``: the target object's frame).
    object_class : str
        Object class of that frame (``""`` if none).
    std_threshold : float
        Std threshold of the generalized cylinder (skill parameter, §7.4.1).
    meta : dict
        JSON-ready provenance.
    """

    kmp: KMP
    frame: str = "world"
    object_class: str = ""
    std_threshold: float = DEFAULT_STD_THRESHOLD
    meta: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """Settings, N, D, frame, extent and std threshold (the ``kmp show --json`` shape)."""
        k = self.kmp
        mean = k.predict_mean(np.linspace(0.0, 1.0, 201))
        return {
            "schema_version": SCHEMA_VERSION,
            "settings": k.get_params(),
            "n_inputs": int(k.n_inputs_),
            "n_dims": int(k.n_dims_),
            "frame": self.frame,
            "object_class": self.object_class,
            "std_threshold": float(self.std_threshold),
            "extent": {"min": mean.min(0).tolist(), "max": mean.max(0).tolist()},
            "path_length": float(np.linalg.norm(np.diff(mean, axis=0), axis=1).sum()),
            "n_actions": int(k.action_s_.size),
            "meta": self.meta,
        }


def save_model(path: str | os.PathLike[str], model: KMPModel) -> None:
    """Write ``model`` atomically to ``path`` (``*.kmp.npz``)."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        write_model(fh, model)


def write_model(fh: BinaryIO, model: KMPModel) -> None:
    """Write ``model`` as a ``*.kmp.npz`` archive to the open binary file ``fh``, at once
    (:func:`save_model` goes through :func:`~sctlearn.io.atomic.atomic_path`, whose rename
    an enclosing output group defers)."""
    k = model.kmp
    k._check_fitted()
    arrays: dict[str, np.ndarray] = {
        "format": np.array(FORMAT),
        "schema_version": np.array(SCHEMA_VERSION, dtype=np.int64),
        "settings": np.array(json.dumps(k.get_params())),
        "s": k.s_,
        "mu": k.mu_,
        "sigma": k.sigma_,
        "action_s": k.action_s_,
        "action_xi": k.action_xi_,
        "action_decorrelated": k.action_decorrelated_,
        "frame": np.array(str(model.frame)),
        "object_class": np.array(str(model.object_class)),
        "std_threshold": np.array(float(model.std_threshold)),
        "meta": np.array(json.dumps(model.meta, default=str)),
    }
    np.savez(fh, **arrays)


def load_model(path: str | os.PathLike[str]) -> KMPModel:
    """Read a ``*.kmp.npz`` model file.

    Raises
    ------
    InputFileError
        Missing, truncated or corrupted file, a pickle inside, missing keys.
    UnsupportedSchemaError
        Another format or schema version.
    """
    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"{p}: no such file")
    if not zipfile.is_zipfile(p):
        raise InputFileError(f"{p}: truncated or corrupted KMP model (not an .npz archive)")
    try:
        with np.load(p, allow_pickle=False) as z:
            names = set(z.files)
            if "format" not in names or "schema_version" not in names:
                raise InputFileError(f"{p}: not a sctlearn KMP model (no format/schema_version)")
            fmt = str(z["format"][()])
            if fmt != FORMAT:
                raise UnsupportedSchemaError(f"{p}: format {fmt!r} is not {FORMAT!r}")
            version = int(z["schema_version"][()])
            if version != SCHEMA_VERSION:
                raise UnsupportedSchemaError(
                    f"{p}: KMP model schema_version {version}, this sctlearn reads {SCHEMA_VERSION}"
                )
            missing = [k for k in _KEYS if k not in names]
            if missing:
                raise InputFileError(f"{p}: KMP model lacks {', '.join(missing)}")
            data = {k: z[k] for k in _KEYS}
    except SctlearnError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc):
            raise InputFileError(f"{p}: contains pickled objects (refused)") from None
        raise InputFileError(f"{p}: corrupted KMP model ({exc})") from None
    except (zipfile.BadZipFile, OSError, EOFError, KeyError) as exc:
        raise InputFileError(f"{p}: truncated or corrupted KMP model ({exc})") from None
    try:
        settings = json.loads(str(data["settings"][()]))
        meta = json.loads(str(data["meta"][()]))
    except json.JSONDecodeError as exc:
        raise InputFileError(f"{p}: corrupted settings ({exc.msg})") from None
    try:
        kmp = KMP(**settings).fit_reference(data["s"], data["mu"], data["sigma"])
        if data["action_s"].size:
            kmp.add_actions(
                data["action_s"], data["action_xi"], decorrelate=data["action_decorrelated"]
            )
    except SctlearnError as exc:
        raise InputFileError(f"{p}: invalid KMP model ({exc})") from None
    except TypeError as exc:
        raise InputFileError(f"{p}: invalid KMP settings ({exc})") from None
    return KMPModel(
        kmp,
        frame=str(data["frame"][()]),
        object_class=str(data["object_class"][()]),
        std_threshold=float(data["std_threshold"][()]),
        meta=meta,
    )
