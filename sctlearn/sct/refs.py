"""Typed keyword values of explicit constraint models in skill files (thesis §4.3, Algorithm 2).

A model keyword in a skill file is a number, a list of numbers, a frame reference
(``{origin_frame: target.hinge_frame, axis: Z}``) or an object attribute
(``{attribute: target.radius}``). Before a model is built each value becomes one of the
small frozen classes below; every class answers the same questions:

* :meth:`KwargRef.resolve` — the value in world coordinates at one instant (``ctx``) with the
  end-effector pose ``EE`` = ``ee``;
* :meth:`KwargRef.to_local` — that value expressed in the model's reference frame;
* :meth:`KwargRef.placeholder` — a stand-in of the right shape for static checks;
* :meth:`KwargRef.moves_with_ee` — whether it depends on ``EE`` (a different value per pose);
* :meth:`KwargRef.frames` — the frame references it reads.

Model-specific skill-file forms (a Cone's ``point`` is its ``apex``; a Prismatic's
``origin``/``axis`` give ``point``, ``direction`` and ``orientation``) are registered per model
in :data:`SKILL_FORMS`, keyed by the model's declared ``name``.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import SkillError
from sctlearn.sct.frames import AXES, FrameSpec, split_name

if TYPE_CHECKING:
    from sctlearn.sct.frames import FrameContext

__all__ = [
    "KwargRef",
    "Constant",
    "FrameValue",
    "OriginPosition",
    "OriginAxis",
    "OriginQuaternion",
    "Attribute",
    "SKILL_FORMS",
    "as_ref",
    "model_kwargs",
]


def _spec_moves(spec: FrameSpec, attached: Collection[str]) -> bool:
    return any(n == "EE" or split_name(n)[0] in attached for n in spec.names())


@dataclass(frozen=True)
class KwargRef:
    """Base of the keyword values; a plain value (:class:`Constant`) reads no frame."""

    def resolve(
        self, ctx: FrameContext, ee: NDArray[np.float64], attrs: dict[str, dict[str, Any]]
    ) -> Any:  # pragma: no cover - every subclass overrides
        raise NotImplementedError

    def to_local(
        self,
        value: Any,
        world2ref: NDArray[np.float64],
        ctx: FrameContext,
        ee: NDArray[np.float64],
    ) -> Any:
        """``value`` (from :meth:`resolve`) in the reference frame: unchanged unless a frame."""
        return value

    def placeholder(self) -> Any:  # pragma: no cover - every subclass overrides
        raise NotImplementedError

    def frames(self) -> tuple[FrameSpec, ...]:
        """The frame references the value reads."""
        return ()

    def moves_with_ee(self, attached: Collection[str]) -> bool:
        """True when the value depends on ``EE`` (directly or through an attached entity)."""
        return any(_spec_moves(s, attached) for s in self.frames())


@dataclass(frozen=True)
class _SpecRef(KwargRef):
    """A value read from one frame reference ``spec``."""

    spec: FrameSpec

    def frames(self) -> tuple[FrameSpec, ...]:
        return (self.spec,)


@dataclass(frozen=True)
class Constant(KwargRef):
    """A number, string or list of numbers (lists become float arrays)."""

    value: Any

    def resolve(self, ctx, ee, attrs) -> Any:
        v = self.value
        return np.asarray(v, dtype=np.float64) if isinstance(v, tuple) else v

    def placeholder(self) -> Any:
        return self.resolve(None, None, {})


@dataclass(frozen=True)
class FrameValue(_SpecRef):
    """A frame reference as written: a pose (4, 4), or a 3-vector when it has an ``axis``
    (``position`` is a point, ``X`` … ``-Z`` a direction)."""

    def resolve(self, ctx, ee, attrs) -> NDArray[np.float64]:
        return ctx.value(self.spec, ee)

    def to_local(self, value, world2ref, ctx, ee):
        if self.spec.axis is None:
            return world2ref @ value
        if self.spec.axis == "position":
            return world2ref[:3, :3] @ value + world2ref[:3, 3]
        return world2ref[:3, :3] @ value

    def placeholder(self) -> NDArray[np.float64]:
        if self.spec.axis == "position":
            return np.zeros(3)
        if self.spec.axis is not None:
            i, s = AXES[self.spec.axis]
            return s * np.eye(3)[i]
        return np.eye(4)


@dataclass(frozen=True)
class OriginPosition(_SpecRef):
    """The position (3,) of a frame's origin (a point)."""

    def resolve(self, ctx, ee, attrs) -> NDArray[np.float64]:
        return ctx.pose(self.spec, ee)[:3, 3].copy()

    def to_local(self, value, world2ref, ctx, ee):
        return world2ref[:3, :3] @ value + world2ref[:3, 3]

    def placeholder(self) -> NDArray[np.float64]:
        return np.zeros(3)


