"""Feature frames of skill files (thesis §4.1.3) and their resolution at run time.

A frame reference in a skill file is either a name or a mapping:

* names: ``EE`` (the SCT target E_SCT being computed), ``EE.START_OF_STATE`` (E_SCT when the
  active state was entered), ``EE.FRAME`` (the interpolator output E_FRAME, §3.4.5),
  ``EE.MEASURED`` (the measured end-effector), ``world``, ``user`` (the wheelchair frame, the
  user's perspective of §4.2.1), an entity (``target``: the bound object's origin) or an
  entity frame from the object database (``target.grasp_frame``);
* mappings: ``{origin_frame: NAME, ...}`` with the options

  - ``orientation_to_frame: NAME`` — keep the origin's position, turn its X axis towards
    NAME (Z as close to world up as possible); ``horizontal: true`` first drops the vertical
    component of that direction (a frame at a bottle tip pointing at a mug, §4.2.2);
  - ``copy_orientation: NAME`` — take NAME's orientation; ``orientation: world`` — world axes;
  - ``align_axis: {axis: Z, to_frame: NAME, to_axis: Z}`` — smallest rotation that aligns an
    axis of the frame with an axis of another frame;
  - ``xyz: [..]``, ``rpy: [..]`` — a rigid offset applied in the resulting frame;
  - ``axis: position | X | Y | Z | -X | -Y | -Z`` — make the reference a vector (the position,
    or a column of the rotation) for model keyword arguments such as a cone's apex.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import FrameError
from sctlearn.sct._fast import euler_to_matrix
from sctlearn.sct._issues import Issues

if TYPE_CHECKING:
    from sctlearn.sct.odb import WorldModel

__all__ = [
    "EE_VARIANTS",
    "AXES",
    "FrameSpec",
    "FrameContext",
    "parse_frame",
    "split_name",
]

#: End-effector frame names and the :class:`FrameContext` attribute holding each.
EE_VARIANTS: dict[str, str] = {
    "EE": "ee",
    "EE.START_OF_STATE": "ee_start_of_state",
    "EE.FRAME": "ee_frame",
    "EE.MEASURED": "ee_measured",
}
WORLD_NAMES = ("world", "user")

#: Axis keywords: index of the rotation column and its sign.
AXES: dict[str, tuple[int, float]] = {
    "X": (0, 1.0),
    "Y": (1, 1.0),
    "Z": (2, 1.0),
    "-X": (0, -1.0),
    "-Y": (1, -1.0),
    "-Z": (2, -1.0),
}

_FRAME_KEYS = {
    "origin_frame",
    "axis",
    "orientation_to_frame",
    "horizontal",
    "copy_orientation",
    "orientation",
    "align_axis",
    "xyz",
    "rpy",
}


def split_name(name: str) -> tuple[str, str | None]:
    """Split a frame name: ``"target.grasp_frame"`` → ``("target", "grasp_frame")``.

    Entity names never contain dots; frame names may.
    """
    if "." in name:
        a, b = name.split(".", 1)
        return a, b
    return name, None


@dataclass(frozen=True)
class FrameSpec:
    """A parsed frame reference (see the module docstring for the YAML forms).

    Attributes
    ----------
    origin : str
        Base frame name (``EE``, ``EE.FRAME``, ``world``, ``target.grasp_frame`` …).
    axis : str or None
        ``"position"``, ``"X"`` … ``"-Z"``, or None for a full pose.
    """

    origin: str
    axis: str | None = None
    orientation_to: str | None = None
    horizontal: bool = False
    copy_orientation: str | None = None
    world_orientation: bool = False
    align: tuple[str, str, str] | None = None
    offset_xyz: tuple[float, float, float] | None = None
    offset_rpy: tuple[float, float, float] | None = None

    @property
    def is_vector(self) -> bool:
        """True when the reference resolves to a 3-vector (``axis`` given)."""
        return self.axis is not None

    def names(self) -> set[str]:
        """Every base frame name the reference depends on."""
        out = {self.origin}
        for n in (self.orientation_to, self.copy_orientation):
            if n:
                out.add(n)
        if self.align:
            out.add(self.align[1])
        return out

    def offset_pose(self) -> NDArray[np.float64] | None:
        """The rigid offset (4, 4) of ``xyz``/``rpy`` applied in the resolved frame, or None."""
        if self.offset_xyz is None and self.offset_rpy is None:
            return None
        off = np.eye(4)
        if self.offset_rpy is not None:
            off[:3, :3] = euler_to_matrix(np.asarray(self.offset_rpy))
        if self.offset_xyz is not None:
            off[:3, 3] = self.offset_xyz
        return off

    def is_simple_ee(self) -> bool:
        """True for the plain end-effector ``EE`` (no modifier): feature frame == E_SCT."""
        return self == FrameSpec("EE")

    def to_yaml(self) -> str | dict[str, Any]:
        """The reference as written in a skill file (for ``show`` and round trips)."""
        if self == FrameSpec(self.origin):
            return self.origin
        d: dict[str, Any] = {"origin_frame": self.origin}
        if self.orientation_to:
            d["orientation_to_frame"] = self.orientation_to
        if self.horizontal:
            d["horizontal"] = True
        if self.copy_orientation:
            d["copy_orientation"] = self.copy_orientation
        if self.world_orientation:
            d["orientation"] = "world"
        if self.align:
            d["align_axis"] = {
                "axis": self.align[0],
                "to_frame": self.align[1],
                "to_axis": self.align[2],
            }
        if self.offset_xyz:
            d["xyz"] = list(self.offset_xyz)
        if self.offset_rpy:
            d["rpy"] = list(self.offset_rpy)
        if self.axis:
            d["axis"] = self.axis
        return d

    def label(self) -> str:
        """Short human-readable text for ``show``."""
        y = self.to_yaml()
        if isinstance(y, str):
            return y
        parts = [y.pop("origin_frame")]
        parts += [f"{k}={v}" for k, v in y.items()]
        return parts[0] + ("(" + ", ".join(parts[1:]) + ")" if len(parts) > 1 else "")


def _parse_axis(value: Any, path: str, issues: Issues, allow_position: bool) -> str | None:
    if not isinstance(value, str):
        issues.error(path, f"axis must be a string, got {value!r}")
        return None
    v = value.strip()
    if allow_position and v.lower() == "position":
        return "position"
    key = v.upper()
    if key.lstrip("+") in AXES:
        return key.lstrip("+")
    valid = ("position, " if allow_position else "") + "X, Y, Z, -X, -Y, -Z"
    issues.error(path, f"unknown axis {value!r} (valid: {valid})")
    return None


def _parse_vec3(value: Any, path: str, issues: Issues) -> tuple[float, float, float] | None:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        issues.error(path, f"expected a list of 3 numbers, got {value!r}")
        return None
    if not all(math.isfinite(float(v)) for v in value):
        issues.error(path, f"expected finite numbers, got {value!r}")
        return None
    return (float(value[0]), float(value[1]), float(value[2]))


def _parse_name(value: Any, path: str, issues: Issues) -> str | None:
    if not isinstance(value, str) or not value.strip():
        issues.error(path, f"expected a frame name, got {value!r}")
        return None
    return value.strip()


def parse_frame(value: Any, path: str, issues: Issues) -> FrameSpec | None:
    """Parse a frame reference (name or mapping); problems go to ``issues`` under ``path``."""
    if isinstance(value, str):
        name = _parse_name(value, path, issues)
        return FrameSpec(name) if name else None
    if not isinstance(value, dict):
        issues.error(path, f"expected a frame name or {{origin_frame: ...}}, got {value!r}")
        return None
    unknown = set(value) - _FRAME_KEYS
    for k in sorted(unknown, key=str):
        issues.error(
            f"{path}.{k}", f"unknown frame option (valid: {', '.join(sorted(_FRAME_KEYS))})"
        )
    if "origin_frame" not in value:
        issues.error(path, "frame mapping needs 'origin_frame'")
        return None
    origin = _parse_name(value["origin_frame"], f"{path}.origin_frame", issues)
    if origin is None:
        return None
    kw: dict[str, Any] = {}
    if "axis" in value:
        kw["axis"] = _parse_axis(value["axis"], f"{path}.axis", issues, True)
    if "orientation_to_frame" in value:
        kw["orientation_to"] = _parse_name(
            value["orientation_to_frame"], f"{path}.orientation_to_frame", issues
        )
    if "horizontal" in value:
        if not isinstance(value["horizontal"], bool):
            issues.error(f"{path}.horizontal", "expected true or false")
        kw["horizontal"] = bool(value["horizontal"])
    if "copy_orientation" in value:
        kw["copy_orientation"] = _parse_name(
            value["copy_orientation"], f"{path}.copy_orientation", issues
        )
    if "orientation" in value:
        if value["orientation"] != "world":
            issues.error(f"{path}.orientation", "only 'world' is supported")
        kw["world_orientation"] = True
    if "align_axis" in value:
        a = value["align_axis"]
        p = f"{path}.align_axis"
        if not isinstance(a, dict) or not {"axis", "to_frame"} <= set(a):
            issues.error(p, "expected {axis: X|Y|Z, to_frame: NAME, to_axis: X|Y|Z}")
        else:
            ax = _parse_axis(a["axis"], f"{p}.axis", issues, False)
            to = _parse_name(a["to_frame"], f"{p}.to_frame", issues)
            to_ax = _parse_axis(a.get("to_axis", a["axis"]), f"{p}.to_axis", issues, False)
            if ax and to and to_ax:
                kw["align"] = (ax, to, to_ax)
    if "xyz" in value:
        kw["offset_xyz"] = _parse_vec3(value["xyz"], f"{path}.xyz", issues)
    if "rpy" in value:
        kw["offset_rpy"] = _parse_vec3(value["rpy"], f"{path}.rpy", issues)
    return FrameSpec(origin, **kw)


def _axis_vector(H: NDArray[np.float64], axis: str) -> NDArray[np.float64]:
    i, s = AXES[axis]
    return s * H[:3, i]


def _rotation_aligning(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    v = np.cross(a, b)
    c = float(a @ b)
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # 180°: rotate about any axis perpendicular to a
        perp = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(perp) < 1e-6:
            perp = np.cross(a, [0.0, 1.0, 0.0])
        perp /= np.linalg.norm(perp)
        return 2.0 * np.outer(perp, perp) - np.eye(3)
    K = se3.skew(v)
    return np.eye(3) + K + K @ K * ((1.0 - c) / (s * s))


def pointing_rotation(
    x_dir: NDArray[np.float64], fallback: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """Rotation whose X axis is ``x_dir`` and whose Z axis is as close to world up as possible."""
    n = float(np.linalg.norm(x_dir))
    if n < 1e-9:
        return None
    x = x_dir / n
    up = np.array([0.0, 0.0, 1.0])
    z = up - x * float(x @ up)
    zn = float(np.linalg.norm(z))
    if zn < 1e-6:  # pointing straight up/down: keep the fallback's Z projected
        z = fallback - x * float(x @ fallback)
        zn = float(np.linalg.norm(z))
        if zn < 1e-6:
            return None
    z = z / zn
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


class FrameContext:
    """What frame names resolve to at one instant of a running skill.

    Parameters
    ----------
    world : WorldModel
        Object instances and their poses ``obj2world``.
    bindings : dict
        Entity name → instance id.
    attached : dict
        Entity name → ``obj2ee`` (4, 4) for entities rigidly held by the end-effector (a
        grasped object follows E_SCT).
    entity_frames : dict
        Entity name → {frame name → ``frame2obj`` (4, 4)} from the object database.

    Attributes
    ----------
    ee_start_of_state, ee_frame, ee_measured : ndarray (4, 4)
        The end-effector variants that belong to the running skill's state (set by
        :meth:`~sctlearn.sct.runtime.SkillInstance.step` on entry and on every cycle).

    Notes
    -----
    ``EE`` — the pose being processed in the pipeline — is never stored: every lookup takes it
    as the argument ``ee`` (no hidden state in look-ahead), so a question about one pose
    cannot change the answer to the next.
    """

    def __init__(
        self,
        world: WorldModel,
        bindings: dict[str, str],
        attached: dict[str, NDArray[np.float64]],
        entity_frames: dict[str, dict[str, NDArray[np.float64]]],
    ) -> None:
        self.world = world
        self.bindings = dict(bindings)
        self.attached = dict(attached)
        self.entity_frames = entity_frames
        eye = np.eye(4)
        self.ee_start_of_state = eye
        self.ee_frame = eye
        self.ee_measured = eye

    def base(self, name: str, ee: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pose ``frame2world`` (4, 4) of a base frame name when ``EE`` is ``ee`` (4, 4)."""
        if name == "EE":
            return ee
        attr = EE_VARIANTS.get(name)
        if attr is not None:
            return getattr(self, attr)
        if name == "world":
            return np.eye(4)
        if name == "user":
            return self.world.user2world
        entity, frame = split_name(name)
        if entity in self.attached:
            obj = ee @ self.attached[entity]
        elif entity in self.bindings:
            obj = self.world.pose(self.bindings[entity])
        else:
            raise FrameError(f"unknown frame {name!r} (entity {entity!r} is not bound)")
        if frame is None:
            return obj
        try:
            return obj @ self.entity_frames[entity][frame]
        except KeyError:
            raise FrameError(
                f"unknown frame {name!r}: the bound object has no frame {frame!r}"
            ) from None

    def pose(self, spec: FrameSpec, ee: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pose (4, 4) of a frame reference when ``EE`` is ``ee`` (4, 4), ignoring its ``axis``."""
        H = self.base(spec.origin, ee)
        if spec.orientation_to or spec.copy_orientation or spec.world_orientation or spec.align:
            H = H.copy()
            if spec.world_orientation:
                H[:3, :3] = np.eye(3)
            if spec.copy_orientation:
                H[:3, :3] = self.base(spec.copy_orientation, ee)[:3, :3]
            if spec.orientation_to:
                d = self.base(spec.orientation_to, ee)[:3, 3] - H[:3, 3]
                if spec.horizontal:
                    d = d.copy()
                    d[2] = 0.0
                R = pointing_rotation(d, H[:3, 2])
                if R is not None:
                    H[:3, :3] = R
            if spec.align:
                ax, ref, ref_ax = spec.align
                a = _axis_vector(H, ax)
                b = _axis_vector(self.base(ref, ee), ref_ax)
                H[:3, :3] = _rotation_aligning(a, b) @ H[:3, :3]
        off = spec.offset_pose()
        if off is not None:
            H = H @ off
        return H

    def moves_with_ee(self, spec: FrameSpec) -> bool:
        """True when the reference depends on ``EE`` (the name itself or an attached entity)."""
        for n in spec.names():
            ent, _ = split_name(n)
            if n == "EE" or ent in self.attached:
                return True
        return False

    def pose_batch(self, spec: FrameSpec, ee: NDArray[np.float64]) -> NDArray[np.float64]:
        """Poses of a frame reference for K end-effector poses ``ee`` (K, 4, 4).

        Returns ``(K, 4, 4)``, or one ``(4, 4)`` (broadcastable) when the reference does not
        move with ``EE``; equal to ``pose(spec, ee[k])`` for every k.
        """
        if not self.moves_with_ee(spec):
            return self.pose(spec, ee[0])
        if spec.orientation_to or spec.align:  # per-pose rotations built from vectors
            return np.stack([self.pose(spec, e) for e in ee])
        H = self.base(spec.origin, ee)
        if spec.copy_orientation or spec.world_orientation:
            H = np.broadcast_to(H, ee.shape).copy()
            if spec.world_orientation:
                H[:, :3, :3] = np.eye(3)
            if spec.copy_orientation:
                H[:, :3, :3] = self.base(spec.copy_orientation, ee)[..., :3, :3]
        off = spec.offset_pose()
        if off is not None:
            H = H @ off
        return np.broadcast_to(H, ee.shape)

    def value(self, spec: FrameSpec, ee: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pose (4, 4), or a 3-vector when the reference has an ``axis``, with ``EE`` = ``ee``."""
        H = self.pose(spec, ee)
        if spec.axis is None:
            return H
        if spec.axis == "position":
            return H[:3, 3].copy()
        return _axis_vector(H, spec.axis)
