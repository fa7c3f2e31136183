"""Kitchen worlds with articulated objects, contacts, grasping and liquid (docs/sim.md).

A world file (``library/worlds/*.yaml``) names the wheelchair start, the user (mouth frame),
the virtual workspace boundaries (§3.4.2) and object instances of object-database classes. It
is read once, by :class:`sctlearn.sct.WorldModel`; :meth:`SimWorld.from_world_model` builds the
simulated world from it, with every object attribute taken from the object database
(``library/objects``). Each class declares a physics *kind* (``attributes.physics.kind``):

* ``fixed`` — tables: a top slab the end-effector and held objects rest on;
* ``prismatic`` — drawers: the object origin is the handle (closed), the drawer opens along
  the object's +x axis up to ``travel`` (end stop) against Coulomb ``friction`` (N);
* ``revolute`` — cabinet and room doors: origin at the handle (closed), a vertical hinge at
  the class's ``hinge_frame`` (default ``y = -width``), the door opens so the handle first
  moves along +x, up to ``max_angle`` against ``friction`` (N·m);
* ``graspable`` — mugs, bottles, thermoses: free bodies that attach to the hand when the
  fingers close within 3 cm / 0.5 rad of the grasp frame and detach when they open, with a
  liquid model (flow ``q = k·max(0, θ − θ₀(fill))^1.5``; what does not land in an opening is
  spilled).

Contacts are quasi-static: the end-effector (or the held object) is pushed out of the
obstacles (:meth:`SimWorld.constrain`); the engine turns the difference between the desired
and the feasible pose into the impedance wrench (:mod:`sctlearn.sim.engine`). A free hand is
the palm and the two open fingers (:data:`HAND_POINTS`, the MuJoCo backend's hand boxes);
a table is its top slab (:data:`TABLE_SLAB_M` thick): a hand point that enters the slab is
pushed back out through the face it came in by — onto the top from above, back beside the
edge from the side, under it from below — and the push is recorded as a hand contact
(:attr:`SimWorld.hand_contacts`, ``K ×`` the penetration, N).
"""

from __future__ import annotations

import copy
import logging
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import WorldError, WorldWarning
from sctlearn.sim.boundaries import Boundaries, boundaries_from_yaml
from sctlearn.sim.config import IMPEDANCE

__all__ = [
    "PHYSICS_KINDS",
    "SimObject",
    "SimWorld",
    "WorldWarning",
    "library_worlds",
    "resolve_world",
]

log = logging.getLogger(__name__)

#: The free hand in the EE frame (m, z = approach): the palm behind the EE point and the two
#: open fingers around it, as boxes ``(centre, half size)`` — the hand of the MuJoCo backend
#: (``mujoco_backend.build_mjcf``; fingers at their open stop, 1 cm out).
HAND_BOXES = (
    ((0.0, 0.0, -0.06), (0.035, 0.02, 0.025)),
    ((0.04, -0.012, -0.01), (0.006, 0.006, 0.018)),
    ((-0.04, -0.012, -0.01), (0.006, 0.006, 0.018)),
)
#: The corners of :data:`HAND_BOXES` and the EE point, ``(25, 3)``: what touches a table.
HAND_POINTS = np.array(
    [[0.0, 0.0, 0.0]]
    + [
        [c[i] + sx * h[i] for i, sx in enumerate(signs)]
        for c, h in HAND_BOXES
        for signs in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    ]
)
#: Farthest hand point from the EE point, m.
HAND_REACH = float(np.linalg.norm(HAND_POINTS, axis=1).max())
#: Thickness of a table's top slab (m), as in the MuJoCo backend.
TABLE_SLAB_M = 0.03


def library_worlds() -> Path:
    """The bundled worlds folder, ``sctlearn.sct.library_dir() / "worlds"`` (looked up per call,
    so ``SCTLEARN_LIBRARY`` and non-editable installs are honoured)."""
    from sctlearn.sct import library_dir

    return library_dir() / "worlds"


#: Physics kinds of ``attributes.physics.kind`` in the object database (``library/objects``)
#: and the attributes each needs (besides ``physics``); ``none`` is a frame without a body.
PHYSICS_KINDS: dict[str, tuple[str, ...]] = {
    "fixed": ("size", "height"),
    "prismatic": ("travel", "friction"),
    "revolute": ("max_angle", "friction"),
    "graspable": ("mass", "capacity_ml", "opening_radius", "height"),
    "none": (),
}
_BOX_KINDS = ("prismatic", "revolute")