@dataclass(frozen=True)
class OriginAxis(_SpecRef):
    """One signed axis (3,) of a frame (a direction); ``axis`` is a key of :data:`AXES`."""

    axis: str

    def resolve(self, ctx, ee, attrs) -> NDArray[np.float64]:
        i, s = AXES[self.axis]
        return s * ctx.pose(self.spec, ee)[:3, i]

    def to_local(self, value, world2ref, ctx, ee):
        return world2ref[:3, :3] @ value

    def placeholder(self) -> NDArray[np.float64]:
        i, s = AXES[self.axis]
        return s * np.eye(3)[i]


@dataclass(frozen=True)
class OriginQuaternion(_SpecRef):
    """A frame's orientation as a quaternion (4,) in (x, y, z, w) order."""

    def resolve(self, ctx, ee, attrs) -> NDArray[np.float64]:
        return se3.quaternions_from_matrices(ctx.pose(self.spec, ee)[:3, :3])

    def to_local(self, value, world2ref, ctx, ee):
        R = world2ref[:3, :3] @ ctx.pose(self.spec, ee)[:3, :3]
        return se3.quaternions_from_matrices(R)

    def placeholder(self) -> NDArray[np.float64]:
        return np.array([0.0, 0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Attribute(KwargRef):
    """An attribute of a bound entity's object class (``{attribute: target.radius}``)."""

    entity: str
    name: str

    @classmethod
    def parse(cls, text: str) -> Attribute:
        """``"entity.attribute_name"`` → ``Attribute("entity", "attribute_name")``."""
        ent, name = split_name(text)
        return cls(ent, name or "")

    def resolve(self, ctx, ee, attrs) -> Any:
        return attrs[self.entity][self.name]

    def placeholder(self) -> float:
        return 1.0

    def label(self) -> str:
        return f"{self.entity}.{self.name}"


def as_ref(v: Any) -> KwargRef:
    """The typed form of a parsed keyword value (a :class:`FrameSpec` becomes a
    :class:`FrameValue`, anything that is not a reference a :class:`Constant`)."""
    if isinstance(v, KwargRef):
        return v
    if isinstance(v, FrameSpec):
        return FrameValue(v)
    return Constant(v)


def _cone_forms(kw: dict[str, Any]) -> dict[str, Any]:
    """Cone: the skill file's ``point`` is the apex."""
    if "point" in kw and "apex" not in kw:
        kw["apex"] = kw.pop("point")
    return kw


def _prismatic_forms(kw: dict[str, Any]) -> dict[str, Any]:
    """Prismatic: ``origin: FRAME`` (+ ``axis: X``) → the line through the frame's origin along
    that axis, and the frame's orientation as the reference orientation."""
    if "origin" not in kw:
        return kw
    origin = kw.pop("origin")
    axis = kw.pop("axis", Constant("X"))
    spec = origin.spec if isinstance(origin, FrameValue) else None
    if spec is None:
        raise SkillError(f"Prismatic: origin must be a frame reference, got {origin!r}")
    name = axis.value if isinstance(axis, Constant) else axis
    key = str(name).upper().lstrip("+")
    if key not in AXES:
        raise SkillError(f"Prismatic: unknown axis {name!r} (valid: X, Y, Z, -X, -Y, -Z)")
    kw["point"] = OriginPosition(spec)
    kw["direction"] = OriginAxis(spec, key)
    kw.setdefault("orientation", OriginQuaternion(spec))
    return kw


#: Model name → rewrite of the skill-file keyword forms into the constructor's names.
SKILL_FORMS: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {
    "Cone": _cone_forms,
    "Prismatic": _prismatic_forms,
}


def model_kwargs(model: str, kwargs: dict[str, Any]) -> dict[str, KwargRef]:
    """Typed constructor keywords of model ``model`` (its declared name) from parsed kwargs.

    Raises
    ------
    SkillError
        When a model-specific form is malformed; the message names ``model``.
    """
    kw = {k: as_ref(v) for k, v in kwargs.items()}
    forms = SKILL_FORMS.get(model)
    return forms(kw) if forms is not None else kw
