"""One state of a skill, bound to the object frame of demonstrated segments (thesis §6.3.5).

The transfer metrics ask a known state ``q`` two questions about demonstrated poses, which
are object-centric (expressed in the frame of the demo's ``--object``): where do the state's
active constraints put this pose (``project_q``, eq. 6.4), and where would this command take
the end-effector from this pose (``step_q``, Algorithm 3). :class:`StateProbe` answers both
with the SCT runtime (:class:`~sctlearn.sct.SkillInstance`), after binding the skill's
entities to the demonstrated object placed at the identity:

* the entity whose class the demo object is (or whose frames it has, e.g. a door handle for
  a state written for a drawer handle: both are ``_handle`` frames) is bound to the demo
  object, with the demo object's own frames and attributes;
* other entities are bound to instances of their class in a world file (default the bundled
  ``kitchen.yaml``), expressed relative to the demo object's pose in that world; the user
  (wheelchair) frame likewise.

The look-ahead calls use the runtime's batched forms (:meth:`SkillInstance.preview_batch` /
:meth:`~SkillInstance.project_batch`); ``batched=False`` calls the one-pose forms in a loop
(the reference the batched path is tested against).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import FrameError, ModelError, SctlearnError, WorldError
from sctlearn.sct import ObjectDatabase, Skill, SkillInstance, WorldModel, library_dir
from sctlearn.sct.odb import Instance, ObjectClass

__all__ = [
    "SegmentFrame",
    "StateProbe",
    "Binding",
    "bind_skill",
    "default_world",
    "demo_object_class",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SegmentFrame:
    """The frame demonstrated poses are expressed in.

    Attributes
    ----------
    object_id : str or None
        The demo's ``--object`` instance id (``"cabinet_door$0"``); None when the poses are not
        object-centric (world or robot base frame).
    object_class : str or None
        Object-database class of that object (resolved from a world file, or given).
    """

    object_id: str | None
    object_class: str | None = None


def default_world(odb: ObjectDatabase | None = None) -> WorldModel:
    """The bundled kitchen (``library/worlds/kitchen.yaml``), where the demos were recorded."""
    return WorldModel.from_yaml(library_dir() / "worlds" / "kitchen.yaml", odb)


def demo_object_class(object_id: str, world: WorldModel) -> str | None:
    """Class of the demonstrated object: its instance in ``world``, else the id's prefix
    (``"red_mug$0"`` → ``red_mug``) when that is a class of the object database."""
    if object_id in world:
        return world.get(object_id).cls.name
    prefix = object_id.split("$", 1)[0]
    return prefix if prefix in world.odb else None


@dataclass(frozen=True)
class Binding:
    """Entities of a skill bound in the segment's object frame.

    Attributes
    ----------
    world : WorldModel
        Instances posed relative to the demo object (which sits at the identity).
    bindings : dict
        Entity name → instance id.
    entity : str
        The entity bound to the demonstrated object.
    """

    world: WorldModel
    bindings: dict[str, str]
    entity: str


def _as_entity_class(demo_cls: ObjectClass, entity_cls: str | None) -> ObjectClass:
    """The demo object's class seen as the entity's class (its own frames and attributes)."""
    if entity_cls is None or demo_cls.is_a(entity_cls):
        return demo_cls
    return dataclasses.replace(demo_cls, ancestors=(*demo_cls.ancestors, entity_cls))


def _compatible(skill: Skill, entity: str, demo_cls: ObjectClass, odb: ObjectDatabase) -> bool:
    """The demo object can stand for the entity: it is of the entity's class, or of a sibling
    class (same parent, e.g. a door handle for a drawer handle: both are ``_handle``) that
    has every frame the skill uses."""
    es = skill.entities[entity]
    if es.attached:
        return False
    if es.cls is None or demo_cls.is_a(es.cls):
        return True
    if es.cls not in odb:
        return False
    parent = odb.get(es.cls).parent
    used = skill.frames_used().get(entity, set())
    return parent is not None and demo_cls.is_a(parent) and used <= set(demo_cls.frames)


def bind_skill(skill: Skill, frame: SegmentFrame, world: WorldModel | None = None) -> Binding:
    """Bind ``skill``'s entities in the object frame ``frame`` of the segments.

    Parameters
    ----------
    skill : Skill
    frame : SegmentFrame
        Object id and class the segment poses are expressed in.
    world : WorldModel, optional
        Where the other entities and the user frame are taken from (default: the bundled
        kitchen).

    Raises
    ------
    FrameError
        When the poses are not object-centric, the object's class is unknown, or no entity of
        the skill can stand for the demonstrated object ("segments in another object frame than
        the skill's entities").
    """
    world = world if world is not None else default_world()
    odb = world.odb
    name = skill.name
    if frame.object_id is None:
        raise FrameError(
            f"skill {name!r}: the segments are not in an object frame (segment with --object "
            "NAME so that their poses are object-centric)"
        )
    cname = frame.object_class or demo_object_class(frame.object_id, world)
    if cname is None or cname not in odb:
        raise FrameError(
            f"segments are in the frame of {frame.object_id!r}, whose object class is unknown "
            "(give --object-class CLASS)"
        )
    demo_cls = odb.get(cname)
    candidates = [e for e in skill.entities if _compatible(skill, e, demo_cls, odb)]
    if not candidates:
        wanted = ", ".join(
            f"{e} ({s.cls or 'any class'})" for e, s in skill.entities.items() if not s.attached
        )
        raise FrameError(
            f"segments are in the frame of {frame.object_id!r} (class {cname}), which is not "
            f"an object of skill {name!r}'s entities ({wanted or 'none'})"
        )
    entity = "target" if "target" in candidates else candidates[0]
    obj2world = world.pose(frame.object_id) if frame.object_id in world else None
    world2obj = np.eye(4) if obj2world is None else se3.inv(obj2world)
    local = WorldModel(odb, user2world=world2obj @ world.user2world)
    local.data = world.data
    local.add(
        Instance(
            frame.object_id, _as_entity_class(demo_cls, skill.entities[entity].cls), np.eye(4), {}
        )
    )
    bindings = {entity: frame.object_id}
    for en, es in skill.entities.items():
        if en == entity:
            continue
        pool = [i for i in world.instances.values() if es.cls is None or i.cls.is_a(es.cls)]
        pool = [i for i in pool if i.id != frame.object_id]
        if not pool:
            raise FrameError(
                f"skill {name!r}: entity {en!r} (class {es.cls}) has no instance in the world "
                f"to place relative to {frame.object_id!r}"
            )
        inst = pool[0]
        if obj2world is None and not es.attached:
            raise FrameError(
                f"skill {name!r}: entity {en!r} cannot be placed relative to "
                f"{frame.object_id!r}, which is not in the world file"
            )
        local.add(Instance(inst.id, inst.cls, world2obj @ inst.obj2world, dict(inst.extra)))
        bindings[en] = inst.id
    return Binding(local, bindings, entity)


class StateProbe:
    """State ``q`` of a skill as a pure look-ahead function in the segment's object frame.

    Parameters
    ----------
    skill : Skill
        A loaded (flattened) skill.
    state : str
        The state to probe.
    binding : Binding
        From :func:`bind_skill`.
    ee_start : array_like (4, 4)
        ``EE.START_OF_STATE`` for the state's frames (the first pose of the segment).

    Attributes
    ----------
    has_constraints : bool
        Whether the state has active constraints (without, L_AC is 0 by definition).
    k_trans, k_rot : float
        The state's velocity limits (m/s, rad/s).
    """

    def __init__(self, skill: Skill, state: str, binding: Binding, ee_start: npt.ArrayLike) -> None:
        self.skill_name = skill.name
        self.state = state
        st = skill.state(state)
        self.has_constraints = bool(st.active_constraints)
        params = skill.parameters_of(state)
        self.k_trans = float(params["k_trans"])
        self.k_rot = float(params["k_rot"])
        sk = dataclasses.replace(skill, start=state)
        try:
            self.inst = SkillInstance(sk, binding.world, binding.bindings, ee_start)
        except WorldError as exc:
            raise FrameError(f"skill {skill.name!r}, state {state!r}: {exc}") from None

    @property
    def label(self) -> str:
        return f"{self.skill_name}.{self.state}"

    def _guard(self, fn, *args):
        try:
            return fn(*args)
        except SctlearnError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(
                f"{self.label}: its constraints cannot be resolved in the segment's object frame "
                f"({type(exc).__name__}: {exc})"
            ) from None

    def project(self, H: npt.ArrayLike) -> NDArray[np.float64]:
        """``project_q`` (eq. 6.4): the poses (N, 4, 4) projected by the state's active
        constraints, without velocity limits."""
        Hs = se3.check_poses(H, "H", batch=True)
        if not self.has_constraints:
            return Hs.copy()
        return self._guard(self.inst.project_batch, Hs)

    def step(
        self, U: npt.ArrayLike, H: npt.ArrayLike, dt: float, batched: bool = True
    ) -> NDArray[np.float64]:
        """``step_q`` of Algorithm 3 for K candidate commands: the SCT target (K, 4, 4) each
        command ``U[k]`` (K, 3) gives from ``H`` (4, 4) — map → limit → project → limit (§4.5).

        ``batched=False`` calls :meth:`SkillInstance.preview` once per candidate (the reference
        the batched path is tested and benchmarked against)."""
        U = np.asarray(U, dtype=np.float64)
        H = np.asarray(H, dtype=np.float64)
        if batched:
            return self._guard(lambda: self.inst.preview_batch(U, H, dt=dt))
        return self._guard(lambda: np.stack([self.inst.preview(u, H, dt=dt) for u in U]))


def load_world(path: str | Path | None, odb: ObjectDatabase | None = None) -> WorldModel:
    """A world file, or the bundled kitchen when ``path`` is None."""
    if path is None:
        return default_world(odb)
    return WorldModel.from_yaml(path, odb)


def describe(binding: Binding) -> dict[str, Any]:
    """JSON-able summary of a binding (entity → instance id and class)."""
    return {
        en: {"instance": iid, "class": binding.world.get(iid).cls.name}
        for en, iid in binding.bindings.items()
    }
