"""Object database (classes with frames, grasp configurations, attributes, skills) and world model.

Object classes live in ``library/objects/*.yaml`` (one mapping of class name → class per file,
thesis §3.2.1, §4.4.2). A class may ``inherits`` one parent (single inheritance: ``red_mug`` ←
``_mug`` ← ``_container``); frames, configs and attributes of the parent are defaults that the
child overrides key by key, skills accumulate. Classes whose name starts with ``_`` are abstract
(skills bind to them; world instances use concrete classes).

A :class:`WorldModel` holds instances with ids such as ``red_mug$0``, their class and their pose
``obj2world``; skills are bound to instances at instantiation (``target``, ``grasped``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml
from numpy.typing import NDArray

from sctlearn import se3, textfiles
from sctlearn.errors import InputFileError, ObjectDatabaseError, SctlearnError, WorldError
from sctlearn.sct._fast import euler_to_matrix

__all__ = [
    "ObjectClass",
    "ObjectDatabase",
    "Instance",
    "WorldModel",
    "library_dir",
    "pose_from_yaml",
]

_CLASS_KEYS = {"inherits", "attributes", "frames", "configs", "skills", "description"}


def library_dir() -> Path:
    """The bundled ``library/`` directory (skills, objects, worlds).

    A source checkout (or editable install) uses the ``library/`` beside the package; a wheel
    install ships it under ``<prefix>/share/sctlearn/library`` (``pyproject.toml``
    ``data-files``). The environment variable ``SCTLEARN_LIBRARY`` overrides both.
    """
    from sctlearn._paths import data_dir

    return data_dir("library", "SCTLEARN_LIBRARY")


def read_text(path: Path) -> str:
    """The UTF-8 text of a skill / object / world file (:func:`sctlearn.textfiles.read_text`).

    Raises
    ------
    InputFileError
        ``PATH: no such file``, ``PATH: cannot read (REASON)``, ``PATH: not UTF-8 text (…)``.
    """
    return textfiles.read_text(path)


def yaml_error_message(where: str | Path, exc: yaml.YAMLError) -> str:
    """One-line ``WHERE: YAML syntax error at line L, column C: PROBLEM`` (1-based)."""
    mark = getattr(exc, "problem_mark", None)
    at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = getattr(exc, "problem", None) or "invalid YAML"
    return f"{where}: YAML syntax error{at}: {problem}"


def _load_yaml(path: Path, error: type[SctlearnError]) -> Any:
    # bounded: an alias bomb or 3 000-deep nesting is one error line, not a hang
    return textfiles.load_yaml(read_text(path), path, error)


def pose_from_yaml(
    d: Any, where: str, error: type[Exception] = ObjectDatabaseError
) -> NDArray[np.float64]:
    """Pose (4, 4) from ``{xyz: [3], rpy: [3]}`` or ``{xyz, yaw}`` (extrinsic XYZ, rad)."""
    if not isinstance(d, dict):
        raise error(f"{where}: expected {{xyz: [x, y, z], rpy: [r, p, y]}}, got {d!r}")
    unknown = set(d) - {"xyz", "rpy", "yaw"}
    if unknown:
        keys = ", ".join(sorted(map(str, unknown)))
        raise error(f"{where}: unknown pose {'key' if len(unknown) == 1 else 'keys'} {keys}")
    H = np.eye(4)
    if "xyz" in d:
        H[:3, 3] = _vec(d["xyz"], 3, f"{where}.xyz", error)
    if "rpy" in d and "yaw" in d:
        raise error(f"{where}: give either rpy or yaw, not both")
    if "rpy" in d:
        H[:3, :3] = euler_to_matrix(_vec(d["rpy"], 3, f"{where}.rpy", error))
    elif "yaw" in d:
        H[:3, :3] = euler_to_matrix(np.array([0.0, 0.0, _num(d["yaw"], f"{where}.yaw", error)]))
    return H


def _num(v: Any, where: str, error: type[Exception]) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise error(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _vec(v: Any, n: int, where: str, error: type[Exception]) -> NDArray[np.float64]:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise error(f"{where}: expected a list of {n} numbers, got {v!r}")
    return np.array([_num(x, f"{where}[{i}]", error) for i, x in enumerate(v)])


@dataclass(frozen=True)
class ObjectClass:
    """A resolved object class (inheritance applied).

    Attributes
    ----------
    name : str
    parent : str or None
    ancestors : tuple of str
        This class and its parents, nearest first (``("red_mug", "_mug", "_container")``).
    frames : dict of str → ndarray (4, 4)
        ``frame2obj`` poses relative to the object origin.
    configs : dict
        Grasp / finger configurations by name (``pre_grasp``, ``grasp``).
    attributes : dict
        Dimensions, mass, capacity, … (free-form; the simulator may add keys).
    skills : tuple of str
        Skills attached to the class (own and inherited).
    """

    name: str
    parent: str | None
    ancestors: tuple[str, ...]
    frames: dict[str, NDArray[np.float64]]
    configs: dict[str, dict[str, Any]]
    attributes: dict[str, Any]
    skills: tuple[str, ...]
    source: str = ""

    @property
    def abstract(self) -> bool:
        return self.name.startswith("_")

    def is_a(self, other: str) -> bool:
        """True when ``other`` is this class or one of its ancestors."""
        return other in self.ancestors


class ObjectDatabase:
    """Object classes with single inheritance, loaded from YAML files.

    Use :meth:`load` (a directory of ``*.yaml``, default ``library/objects``) or
    :meth:`from_dict` (one mapping of class name → class definition).
    """

    def __init__(self, classes: dict[str, ObjectClass]) -> None:
        self.classes = classes

    @classmethod
    def load(cls, dir: str | Path | None = None) -> ObjectDatabase:
        """Load every ``*.yaml`` file of ``dir`` (default: the bundled ``library/objects``).

        Raises
        ------
        ObjectDatabaseError
            On a YAML error, a duplicate class, an unknown parent, an inheritance cycle or a bad
            frame; the message names the file and class.
        """
        d = Path(dir) if dir is not None else library_dir() / "objects"
        if not d.is_dir():
            raise InputFileError(f"{d}: object database directory not found")
        raw: dict[str, tuple[dict[str, Any], str]] = {}
        for path in sorted(d.glob("*.yaml")) + sorted(d.glob("*.yml")):
            data = _load_yaml(path, ObjectDatabaseError)
            if data is None:
                continue
            if not isinstance(data, dict):
                raise ObjectDatabaseError(f"{path}: expected a mapping of class name to class")
            for name, body in data.items():
                if name in raw:
                    raise ObjectDatabaseError(
                        f"{path}: class {name!r} already defined in {raw[name][1]}"
                    )
                raw[str(name)] = (body if body is not None else {}, str(path.name))
        return cls._build(raw)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> ObjectDatabase:
        """Build from one mapping of class name → class definition."""
        return cls._build({str(k): (v if v is not None else {}, source) for k, v in data.items()})

    @classmethod
    def _build(cls, raw: dict[str, tuple[dict[str, Any], str]]) -> ObjectDatabase:
        for name, (body, src) in raw.items():
            if not isinstance(body, dict):
                raise ObjectDatabaseError(f"{src}: class {name!r}: expected a mapping")
            unknown = set(body) - _CLASS_KEYS
            if unknown:
                raise ObjectDatabaseError(
                    f"{src}: class {name!r}: unknown {'key' if len(unknown) == 1 else 'keys'} "
                    f"{', '.join(sorted(map(str, unknown)))}"
                    f" (valid: {', '.join(sorted(_CLASS_KEYS))})"
                )
        resolved: dict[str, ObjectClass] = {}

        def resolve(name: str, stack: tuple[str, ...]) -> ObjectClass:
            if name in resolved:
                return resolved[name]
            if name in stack:
                raise ObjectDatabaseError(f"inheritance cycle: {' -> '.join((*stack, name))}")
            body, src = raw[name]
            where = f"{src}: {name}"
            parent = body.get("inherits")
            if parent is not None:
                parent = str(parent)
                if parent not in raw:
                    raise ObjectDatabaseError(f"{where}.inherits: unknown class {parent!r}")
                base = resolve(parent, (*stack, name))
                frames = dict(base.frames)
                configs = {k: dict(v) for k, v in base.configs.items()}
                attributes = dict(base.attributes)
                skills = list(base.skills)
                ancestors: tuple[str, ...] = (name, *base.ancestors)
            else:
                frames, configs, attributes, skills, ancestors = {}, {}, {}, [], (name,)
            fr = body.get("frames") or {}
            if not isinstance(fr, dict):
                raise ObjectDatabaseError(f"{where}.frames: expected a mapping")
            for fname, fd in fr.items():
                frames[str(fname)] = pose_from_yaml(fd, f"{where}.frames.{fname}")
            cf = body.get("configs") or {}
            if not isinstance(cf, dict) or not all(isinstance(v, dict) for v in cf.values()):
                raise ObjectDatabaseError(f"{where}.configs: expected a mapping of name to mapping")
            configs.update({str(k): dict(v) for k, v in cf.items()})
            at = body.get("attributes") or {}
            if not isinstance(at, dict):
                raise ObjectDatabaseError(f"{where}.attributes: expected a mapping")
            attributes.update(at)
            sk = body.get("skills") or []
            if not isinstance(sk, list) or not all(isinstance(s, str) for s in sk):
                raise ObjectDatabaseError(f"{where}.skills: expected a list of skill names")
            skills += [s for s in sk if s not in skills]
            oc = ObjectClass(
                name, parent, ancestors, frames, configs, attributes, tuple(skills), src
            )
            resolved[name] = oc
            return oc

        for name in raw:
            resolve(name, ())
        return cls(resolved)

    def __contains__(self, name: object) -> bool:
        return name in self.classes

    def __iter__(self):
        return iter(self.classes)

    def get(self, name: str) -> ObjectClass:
        """The resolved class ``name``.

        Raises
        ------
        ObjectDatabaseError
            For an unknown class.
        """
        try:
            return self.classes[name]
        except KeyError:
            raise ObjectDatabaseError(
                f"unknown object class {name!r} (known: {', '.join(sorted(self.classes))})"
            ) from None

    def subclasses(self, name: str) -> list[str]:
        """Classes that are ``name`` or inherit from it."""
        return sorted(n for n, c in self.classes.items() if c.is_a(name))

    def skills_for(self, name: str) -> tuple[str, ...]:
        """Skills attached to a class (own and inherited)."""
        return self.get(name).skills


@dataclass
class Instance:
    """An object instance of the world model.

    Attributes
    ----------
    id : str
        ``class$index`` style id, e.g. ``red_mug$0``.
    cls : ObjectClass
    obj2world : ndarray (4, 4)
    extra : dict
        Keys of the world file the SCT engine does not interpret (``joint``, ``fill_ml`` …),
        kept for the simulator.
    """

    id: str
    cls: ObjectClass
    obj2world: NDArray[np.float64]
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def class_name(self) -> str:
        return self.cls.name


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_world_sections(data: dict[str, Any], source: str) -> None:
    """Types of a world file's top-level sections, before any code uses them."""
    for key in ("wheelchair", "user"):
        v = data.get(key)
        if v is not None and not isinstance(v, dict):
            raise WorldError(f"{source}: {key}: expected a mapping, got {v!r}"[:200])
    wc = data.get("wheelchair") or {}
    if "pose" in wc and not isinstance(wc["pose"], dict):
        raise WorldError(f"{source}: wheelchair.pose: expected {{xyz: [x, y, z], yaw: rad}}")
    user = data.get("user") or {}
    if "mouth" in user and not isinstance(user["mouth"], dict):
        raise WorldError(f"{source}: user.mouth: expected {{xyz: [x, y, z]}}")
    b = data.get("boundaries")
    if b is not None and not isinstance(b, list):
        raise WorldError(f"{source}: boundaries: expected a list, got {b!r}"[:200])