#: Liquid model parameters: q = k·max(0, θ − θ₀)^1.5 (ml/s, θ rad); θ₀ falls linearly from
#: ``theta_empty`` (empty) to ``theta_full`` (full).
LIQUID = {"k": 250.0, "theta_empty": 1.9, "theta_full": 0.5}


def resolve_world(name_or_path: str | Path) -> Path:
    """Path of a world file: an existing path, or a name in ``library/worlds``."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    folder = library_worlds()
    cand = folder / f"{name_or_path}.yaml"
    if cand.is_file():
        return cand
    known = sorted(x.stem for x in folder.glob("*.yaml"))
    raise WorldError(f"{name_or_path}: no such world file or library world (known: {known})")


def _pose_from_entry(e: dict[str, Any], where: str) -> NDArray[np.float64]:
    try:
        xyz = np.asarray(e.get("xyz", [0, 0, 0]), dtype=float).reshape(3)
        if "rpy" in e:
            rpy = np.asarray(e["rpy"], dtype=float).reshape(3)
        else:
            rpy = np.array([0.0, 0.0, float(e.get("yaw", 0.0))])
    except (ValueError, TypeError) as exc:
        raise WorldError(f"{where}: bad xyz/rpy/yaw ({exc})") from None
    return se3.make_pose(se3.matrices_from_euler_xyz(rpy), xyz)


@dataclass
class SimObject:
    """A simulated object instance.

    Attributes
    ----------
    id, cls, kind : str
    base : (4, 4) array
        ``obj2world`` of the object at joint value 0 (closed / where it was placed).
    q : float
        Joint value: drawer opening (m) or door angle (rad); 0 for others.
    params : dict
        Physics parameters: the class's attributes in the object database with its
        ``physics`` mapping merged in (:meth:`SimWorld.from_world_model`).
    fill_ml : float
        Liquid content, ml.
    frames : dict of str → (4, 4)
        Named frames in the object frame (``grasp_frame`` etc.).
    """

    id: str
    cls: str
    kind: str
    base: NDArray[np.float64]
    params: dict[str, Any]
    q: float = 0.0
    fill_ml: float = 0.0
    frames: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    pose_: NDArray[np.float64] | None = None  # free bodies: current pose
    received_ml: float = 0.0
    flow_rate: float = 0.0  # ml/s out of this container at the last liquid step

    def pose(self) -> NDArray[np.float64]:
        """Current ``obj2world`` ``(4, 4)``."""
        if self.kind == "prismatic":
            H = self.base.copy()
            H[:3, 3] += self.q * self.base[:3, 0]
            return H
        if self.kind == "revolute":
            cache = self.__dict__.get("_pose_cache")
            if cache is not None and cache[0] == self.q:
                return cache[1]
            hinge, sign = self.hinge()
            a = sign * self.q
            c, s = math.cos(a), math.sin(a)
            rot = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
            H = self.base @ hinge @ rot @ se3.inv(hinge)
            self.__dict__["_pose_cache"] = (self.q, H)
            return H
        if self.pose_ is not None:
            return self.pose_
        return self.base

    def hinge(self) -> tuple[NDArray[np.float64], float]:
        """Hinge pose in the object frame (z = axis) and the rotation sign that opens the door.

        The hinge is the ``hinge_frame`` position when the object database gives one, else
        ``(0, -width, 0)``; the door opens so that the handle first moves along +X.
        """
        if "hinge_frame" in self.frames:
            h = self.frames["hinge_frame"][:3, 3].copy()
        else:
            h = np.array([0.0, -float(self.params["width"]), 0.0])
        r0 = -h  # hinge -> handle (object origin)
        sign = -1.0 if r0[1] > 0 else 1.0
        return se3.make_pose(np.eye(3), h), sign

    def frame(self, name: str) -> NDArray[np.float64]:
        """``frame2world`` of a named object frame (``origin`` is the object pose)."""
        if name in ("origin", "", None):
            return self.pose()
        if name not in self.frames:
            raise WorldError(f"object {self.id!r} ({self.cls}) has no frame {name!r}")
        return self.pose() @ self.frames[name]

    def grasp2obj(self) -> NDArray[np.float64]:
        return self.frames.get("grasp_frame", np.eye(4))

    @property
    def capacity_ml(self) -> float:
        return float(self.params.get("capacity_ml", 0.0))

    def tilt(self) -> float:
        """Angle (rad) between the object's z axis and the world's."""
        return float(math.acos(np.clip(self.pose()[2, 2], -1.0, 1.0)))

    def opening2world(self) -> NDArray[np.float64]:
        """Centre of the container's opening (top, object z = height)."""
        H = self.pose()
        return H[:3, 3] + float(self.params.get("height", 0.1)) * H[:3, 2]


