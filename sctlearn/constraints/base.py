"""The one interface of all constraint models (fitted and used at run time alike).

A constraint model is a geometric set in SE(3) or R³ that end-effector poses are projected onto
(thesis §4.3, §6.2). A model *describes geometry*: its constructor takes the geometric
parameters (keyword arguments named as in the JSON ``params``) and it has no learned state.
Fitting is :func:`sctlearn.fit.fitting.fit_model`, which returns a new model (so this package
never imports ``sctlearn.fit``). Models are not scikit-learn estimators (``sklearn.base.clone``
is not supported: constructors normalise their arguments, e.g. unit vectors).

* ``project(H)`` maps ``(N, 4, 4)`` poses to the closest poses satisfying the model;
* ``distance(H)`` gives ``(N,)`` distances (metres, eq. 6.1 style where orientation matters);
* ``volume()`` gives the enclosed volume (m³) of volume models, 0 for surfaces;
* ``to_dict()`` / ``from_dict()`` round-trip ``{"model": NAME, "params": {...}}``.

``projection`` selects, for volume models, whether poses are projected onto the ``surface``,
kept ``inside`` (projected only when outside) or kept ``outside``.
"""

from __future__ import annotations

import difflib
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn.errors import ModelError

__all__ = ["ConstraintModel", "register", "get_model_class", "model_names", "from_dict"]

_REGISTRY: dict[str, type[ConstraintModel]] = {}

#: How a volume model projects poses (§6.2.2): onto its surface, or pulls them inside/outside.
PROJECTIONS = ("surface", "inside", "outside")
#: Weight of the volume in the volume cost (thesis eq. 6.3, §6.4.1).
BETA = 0.4


class ConstraintModel(ABC):
    """Base class of constraint models.

    Class attributes
    ----------------
    name : str
        Model name as used in skill files and JSON (``"Plane"``, ``"Prismatic"``, …).
    kind : str
        ``"surface"`` or ``"volume"`` (the ranking class of §6.2).
    dofs : tuple of int
        (translational, rotational) degrees of freedom left free by the model.
    min_points : int
        Fewest poses a fit needs.
    """

    name: ClassVar[str] = ""
    kind: ClassVar[str] = "surface"
    dofs: ClassVar[tuple[int, int]] = (3, 3)
    min_points: ClassVar[int] = 1
    uses_orientation: ClassVar[bool] = False

    projection: str = "surface"

    @abstractmethod
    def project(self, H: npt.ArrayLike) -> NDArray[np.float64]:
        """Closest poses ``(N, 4, 4)`` that satisfy the constraint."""

    @abstractmethod
    def distance(self, H: npt.ArrayLike) -> NDArray[np.float64]:
        """Distances ``(N,)`` of poses ``(N, 4, 4)`` to the constraint set."""

    def volume(self) -> float:
        """Enclosed volume in m³ (0 for surface models)."""
        return 0.0

    @abstractmethod
    def get_params(self) -> dict[str, Any]:
        """The model's parameters as JSON-ready values (keys as documented in docs/)."""

    def to_dict(self) -> dict[str, Any]:
        """``{"model": name, "params": {...}}`` (plus ``"projection"`` for volumes)."""
        out: dict[str, Any] = {"model": self.name, "params": self.get_params()}
        if self.kind == "volume":
            out["projection"] = self.projection
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ConstraintModel:
        """Rebuild a model from :meth:`to_dict` output."""
        return from_dict(d)

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({params})"


def register(cls: type[ConstraintModel]) -> type[ConstraintModel]:
    """Class decorator adding a model to the registry under ``cls.name``."""
    if not cls.name:
        raise TypeError(f"{cls.__qualname__} has no name")
    _REGISTRY[cls.name] = cls
    return cls


def model_names() -> list[str]:
    """Names of all registered models, sorted."""
    _load_builtin()
    return sorted(_REGISTRY)


def get_model_class(name: str) -> type[ConstraintModel]:
    """The model class registered as ``name`` (case-insensitive, ``_``/``-`` ignored)."""
    _load_builtin()
    key = name.replace("_", "").replace("-", "").lower()
    for n, cls in _REGISTRY.items():
        if n.replace("_", "").lower() == key:
            return cls
    names = model_names()
    close = difflib.get_close_matches(name, names, n=1, cutoff=0.6) or difflib.get_close_matches(
        name.lower(), [n.lower() for n in names], n=1, cutoff=0.6
    )
    hint = ""
    if close:
        match = next(n for n in names if n.lower() == close[0].lower())
        hint = f"did you mean {match!r}? "
    raise ModelError(f"unknown constraint model {name!r} ({hint}valid: {', '.join(names)})")


def from_dict(d: dict[str, Any]) -> ConstraintModel:
    """Build a model from ``{"model": NAME, "params": {...}, "projection": ...}``."""
    if not isinstance(d, dict) or "model" not in d:
        raise ModelError("constraint model dict needs a 'model' key")
    cls = get_model_class(str(d["model"]))
    params = dict(d.get("params", {}))
    if "projection" in d:
        params["projection"] = d["projection"]
    try:
        return cls(**params)
    except TypeError as exc:
        raise ModelError(f"{cls.name}: bad parameters ({exc})") from None


def _load_builtin() -> None:
    # importing the package registers the built-in models
    import sctlearn.constraints  # noqa: F401


def check_projection(projection: str, model: str) -> str:
    """Validate a ``projection`` keyword."""
    if projection not in PROJECTIONS:
        raise ModelError(
            f"{model}: projection must be one of {', '.join(PROJECTIONS)}, got {projection!r}"
        )
    return projection