def _check_instance_extra(extra: dict[str, Any], where: str) -> None:
    """Per-instance keys of a world object: a fill level, a joint state, physics overrides."""
    for key in ("fill_ml", "q"):
        if key in extra and not _is_real(extra[key]):
            raise WorldError(f"{where}.{key}: expected a finite number, got {extra[key]!r}"[:200])
    if "fill_ml" in extra and extra["fill_ml"] < 0:
        raise WorldError(f"{where}.fill_ml: must be >= 0, got {extra['fill_ml']!r}")
    for key in ("joint", "physics"):
        v = extra.get(key)
        if v is None:
            continue
        if not isinstance(v, dict):
            raise WorldError(f"{where}.{key}: expected a mapping, got {v!r}"[:200])
        for k, x in v.items():
            if isinstance(x, bool) or (isinstance(x, (int, float)) and not _is_real(x)):
                raise WorldError(f"{where}.{key}.{k}: expected a finite number, got {x!r}")
            if key == "joint" and not _is_real(x):
                raise WorldError(f"{where}.joint.{k}: expected a finite number, got {x!r}"[:200])


class WorldModel:
    """Object instances and their poses (the world model of §3.5.3).

    Parameters
    ----------
    odb : ObjectDatabase
    instances : iterable of Instance, optional
    user2world : array_like (4, 4), optional
        The wheelchair / user frame, the reference of ``user``-frame input mappings (§4.2.1).

    Attributes
    ----------
    version : int
        Incremented on every pose change, so cached constraint models know when to rebuild.
    data : dict
        The whole world file (boundaries, user, wheelchair …) for the simulator.
    """

    def __init__(
        self,
        odb: ObjectDatabase,
        instances: Iterable[Instance] = (),
        user2world: npt.ArrayLike | None = None,
    ) -> None:
        self.odb = odb
        self.instances: dict[str, Instance] = {}
        for inst in instances:
            self.add(inst)
        self.user2world = (
            np.eye(4) if user2world is None else se3.check_poses(user2world, "user2world")
        )
        self.version = 0
        self.data: dict[str, Any] = {}

    def add(self, inst: Instance) -> Instance:
        """Add an instance (its id must be new)."""
        if inst.id in self.instances:
            raise WorldError(f"duplicate object id {inst.id!r}")
        self.instances[inst.id] = inst
        return inst

    def add_object(
        self, id: str, class_name: str, obj2world: npt.ArrayLike | None = None, **extra: Any
    ) -> Instance:
        """Create and add an instance of ``class_name`` at ``obj2world`` (default identity)."""
        H = np.eye(4) if obj2world is None else se3.check_poses(obj2world, f"pose of {id}")
        return self.add(Instance(id, self.odb.get(class_name), np.array(H), dict(extra)))

    def __contains__(self, id: object) -> bool:
        return id in self.instances

    def get(self, id: str) -> Instance:
        """Instance by id (``WorldError`` when unknown)."""
        try:
            return self.instances[id]
        except KeyError:
            raise WorldError(
                f"unknown object instance {id!r} (known: {', '.join(sorted(self.instances))})"
            ) from None

    def pose(self, id: str) -> NDArray[np.float64]:
        """``obj2world`` (4, 4) of an instance."""
        return self.get(id).obj2world

    def update_pose(self, id: str, obj2world: npt.ArrayLike) -> None:
        """Move an instance (a simulated articulated object, or target pose correction §4.6)."""
        H = se3.check_poses(obj2world, f"pose of {id}")
        if H.shape != (4, 4):
            raise WorldError(f"pose of {id}: expected shape (4, 4), got {H.shape}")
        self.get(id).obj2world = np.array(H)
        self.version += 1

    def set_user2world(self, user2world: npt.ArrayLike) -> None:
        """Update the wheelchair / user frame (it moves under whole-body control)."""
        self.user2world = np.array(se3.check_poses(user2world, "user2world"))
        self.version += 1

    def of_class(self, name: str) -> list[Instance]:
        """Instances whose class is ``name`` or inherits from it."""
        return [i for i in self.instances.values() if i.cls.is_a(name)]

    @classmethod
    def from_yaml(cls, path: str | Path, odb: ObjectDatabase | None = None) -> WorldModel:
        """Read a world file (``objects:`` list; ``wheelchair: {pose: {xyz, yaw}}``).

        Each object is ``{id, class, xyz, yaw | rpy, ...}``; other keys go to
        :attr:`Instance.extra`. The whole file is kept in :attr:`data`. A ``user: {mouth:
        {xyz}}`` entry adds the instance ``mouth$0`` (class ``mouth``) for the drink skill.

        Raises
        ------
        WorldError
            On a bad entry (the message names the file and the object index/id).
        """
        p = Path(path)
        data = _load_yaml(p, WorldError)
        odb = odb if odb is not None else ObjectDatabase.load()
        return cls.from_dict(data, odb, source=str(p))

    @classmethod
    def from_dict(cls, data: Any, odb: ObjectDatabase, source: str = "<world>") -> WorldModel:
        """Build from the parsed content of a world file (see :meth:`from_yaml`)."""
        if not isinstance(data, dict):
            raise WorldError(f"{source}: expected a mapping with an 'objects' list")
        objs = data.get("objects") or []
        if not isinstance(objs, list):
            raise WorldError(f"{source}: objects: expected a list")
        _check_world_sections(data, source)
        world = cls(odb)
        world.data = data
        wc = data.get("wheelchair")
        if isinstance(wc, dict) and "pose" in wc:
            world.user2world = pose_from_yaml(wc["pose"], f"{source}: wheelchair.pose", WorldError)
        for i, o in enumerate(objs):
            where = f"{source}: objects[{i}]"
            if not isinstance(o, dict) or "id" not in o or "class" not in o:
                raise WorldError(f"{where}: expected {{id, class, xyz, yaw|rpy, ...}}")
            oid, cname = str(o["id"]), str(o["class"])
            where = f"{source}: objects[{i}] ({oid})"
            if cname not in odb:
                raise WorldError(f"{where}: unknown object class {cname!r}")
            pose = {k: o[k] for k in ("xyz", "rpy", "yaw") if k in o}
            H = pose_from_yaml(pose, where, WorldError)
            extra = {k: v for k, v in o.items() if k not in ("id", "class", "xyz", "rpy", "yaw")}
            _check_instance_extra(extra, where)
            if oid in world.instances:
                raise WorldError(f"{where}: duplicate object id {oid!r}")
            world.add(Instance(oid, odb.get(cname), H, extra))
        user = data.get("user")
        if isinstance(user, dict) and isinstance(user.get("mouth"), dict) and "mouth" in odb:
            if not world.of_class("mouth") and "mouth$0" not in world:
                H = pose_from_yaml(user["mouth"], f"{source}: user.mouth", WorldError)
                world.add(Instance("mouth$0", odb.get("mouth"), H, {}))
        return world