_FACES = {"+x": (0, 1), "-x": (0, 0), "+y": (1, 1), "-y": (1, 0), "+z": (2, 1), "-z": (2, 0)}


def _box_push_out(
    p: NDArray[np.float64], lo: NDArray, hi: NDArray, face: str | None = None
) -> NDArray[np.float64]:
    """Move a point inside an axis-aligned box to its exit ``face`` (default: the nearest).

    Returns ``p`` itself (same object) when the point is outside the box.
    """
    if np.any(p <= lo) or np.any(p >= hi):
        return p
    if face is not None:
        axis, upper = _FACES[face]
        q = p.copy()
        q[axis] = hi[axis] if upper else lo[axis]
        return q
    d_lo = p - lo
    d_hi = hi - p
    k_lo, k_hi = int(np.argmin(d_lo)), int(np.argmin(d_hi))
    q = p.copy()
    if d_lo[k_lo] < d_hi[k_hi]:
        q[k_lo] = lo[k_lo]
    else:
        q[k_hi] = hi[k_hi]
    return q


class SimWorld:
    """Objects, the user and the boundaries of one world, with contact and liquid physics.

    Build with :meth:`from_yaml`. The world is reset to its file state by :meth:`reset`.
    """

    def __init__(
        self,
        objects: list[SimObject],
        boundaries: Boundaries,
        chair_start: NDArray[np.float64],
        mouth: NDArray[np.float64] | None,
        path: str = "",
        raw: dict[str, Any] | None = None,
    ) -> None:
        self.objects = {o.id: o for o in objects}
        self.boundaries = boundaries
        self.chair_start = np.asarray(chair_start, dtype=float)
        self.mouth = mouth
        self.path = path
        self.raw = raw or {}
        self._initial = copy.deepcopy(objects)
        self.attached: str | None = None
        self.obj_in_ee: NDArray[np.float64] | None = None
        self.spilled_ml = 0.0
        self.poured_ml = 0.0
        self.stiffness = IMPEDANCE.stiffness
        #: Hand–support contacts since the last reset: object id → largest force, N.
        self.hand_contacts: dict[str, float] = {}
        self.arm_contacts: dict[str, float] = {}
        self.supported = False
        #: The free hand's last feasible pose (the entry face of a table contact).
        self._hand_prev: NDArray[np.float64] | None = None

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_yaml(cls, path: str | Path, odb: Any = None) -> SimWorld:
        """Load a world file through :class:`sctlearn.sct.WorldModel` (:meth:`from_world_model`).

        Parameters
        ----------
        path : str or Path
            World YAML (or a library world name).
        odb : sctlearn.sct.ObjectDatabase, optional
            Object database (default: the bundled ``library/objects``).

        Raises
        ------
        WorldError
            Unknown class, duplicate id, malformed entries, a class without simulator physics.
        ObjectDatabaseError
            The object database does not load.
        """
        from sctlearn.sct import ObjectDatabase, WorldModel

        p = resolve_world(path)
        wm = WorldModel.from_yaml(p, odb if odb is not None else ObjectDatabase.load())
        return cls.from_world_model(wm, str(p))

    @classmethod
    def from_world_model(cls, wm: Any, path: str = "") -> SimWorld:
        """The simulated world of a :class:`sctlearn.sct.WorldModel` (one world model, §3.5.3).

        Every object attribute comes from the object database (``library/objects``): the
        physics kind (``attributes.physics.kind``, one of :data:`PHYSICS_KINDS`), dimensions,
        masses, joint travel and friction; a world entry's ``joint:`` / ``physics:`` keys
        override them per instance. The wheelchair start, the user's mouth and the workspace
        boundaries are read from the world file's data (:attr:`WorldModel.data`).

        Raises
        ------
        WorldError
            A class without ``attributes.physics`` or with an unknown kind or missing
            attributes (named with the object and class), ``fill_ml`` above the capacity.
        """
        raw = dict(wm.data or {})
        where0 = path or "<world>"
        chair = raw.get("wheelchair", {}) or {}
        cp = chair.get("pose", {}) or {}
        xyz = list(cp.get("xyz", [0, 0, 0]))
        chair_start = np.array([float(xyz[0]), float(xyz[1]), float(cp.get("yaw", 0.0))])
        mouth = None
        user = raw.get("user", {}) or {}
        if "mouth" in user:
            mouth = _pose_from_entry(user["mouth"], f"{where0}: user.mouth")
        boundaries = boundaries_from_yaml(raw.get("boundaries"), f"{where0}: boundaries")
        objs: list[SimObject] = []
        for inst in wm.instances.values():
            where = f"{where0}: {inst.id} (class {inst.cls.name})"
            attrs = dict(inst.cls.attributes or {})
            phys = attrs.pop("physics", None)
            if not isinstance(phys, dict) or phys.get("kind") not in PHYSICS_KINDS:
                raise WorldError(
                    f"{where}: the object database gives no simulator physics "
                    f"(attributes.physics.kind, one of {', '.join(PHYSICS_KINDS)}; "
                    f"got {phys!r})"
                )
            kind = str(phys["kind"])
            if kind == "none":
                continue
            params: dict[str, Any] = {**attrs, **phys}
            params.update(inst.extra.get("joint", {}) or {})
            params.update(inst.extra.get("physics", {}) or {})
            missing = [k for k in PHYSICS_KINDS[kind] if k not in params]
            if kind in _BOX_KINDS:
                missing += [k for k in ("boxes", "footprint") if k not in params]
            if missing:
                raise WorldError(f"{where}: {kind} object without {', '.join(missing)}")
            if kind == "fixed":
                params["top"] = float(params["height"])
            ofr = {k: np.asarray(v, float) for k, v in inst.cls.frames.items()}
            if "grasp_frame" not in ofr:
                g = np.eye(4)
                if kind == "graspable":
                    g[2, 3] = 0.5 * float(params["height"])
                ofr["grasp_frame"] = g
            obj = SimObject(
                id=inst.id,
                cls=inst.cls.name,
                kind=kind,
                base=np.array(inst.obj2world, float),
                params=params,
                q=float(inst.extra.get("q", 0.0)),
                fill_ml=float(inst.extra.get("fill_ml", 0.0)),
                frames=ofr,
            )
            if obj.kind == "graspable" and obj.fill_ml > obj.capacity_ml:
                raise WorldError(
                    f"{where}: fill_ml {obj.fill_ml} exceeds capacity {obj.capacity_ml} "
                    f"of {inst.id!r}"
                )
            objs.append(obj)
        world = cls(objs, boundaries, chair_start, mouth, where0, raw)
        world.check_overlaps()
        return world

    def check_overlaps(self) -> list[tuple[str, str]]:
        """Warn (:class:`WorldWarning`) about fixed/articulated objects whose boxes overlap."""
        boxes = []
        for o in self.objects.values():
            if o.kind == "graspable":
                continue
            if o.kind == "fixed":
                sx, sy, _ = o.params["size"]
                top = float(o.params["top"])
                lo, hi = [-sx / 2, -sy / 2, top - 0.03], [sx / 2, sy / 2, top]
            else:
                lo, hi = o.params["footprint"]
            corners = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            w = se3.transform_points(o.base, corners)
            boxes.append((o.id, w.min(axis=0), w.max(axis=0)))
        pairs = []
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                overlap = np.minimum(a[2], b[2]) - np.maximum(a[1], b[1])
                if np.all(overlap > 1e-3):
                    pairs.append((a[0], b[0]))
                    warnings.warn(
                        f"{self.path}: fixed objects {a[0]!r} and {b[0]!r} overlap",
                        WorldWarning,
                        stacklevel=2,
                    )
        return pairs

    def reset(self) -> None:
        """Restore all objects to the file state."""
        objs = copy.deepcopy(self._initial)
        self.objects = {o.id: o for o in objs}
        self.attached = None
        self.obj_in_ee = None
        self.spilled_ml = 0.0
        self.poured_ml = 0.0
        self.hand_contacts = {}
        self.arm_contacts = {}
        self._hand_prev = None

    def get(self, oid: str) -> SimObject:
        if oid not in self.objects:
            raise WorldError(
                f"{self.path}: unknown world object {oid!r} (known: {sorted(self.objects)})"
            )
        return self.objects[oid]

    # ------------------------------------------------------------------ contact
    def _supports(self) -> list[tuple[str, NDArray, NDArray, float]]:
        out = []
        for o in self.objects.values():
            if o.kind == "fixed":
                sx, sy, _ = o.params["size"]
                out.append((o.id, o.base, np.array([sx / 2, sy / 2]), float(o.params["top"])))
        return out

    def record_contact(self, oid: str, force: float, part: str = "hand") -> None:
        """Note that the hand (``part="hand"``) or an arm link (``"arm"``) pressed on ``oid``
        with ``force`` N (the largest is kept, in :attr:`hand_contacts` / :attr:`arm_contacts`)."""
        book = self.arm_contacts if part == "arm" else self.hand_contacts
        book[oid] = max(book.get(oid, 0.0), float(force))

    def support_height(self, p: NDArray[np.float64]) -> float:
        """Height (m) of the highest support surface below the point (0 = floor)."""
        return self.support_below(p)[0]

    def support_below(self, p: NDArray[np.float64]) -> tuple[float, str | None]:
        """Height (m) and id of the highest support surface below the point (0, None: floor)."""
        h, sid = 0.0, None
        for oid, H, half, top in self._supports():
            local = H[:3, :3].T @ (p - H[:3, 3])
            if abs(local[0]) <= half[0] and abs(local[1]) <= half[1] and p[2] >= top - 0.06:
                if H[2, 3] + top > h:
                    h, sid = H[2, 3] + top, oid
        return h, sid

    def _push_out_obstacles(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        for o in self.objects.values():
            boxes = o.params.get("boxes")
            if not boxes:
                continue
            H = o.pose()
            R = H[:3, :3]
            local = R.T @ (p - H[:3, 3])
            lo_hi = o.__dict__.get("_box_arrays")
            if lo_hi is None:
                lo_hi = (
                    np.array([b[0] for b in boxes], float),
                    np.array([b[1] for b in boxes], float),
                )
                o.__dict__["_box_arrays"] = lo_hi
            if not ((local > lo_hi[0]) & (local < lo_hi[1])).all(axis=1).any():
                continue  # outside every box (the same test as _box_push_out, all at once)
            moved = local
            for box in boxes:
                face = box[2] if len(box) > 2 else None
                moved = _box_push_out(
                    moved, np.asarray(box[0], float), np.asarray(box[1], float), face
                )
            if moved is not local:
                p = R @ moved + H[:3, 3]
        return p

    def constrain(self, desired: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """Where the end-effector ends up when commanded to ``desired`` (quasi-static contact).

        Updates joint values of a held articulated object (Coulomb friction as a play
        operator, end stops) and the pose of a held free object.

        Parameters
        ----------
        desired : (4, 4) array
            Desired ``ee2world``.
        dt : float
            Step, s (unused by the quasi-static model, kept for the interface).

        Returns
        -------
        (4, 4) array
            Geometrically feasible ``ee2world``.
        """
        K = self.stiffness[0]
        if self.attached is not None:
            self._hand_prev = None
            o = self.objects[self.attached]
            ee_in_obj = self.ee_in_obj
            if o.kind == "prismatic":
                handle_d = desired @ se3.inv(ee_in_obj)
                a = float((handle_d[:3, 3] - o.base[:3, 3]) @ o.base[:3, 0])
                play = float(o.params["friction"]) / K
                qn = min(max(o.q, a - play), a + play)
                o.q = float(np.clip(qn, 0.0, float(o.params["travel"])))
                return o.pose() @ ee_in_obj
            if o.kind == "revolute":
                hinge, sign = o.hinge()
                handle_d = desired @ se3.inv(ee_in_obj)
                loc = (se3.inv(o.base) @ handle_d[:, 3])[:3] - hinge[:3, 3]
                r0 = -hinge[:3, 3]
                ang = math.atan2(r0[0] * loc[1] - r0[1] * loc[0], r0[0] * loc[0] + r0[1] * loc[1])
                phi_d = sign * ang
                radius = max(float(np.hypot(r0[0], r0[1])), 1e-3)
                play = float(o.params["friction"]) / (K * radius * radius)
                qn = min(max(o.q, phi_d - play), phi_d + play)
                o.q = float(np.clip(qn, 0.0, float(o.params["max_angle"])))
                return o.pose() @ ee_in_obj
            # free body: held rigidly; keep its bottom above supports
            M = desired.copy()
            obj = M @ self.obj_in_ee
            bottom = self._lowest_point(obj, o)
            h = self.support_height(bottom)
            self.supported = bool(bottom[2] < h + 1e-3)
            if bottom[2] < h:
                M[2, 3] += h - bottom[2]
            o.pose_ = M @ self.obj_in_ee
            return M
        M = desired.copy()
        M[:3, 3] = self._push_out_obstacles(desired[:3, 3])
        M = self._hand_out_of_tables(M, K)
        self._hand_prev = M
        return M

    def _hand_out_of_tables(self, M: NDArray[np.float64], K: float) -> NDArray[np.float64]:
        """``M`` moved so no :data:`HAND_POINTS` lies in a table's top slab; contacts recorded.

        Each point inside a slab leaves it through the face it entered by (judged from the
        previous feasible pose; the top when it was inside already): up onto the top, back
        across the edge, or down under it. Per table the largest push along each axis moves
        the whole hand (translation only); the force is ``K`` times its length.
        """
        prev = self._hand_prev
        for oid, H, half, top in self._supports():
            R, o = H[:3, :3], H[:3, 3]
            lo = np.array([-half[0], -half[1], top - TABLE_SLAB_M])
            hi = np.array([half[0], half[1], top])
            ee = (M[:3, 3] - o) @ R
            if np.any(ee < lo - HAND_REACH) or np.any(ee > hi + HAND_REACH):
                continue  # no hand point can reach the slab
            before = None
            total = np.zeros(3)
            for _ in range(4):  # a push can bring a point on the slab's face into it
                pts = (HAND_POINTS @ M[:3, :3].T + (M[:3, 3] - o)) @ R
                inside = np.all((pts > lo) & (pts < hi), axis=1)
                if not inside.any():
                    break
                if before is None and prev is not None:  # only once a point is inside
                    before = (HAND_POINTS @ prev[:3, :3].T + (prev[:3, 3] - o)) @ R
                d = self._slab_push(pts[inside], None if before is None else before[inside], lo, hi)
                M = M.copy()
                M[:3, 3] += R @ d
                total += d
            if total.any():
                self.record_contact(oid, K * float(np.linalg.norm(total)))
        return M

    @staticmethod
    def _slab_push(
        p: NDArray[np.float64], before: NDArray[np.float64] | None, lo: NDArray, hi: NDArray
    ) -> NDArray[np.float64]:
        """Translation (3,) that takes the points ``p`` (slab frame) out through their entry
        faces (from ``before``, their previous positions; the top when None or inside)."""
        if before is None:
            before = np.full_like(p, np.inf)
        push = np.zeros_like(p)
        above = before[:, 2] >= hi[2]
        push[above, 2] = hi[2] - p[above, 2]
        below = ~above & (before[:, 2] <= lo[2])
        push[below, 2] = lo[2] - p[below, 2]
        side = ~above & ~below
        for ax in (0, 1):
            out_lo = side & (before[:, ax] <= lo[ax])
            out_hi = side & (before[:, ax] >= hi[ax])
            push[out_lo, ax] = lo[ax] - p[out_lo, ax]
            push[out_hi, ax] = hi[ax] - p[out_hi, ax]
            side &= ~(out_lo | out_hi)
        push[side, 2] = hi[2] - p[side, 2]  # came from inside: onto the top
        big, small = push.max(axis=0), push.min(axis=0)
        return np.where(big > -small, big, small)

    @staticmethod
    def _lowest_point(obj2world: NDArray[np.float64], o: SimObject) -> NDArray[np.float64]:
        r = float(o.params.get("opening_radius", 0.03))
        H = obj2world
        # lowest point of the bottom disc of radius r
        down = np.array([0.0, 0.0, -1.0])
        radial = down - (down @ H[:3, 2]) * H[:3, 2]
        n = np.linalg.norm(radial)
        off = r * radial / n if n > 1e-9 else np.zeros(3)
        return H[:3, 3] + off

    def held_weight(self) -> float:
        """Weight (N) the hand carries: a held free object off its support, with its liquid."""
        if self.attached is None or self.supported:
            return 0.0
        o = self.objects[self.attached]
        if o.kind != "graspable":
            return 0.0
        return 9.81 * (float(o.params.get("mass", 0.3)) + 1e-3 * o.fill_ml)

    # ------------------------------------------------------------------ grasping
    def set_fingers(
        self,
        closed: bool,
        ee2world: NDArray[np.float64],
        radius: float = 0.03,
        max_angle: float = 0.5,
    ) -> str | None:
        """Close or open the fingers at ``ee2world``; returns the newly attached object id.

        Closing attaches the nearest object whose grasp frame lies within ``radius`` (m) of the
        end-effector and within ``max_angle`` (rad) of its orientation; opening detaches (a
        free body then drops onto the support below it).
        """
        if not closed:
            if self.attached is not None:
                o = self.objects[self.attached]
                if o.kind == "graspable":
                    self._drop(o)
                self.attached = None
                self.obj_in_ee = None
            return None
        if self.attached is not None:
            return None
        best, best_d = None, radius
        for o in self.objects.values():
            if o.kind == "fixed":
                continue
            g = o.pose() @ o.grasp2obj()
            d = float(np.linalg.norm(g[:3, 3] - ee2world[:3, 3]))
            ang = float(se3.rotation_angle(g[:3, :3] @ ee2world[:3, :3].T))
            if d <= best_d and ang <= max_angle:
                best, best_d = o, d
        if best is None:
            return None
        self.attached = best.id
        self.ee_in_obj = se3.inv(best.pose()) @ ee2world  # ee2obj
        self.obj_in_ee = se3.inv(self.ee_in_obj)  # obj2ee
        if best.kind == "graspable":
            best.pose_ = best.pose().copy()
        return best.id

    def _drop(self, o: SimObject) -> None:
        H = o.pose().copy()
        h = self.support_height(self._lowest_point(H, o))
        bottom = self._lowest_point(H, o)
        H[2, 3] -= bottom[2] - h
        if h == 0.0 and o.fill_ml > 0:  # fell on the floor
            self.spilled_ml += o.fill_ml
            o.fill_ml = 0.0
        o.pose_ = H

    # ------------------------------------------------------------------ liquid
    def flow(self, dt: float) -> float:
        """Advance the liquid model by ``dt`` s; returns the volume (ml) that left containers."""
        total = 0.0
        for o in self.objects.values():
            if o.kind != "graspable" or o.fill_ml <= 0 or o.capacity_ml <= 0:
                o.flow_rate = 0.0
                continue
            theta = o.tilt()
            frac = o.fill_ml / o.capacity_ml
            theta0 = LIQUID["theta_empty"] - (LIQUID["theta_empty"] - LIQUID["theta_full"]) * frac
            if theta <= theta0:
                o.flow_rate = 0.0
                continue
            q = LIQUID["k"] * (theta - theta0) ** 1.5
            vol = min(o.fill_ml, q * dt)
            o.fill_ml -= vol
            total += vol
            o.flow_rate = vol / dt if dt > 0 else 0.0
            spout = o.opening2world()
            receiver = self._receiver(o, spout)
            if receiver is None:
                self.spilled_ml += vol
            else:
                room = receiver.capacity_ml - receiver.fill_ml
                landed = min(vol, max(room, 0.0))
                receiver.fill_ml += landed
                receiver.received_ml += landed
                self.poured_ml += landed
                self.spilled_ml += vol - landed
        return total

    def _receiver(self, source: SimObject, spout: NDArray[np.float64]) -> SimObject | None:
        for o in self.objects.values():
            if o is source or o.kind != "graspable":
                continue
            top = o.opening2world()
            r = float(o.params.get("opening_radius", 0.03))
            if np.hypot(*(spout[:2] - top[:2])) < r and spout[2] > top[2] - 0.005:
                return o
        return None
