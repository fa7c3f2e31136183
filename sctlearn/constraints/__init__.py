"""Constraint models shared by the fitter (``sctlearn.fit``) and the SCT runtime.

Importing this package registers every built-in model; look them up by name with
:func:`get_model_class` or rebuild them with :func:`from_dict`. Surfaces (§6.2.1):
:class:`Plane`, :class:`Planar`, :class:`Line`, :class:`Prismatic`, :class:`ArcCircle`,
:class:`AxialRotation`; volumes (§6.2.2): :class:`Cone`, :class:`CurvedFunnel`,
:class:`Cylinder`, plus the workspace volumes :class:`Sphere` and :class:`Box`. The DoF
semantics of every model are tabulated in ``docs/constraints.md``.
"""

from sctlearn.constraints.base import (
    ConstraintModel,
    from_dict,
    get_model_class,
    model_names,
    register,
)
from sctlearn.constraints.surfaces import (
    ArcCircle,
    AxialRotation,
    Line,
    Planar,
    Plane,
    Prismatic,
)
from sctlearn.constraints.volumes import Box, Cone, CurvedFunnel, Cylinder, Sphere

#: The nine model classes of thesis §6.2 fitted by ``sctlearn fit`` (surfaces, then volumes).
FIT_SURFACES: tuple[str, ...] = (
    "Plane",
    "Planar",
    "Line",
    "Prismatic",
    "ArcCircle",
    "AxialRotation",
)
FIT_VOLUMES: tuple[str, ...] = ("Cone", "CurvedFunnel", "Cylinder")

__all__ = [
    "ConstraintModel",
    "from_dict",
    "get_model_class",
    "model_names",
    "register",
    "Plane",
    "Planar",
    "Line",
    "Prismatic",
    "ArcCircle",
    "AxialRotation",
    "Cone",
    "CurvedFunnel",
    "Cylinder",
    "Sphere",
    "Box",
    "FIT_SURFACES",
    "FIT_VOLUMES",
]
