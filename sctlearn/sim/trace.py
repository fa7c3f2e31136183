"""Recording a run as one ROS 2 MCAP (poses, wrench, joints, states, a Foxglove scene)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.errors import ArgumentError
from sctlearn.sim.engine import EdanSim
from sctlearn.sim.world import SimWorld


class Recorder:
    """Collects per-cycle samples of a run and writes them as one ROS 2 MCAP."""

    JOINTS = [f"edan_joint_{i}" for i in range(8)]

    def __init__(self) -> None:
        self.t: list[float] = []
        self.sct: list[NDArray] = []
        self.frame: list[NDArray] = []
        self.measured: list[NDArray] = []
        self.wrench: list[NDArray] = []
        self.q: list[NDArray] = []
        self.chair: list[NDArray] = []
        self.states: list[tuple[float, str]] = []
        self.objects: dict[str, list[NDArray]] = {}
        self.contacts: list[tuple[float, list[tuple[NDArray, float]]]] = []
        self.t_offset = 0.0

    def add(self, t: float, sim: EdanSim, ee_sct: NDArray, state: str | None) -> None:
        tt = self.t_offset + t
        st = sim.status
        self.t.append(tt)
        self.sct.append(ee_sct)
        self.frame.append(st.ee_frame)
        self.measured.append(st.ee_measured)
        self.wrench.append(st.wrench)
        self.q.append(st.q)
        self.chair.append(sim.ctrl.chair2world())
        if state is not None and (not self.states or self.states[-1][1] != state):
            self.states.append((tt, state))
        for oid, o in sim.world.objects.items():
            self.objects.setdefault(oid, []).append(o.pose().copy())
        pts = sim.contact_points()
        if pts:
            self.contacts.append((tt, pts))

    def write(self, path: str | Path, world: SimWorld) -> Path:
        from sctlearn.io.mcap_write import Ros2McapWriter

        t = np.asarray(self.t)
        if t.size == 0:
            raise ArgumentError("nothing to record", param="record")
        with Ros2McapWriter(path) as w:
            # the measured pose is the one PoseStamped topic (what `sctlearn info` picks); the
            # desired (E_SCT) and interpolated (E_FRAME) poses go on /tf as frames
            w.write_pose("/ee_pose", t, np.array(self.measured), "world")
            w.write_tf(t, "world", "sct_target", np.array(self.sct))
            w.write_tf(t, "world", "ee_frame", np.array(self.frame))
            w.write_wrench("/ee_wrench", t, np.array(self.wrench), "world")
            w.write_joint_state("/joint_states", t, self.JOINTS, np.array(self.q))
            for ts, s in self.states:
                w.write_string("/sct/state", ts, s)
            w.write_tf(t, "world", "wheelchair", np.array(self.chair))
            for oid, P in self.objects.items():
                w.write_tf(t, "world", oid, np.array(P))
            for k in range(0, t.size, 6):  # 5 Hz scene
                w.write_protobuf(
                    "/scene",
                    float(t[k]),
                    _scene(world, {o: P[k] for o, P in self.objects.items()}, float(t[k])),
                )
            for ts, pts in self.contacts:  # physics contacts (MuJoCo backend) as markers
                w.write_protobuf("/contacts", float(ts), _contact_markers(pts, float(ts)))
        return Path(path)


def _contact_markers(pts: list[tuple[NDArray, float]], t: float) -> Any:
    """One ``SceneUpdate`` with a sphere per contact (radius grows with the normal force)."""
    from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive

    upd = SceneUpdate()
    ent = SceneEntity()
    ent.frame_id = "world"
    ent.id = "contacts"
    ent.timestamp.FromNanoseconds(int(round(t * 1e9)))
    ent.lifetime.FromNanoseconds(int(0.05 * 1e9))
    for p, f in pts:
        sp = SpherePrimitive()
        sp.pose.position.x, sp.pose.position.y, sp.pose.position.z = map(float, p)
        sp.pose.orientation.w = 1.0
        r = 0.01 + min(float(f), 50.0) * 0.0006
        sp.size.x = sp.size.y = sp.size.z = 2 * r
        sp.color.r, sp.color.g, sp.color.b, sp.color.a = 1.0, 0.5, 0.0, 0.9
        ent.spheres.append(sp)
    upd.entities.append(ent)
    return upd


def _scene(world: SimWorld, poses: dict[str, NDArray], t: float) -> Any:
    from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
    from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    upd = SceneUpdate()
    for oid, H in poses.items():
        o = world.objects[oid]
        ent = SceneEntity()
        ent.frame_id = "world"
        ent.id = oid
        ent.timestamp.FromNanoseconds(int(round(t * 1e9)))
        cube = CubePrimitive()
        if o.kind == "fixed":
            sx, sy, _ = o.params["size"]
            top = float(o.params["top"])
            center = H @ se3.make_pose(np.eye(3), [0, 0, top - 0.015])
            size = (sx, sy, 0.03)
            rgba = (0.6, 0.5, 0.4, 1.0)
        elif o.kind == "graspable":
            h = float(o.params.get("height", 0.1))
            r = float(o.params.get("opening_radius", 0.03)) * 2
            center = H @ se3.make_pose(np.eye(3), [0, 0, h / 2])
            size = (r, r, h)
            rgba = (0.8, 0.1, 0.1, 1.0)
        else:
            lo, hi = (np.asarray(x, float) for x in o.params["footprint"])
            center = H @ se3.make_pose(np.eye(3), 0.5 * (lo + hi))
            size = tuple(hi - lo)
            rgba = (0.3, 0.5, 0.8, 0.8)
        p, q = se3.pq_from_poses(center)
        cube.pose.position.x, cube.pose.position.y, cube.pose.position.z = map(float, p)
        (
            cube.pose.orientation.x,
            cube.pose.orientation.y,
            cube.pose.orientation.z,
            cube.pose.orientation.w,
        ) = map(float, q)
        cube.size.x, cube.size.y, cube.size.z = map(float, size)
        cube.color.r, cube.color.g, cube.color.b, cube.color.a = rgba
        ent.cubes.append(cube)
        upd.entities.append(ent)
    return upd
