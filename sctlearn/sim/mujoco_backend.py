"""MuJoCo physics backend of the simulated EDAN (``sctlearn run --physics mujoco``).

:class:`MujocoSim` keeps everything of :class:`~sctlearn.sim.engine.EdanSim` above the
controller — the 1 kHz frame interpolator, the whole-body wheelchair rule, the wrench
estimate's noise, the safety stop — and replaces the kinematic controller and quasi-static
contacts by rigid-body dynamics in MuJoCo (CPU, headless, 1 ms steps):

* **Model** (:func:`build_mjcf`): the wheelchair as a planar base (slide x, slide y, hinge
  yaw; 80 kg) driven to the whole-body controller's chair pose by a stiff PD; the 8-joint arm
  generated from the reference DH table (:data:`~sctlearn.sim.robot.DH_D`,
  :data:`~sctlearn.sim.robot.DH_ALPHA`; tilt joint at the mount), link masses
  :data:`LINK_MASS` (an LWR-III-like 15.4 kg arm) with the inertia of a uniform rod of the
  link's length and 6 cm radius, joint limits :data:`~sctlearn.sim.robot.JOINT_LIMITS`,
  joint damping 0.5 N·m·s/rad, rotor armature 0.1 kg·m²; a palm and two fingers on slide
  joints; every world object: tables (a slab and a leg), drawers on a slide joint with the
  object database's ``friction`` (Coulomb, ``frictionloss``), ``damping`` and end stop
  (``travel``), cabinet / room doors on a hinge (``max_angle``), free graspables with the
  database's ``mass``.
* **Control** (eq. 3.1–3.5): Cartesian impedance with gravity and Coriolis compensation,
  ``τ = Jᵀ(K·e − D·ẋ) + c(q, q̇) + N·(k_n(q₀ − q) − d_n·q̇)``, ``K`` from
  :class:`~sctlearn.sim.config.Impedance` or the state's ``stiffness`` parameter,
  ``D = 2ζ·sqrt(K·m_eff)`` with ``m_eff`` = :data:`EFFECTIVE_MASS`, and the elbow null-space
  task pulling towards the home configuration (``N = I − J⁺J``); the virtual workspace
  boundaries act as a spring force on the hand (§3.4.2); after a safety stop the arm only
  compensates gravity for the recovery time. Evaluated in Python every 1 ms step with
  preallocated buffers: ``J`` from ``mj_jacSite`` (every step), ``c`` = MuJoCo's
  ``qfrc_bias``; the joint-space gains (wheelchair and finger PDs and the null-space task in
  one 13 × 26 matrix) once per period, its null-space rows (``N``) every 10 ms.
* **Grasp**: closing the fingers within 3 cm / 0.5 rad of an object's grasp frame activates
  an equality constraint between hand and object at their relative pose (MuJoCo's soft
  constraint, ``solref`` :data:`GRASP_SOLREF`): a weld for free objects, a connect of the EE
  point for drawer and door handles, which turn in a hooked hand. It breaks (the object slips
  out, ``slips`` counts it) when its force exceeds :data:`WELD_BREAK_N`.
* **Contacts**: palm/finger contacts with tables are recorded as hand contacts (with their
  normal force) in the world, like the kinematic backend's. MuJoCo's sleeping is on: objects
  at rest that nothing touches cost nothing until the hand (or a moving body) reaches them.

The wrench the SCT runtime reads is the external wrench on the hand — the net contact wrench
on palm and fingers (a MuJoCo ``contact`` sensor, ``reduce="netforce"``) plus the grasp
constraint's force (a held object's weight and inertia, a handle's resistance), moved to the
EE point and low-passed at :data:`WRENCH_BANDWIDTH_HZ` — plus the reference noise: what the
real arm's torque-based estimate gives; unlike ``K·(x_D − x_M)`` it does not include the
arm's own dynamic lag.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn.sim.config import IMPEDANCE
from sctlearn.sim.engine import EdanSim, SimStatus
from sctlearn.sim.robot import DH_ALPHA, DH_D, HAND_OFFSET, JOINT_LIMITS, MOUNT_XYZ, chair_pose
from sctlearn.sim.world import SimWorld

__all__ = [
    "MujocoSim",
    "build_mjcf",
    "LINK_MASS",
    "EFFECTIVE_MASS",
    "GRASP_SOLREF",
    "COLLIDING_LINKS",
    "CHAIR_PD",
    "FINGER_PD",
    "WELD_BREAK_N",
    "WRENCH_BANDWIDTH_HZ",
]

#: Link masses (kg): tilt-joint housing, then the seven LWR links (an LWR-III-like arm).
LINK_MASS = np.array([2.0, 2.7, 2.7, 2.7, 2.7, 1.7, 1.6, 0.6])
#: Links whose capsule (radius 5 cm) collides with tables and fixed boxes: the upper arm (3)
#: and the forearm (5), which ends 7 cm before the wrist joint. The 7.8 cm wrist flange (7)
#: does not: the palm box (4 cm high) is smaller than the real hand, and a colliding flange
#: would reach a table before the palm does.
COLLIDING_LINKS = (3, 5)
#: Effective Cartesian mass (kg) of the damping law ``D = 2ζ·sqrt(K·m_eff)``.
EFFECTIVE_MASS = 3.0
#: ``solref`` (time constant s, damping ratio) of the grasp constraint (MuJoCo's soft
#: equality: a 20 ms critically damped spring whatever the object's mass).
GRASP_SOLREF = (0.02, 1.0)
#: Rotor-like inertia (kg·m², and kg) added to free objects' joints so slender objects stay
#: stable at the 1 ms step (a bottle's own inertia about its axis is ~1e-4 kg·m²).
GRASP_ARMATURE = 0.01
#: Force (N) above which the grasp lets go (the object slips out of the hand).
WELD_BREAK_N = 120.0
#: Wheelchair PD (N/m, N·m/rad per axis x, y, yaw): stiffness and damping towards the pose the
#: whole-body rule gives for the period.
CHAIR_PD = (np.array([8000.0, 8000.0, 3000.0]), np.array([1600.0, 1600.0, 600.0]))
#: Finger PD (N/m, N·s/m) towards open (+1 cm) or closed (−2 cm, squeezing).
FINGER_PD = (200.0, 5.0)
#: Bandwidth (Hz) of the external-wrench estimate (first-order low-pass of the contact
#: forces, like the momentum observer of a torque-controlled arm).
WRENCH_BANDWIDTH_HZ = 10.0


def _quat(R: NDArray[np.float64]) -> str:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return f"{w:.9f} {x:.9f} {y:.9f} {z:.9f}"


def _v(a: Any) -> str:
    return " ".join(f"{float(x):.6g}" for x in np.ravel(a))


def _pose_attrs(H: NDArray[np.float64]) -> str:
    return f'pos="{_v(H[:3, 3])}" quat="{_quat(H[:3, :3])}"'


def _arm_xml() -> str:
    """The arm as nested bodies following the standard DH convention ``Rz(θ) Tz(d) Rx(α)``."""
    L = np.r_[0.15, DH_D]
    L = np.where(L < 0.05, 0.08, L)
    parts = []
    lim = JOINT_LIMITS

    def inertial(k: int) -> str:
        m = LINK_MASS[k]
        length = float(L[k])
        ia = 0.5 * m * 0.06**2
        it = m * (3 * 0.06**2 + length**2) / 12.0
        return (
            f'<inertial pos="0 0 {length / 2:.4f}" mass="{m:.4g}" '
            f'diaginertia="{it:.5g} {it:.5g} {ia:.5g}"/>'
        )

    parts.append(f'<body name="mount" pos="{_v(MOUNT_XYZ)}">')
    parts.append(f'<joint name="q0" type="hinge" axis="0 1 0" range="{-lim[0]:.6f} {lim[0]:.6f}"/>')
    parts.append(inertial(0))
    for k in range(7):
        parts.append(f'<body name="link{k + 1}">')
        parts.append(
            f'<joint name="q{k + 1}" type="hinge" axis="0 0 1" '
            f'range="{-lim[k + 1]:.6f} {lim[k + 1]:.6f}"/>'
        )
        parts.append(inertial(k + 1))
        if DH_D[k] > 0:
            # upper arm, forearm and wrist collide with tables (contype 8); the shoulder
            # column next to the wheelchair does not
            ct = 8 if k + 1 in COLLIDING_LINKS else 0
            r = 0.03 if k == 6 else 0.05
            z1 = DH_D[k] - (0.07 if k == 4 else 0.0)  # the forearm ends 7 cm before the wrist
            parts.append(
                f'<geom name="link{k + 1}" type="capsule" '
                f'fromto="0 0 0 0 0 {z1:.4f}" size="{r}" contype="{ct}" '
                f'conaffinity="0" rgba="0.7 0.7 0.75 1"/>'
            )
        ca = math.cos(DH_ALPHA[k] / 2)
        sa = math.sin(DH_ALPHA[k] / 2)
        parts.append(f'<body name="frame{k + 1}" pos="0 0 {DH_D[k]:.4f}" quat="{ca} {sa} 0 0">')
    # flange = frame7; hand: palm behind the EE point, two fingers along the hand x
    parts.append(f'<body name="hand" pos="0 0 {HAND_OFFSET}">')
    parts.append('<site name="ee" pos="0 0 0"/>')
    parts.append(
        '<geom name="palm" type="box" pos="0 0 -0.06" size="0.035 0.02 0.025" mass="0.4" '
        'contype="2" conaffinity="0" rgba="0.3 0.3 0.35 1"/>'
    )
    for side, sgn in (("l", 1.0), ("r", -1.0)):
        parts.append(f'<body name="finger_{side}" pos="{sgn * 0.03} 0 -0.02">')
        parts.append(
            f'<joint name="finger_{side}" type="slide" axis="{sgn} 0 0" range="-0.025 0.01" '
            f'damping="5"/>'
        )
        parts.append(
            f'<geom name="finger_{side}" type="box" pos="0 -0.012 0.01" size="0.006 0.006 0.018" '
            f'mass="0.05" contype="4" conaffinity="0" rgba="0.2 0.2 0.2 1"/>'
        )
        parts.append("</body>")
    parts.append("</body>")
    parts.append("</body>" * 7)  # frame bodies
    parts.append("</body>" * 7)  # link bodies
    parts.append("</body>")  # mount
    return "\n".join(parts)


def _object_xml(o: Any) -> str:
    """One world object (static: contype 1, conaffinity 7 — hand, fingers and objects hit it;
    tables and fixed boxes 15 — the arm links too)."""
    p = o.params
    H = o.base
    fr = float(p.get("friction", 0.0))
    dmp = float(p.get("damping", 1.0))
    if o.kind == "fixed":
        sx, sy, sz = (float(x) for x in p["size"])
        top = float(p["top"])
        return (
            f'<body name="{o.id}" {_pose_attrs(H)}>'
            f'<geom name="{o.id}/top" type="box" pos="0 0 {top - 0.015}" '
            f'size="{sx / 2} {sy / 2} 0.015" contype="1" conaffinity="15" '
            f'rgba="0.6 0.45 0.3 1"/>'
            f'<geom name="{o.id}/leg" type="box" pos="0 0 {(top - 0.03) / 2}" '
            f'size="0.05 0.05 {(top - 0.03) / 2}" contype="1" conaffinity="15"/></body>'
        )
    boxes = p.get("boxes") or []
    geoms = []
    for i, b in enumerate(boxes):
        lo, hi = np.asarray(b[0], float), np.asarray(b[1], float)
        c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        geoms.append(
            f'<geom name="{o.id}/box{i}" type="box" pos="{_v(c)}" size="{_v(h)}" '
            f'contype="1" conaffinity="7" rgba="0.8 0.8 0.7 1"/>'
        )
    mass = float(p.get("mass", 1.0))
    if o.kind == "prismatic":
        travel = float(p["travel"])
        return (
            f'<body name="{o.id}" {_pose_attrs(H)}>'
            f'<joint name="{o.id}/joint" type="slide" axis="1 0 0" range="0 {travel}" '
            f'limited="true" damping="{dmp}" frictionloss="{fr}"/>'
            f'<inertial pos="-0.25 0 0" mass="{mass}" diaginertia="0.05 0.05 0.05"/>'
            + "".join(geoms)
            + "</body>"
        )
    if o.kind == "revolute":
        hinge, sign = o.hinge()
        hp = hinge[:3, 3]
        lo, hi = (0.0, float(p["max_angle"])) if sign > 0 else (-float(p["max_angle"]), 0.0)
        return (
            f'<body name="{o.id}" {_pose_attrs(H)}>'
            f'<joint name="{o.id}/joint" type="hinge" axis="0 0 1" pos="{_v(hp)}" '
            f'range="{lo} {hi}" limited="true" damping="{dmp}" frictionloss="{fr}"/>'
            f'<inertial pos="{_v(0.5 * hp)}" mass="{mass}" diaginertia="0.1 0.1 0.1"/>'
            + "".join(geoms)
            + "</body>"
        )
    # graspable: a free cylinder with the database's mass, standing on its origin
    h = float(p["height"])
    r = max(float(p["opening_radius"]), 0.025)
    return (
        f'<body name="{o.id}" {_pose_attrs(H)}>'
        f'<joint name="{o.id}/free" type="free" armature="{GRASP_ARMATURE}" damping="0"/>'
        f'<geom name="{o.id}/body" type="cylinder" pos="0 0 {h / 2}" size="{r} {h / 2}" '
        f'mass="{mass}" friction="{float(p.get("grip_friction", 1.0))} 0.01 0.001" '
        f'contype="1" conaffinity="1" rgba="0.8 0.2 0.2 1"/></body>'
    )


def _grasp_xml(world: SimWorld) -> str:
    """One inactive equality constraint per graspable thing: the grasp (see :class:`MujocoSim`).

    A free object gets a ``weld`` (position and orientation), a drawer or door handle a
    ``connect`` at the EE point (a hooked handle turns in the hand). The relative pose is set
    when the fingers close.
    """
    out = []
    for oid, o in world.objects.items():
        if o.kind == "graspable":
            out.append(
                f'<weld name="grasp:{oid}" body1="hand" body2="{oid}" active="false" '
                f'solref="{_v(GRASP_SOLREF)}"/>'
            )
        elif o.kind in ("prismatic", "revolute"):
            out.append(
                f'<connect name="grasp:{oid}" body1="hand" body2="{oid}" anchor="0 0 0" '
                f'active="false" solref="{_v(GRASP_SOLREF)}"/>'
            )
    return "\n    ".join(out)


def build_mjcf(world: SimWorld) -> str:
    """MJCF of the wheelchair, the arm (reference DH table) and every object of ``world``."""
    objs = "\n".join(_object_xml(o) for o in world.objects.values())
    return f"""<mujoco model="edan">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag sleep="enable"/>
  </option>
  <default><joint damping="0.5" armature="0.1"/><geom friction="0.8 0.01 0.001"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1" contype="1" conaffinity="7"/>
    <body name="chair">
      <joint name="chair_x" type="slide" axis="1 0 0" damping="0" armature="0"/>
      <joint name="chair_y" type="slide" axis="0 1 0" damping="0" armature="0"/>
      <joint name="chair_yaw" type="hinge" axis="0 0 1" damping="0" armature="0"/>
      <inertial pos="0 0 0.4" mass="80" diaginertia="6 6 6"/>
      {_arm_xml()}
    </body>
    {objs}
  </worldbody>
  <equality>
    {_grasp_xml(world)}
  </equality>
  <sensor>
    <contact name="hand_contacts" subtree1="hand" data="found force torque pos" reduce="netforce"/>
  </sensor>
</mujoco>
"""


class MujocoSim(EdanSim):
    """:class:`EdanSim` with MuJoCo rigid-body physics under the impedance controller.

    Same interface and parameters as :class:`EdanSim` (``controller_hz`` is fixed at the
    1 kHz physics rate). The world's object states (drawer opening, door angle, free-body
    poses) are read back from MuJoCo after each period, so tasks, success tests, the liquid
    model and recording work unchanged.

    What is computed where, per 1 ms step (docs/sim.md "MuJoCo backend"): Python evaluates
    eq. 3.1–3.5 — the site Jacobian by ``mj_jacSite`` into a preallocated buffer, the pose
    error, ``F = K·e − D·J·q̇``, ``τ = JᵀF + c(q, q̇) + N(k_n(q₀ − q) − q̇)`` with ``c`` MuJoCo's
    ``qfrc_bias`` and ``N`` refreshed every 10 ms — plus the wheelchair and finger PDs, as one
    linear map over the 13 controlled joints; MuJoCo computes the rigid-body step, the
    contacts, the grasp (an equality constraint) and the net contact wrench on the hand (a
    ``contact`` sensor); Python low-passes the wrench and checks the safety threshold.
    """

    #: Controlled joints: chair (3), arm (8), fingers (2) are the first 13 dofs and qpos
    #: entries of the model (:func:`build_mjcf` puts them first).
    N_CTRL = 13

    def __init__(self, world: SimWorld, seed: int = 0, **kw: Any) -> None:
        import mujoco

        self._mj = mujoco
        kw["controller_hz"] = 1000.0
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(world))
        self.data = mujoco.MjData(self.model)
        m = self.model
        jid = {m.joint(i).name: i for i in range(m.njnt)}
        names = ["chair_x", "chair_y", "chair_yaw", *(f"q{k}" for k in range(8))]
        names += ["finger_l", "finger_r"]
        adr_v = [int(m.jnt_dofadr[jid[n]]) for n in names]
        adr_q = [int(m.jnt_qposadr[jid[n]]) for n in names]
        if adr_v != list(range(self.N_CTRL)) or adr_q != list(range(self.N_CTRL)):
            raise AssertionError("build_mjcf must put chair, arm and fingers first")
        self._arm_q = np.arange(3, 11)
        self._arm_v = np.arange(3, 11)
        self._chair_q = np.arange(0, 3)
        self._chair_v = np.arange(0, 3)
        self._site = m.site("ee").id
        self._hand_body = m.body("hand").id
        self._obj_joint = {}
        self._obj_dof = {}
        for oid, o in world.objects.items():
            if o.kind in ("prismatic", "revolute"):
                self._obj_joint[oid] = m.jnt_qposadr[jid[f"{oid}/joint"]]
            elif o.kind == "graspable":
                self._obj_joint[oid] = m.jnt_qposadr[jid[f"{oid}/free"]]
                self._obj_dof[oid] = int(m.jnt_dofadr[jid[f"{oid}/free"]])
        self._body = {oid: m.body(oid).id for oid in world.objects}
        self._grasp_eq = {
            oid: m.equality(f"grasp:{oid}").id
            for oid, o in world.objects.items()
            if o.kind in ("graspable", "prismatic", "revolute")
        }
        self._table_geoms = {
            m.geom(f"{oid}/top").id: oid for oid, o in world.objects.items() if o.kind == "fixed"
        }
        self._hand_geoms = {m.geom(n).id for n in ("palm", "finger_l", "finger_r")}
        self._arm_geoms = {m.geom(f"link{k}").id for k in COLLIDING_LINKS}
        self._fixed_geoms = dict(self._table_geoms)
        self._fixed_geoms.update(
            {m.geom(f"{oid}/leg").id: oid for oid, o in world.objects.items() if o.kind == "fixed"}
        )
        sid = m.sensor("hand_contacts").id
        a = int(m.sensor_adr[sid])
        self._sens = self.data.sensordata[a : a + 10]  # found, force (3), torque (3), point (3)
        self._jac6 = np.zeros((6, m.nv))
        self.slips = 0
        super().__init__(world, seed, **kw)

    # ------------------------------------------------------------------ state
    def reset(self, seed=None, chair_offset=None, q_offset=None) -> None:  # type: ignore[override]
        super().reset(seed, chair_offset, q_offset)
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        d.qpos[self._chair_q] = self.ctrl.chair
        d.qpos[self._arm_q] = self.ctrl.q
        for oid, o in self.world.objects.items():
            if o.kind == "graspable":
                self._set_free_pose(oid, o.pose())
        mj.mj_forward(m, d)
        self._weld: str | None = None
        self._ext = np.zeros(6)
        self._alpha = 1.0 - math.exp(-2 * math.pi * WRENCH_BANDWIDTH_HZ * m.opt.timestep)
        self._q_home = self.ctrl.q.copy()
        self.slips = 0
        ee = self._ee()
        self.interp.reset(ee)
        self.desired = ee.copy()
        self.status = SimStatus.at_rest(ee, self.ctrl.q, self.ctrl.chair)

    def _set_free_pose(self, oid: str, H: NDArray[np.float64]) -> None:
        a = self._obj_joint[oid]
        self.data.qpos[a : a + 3] = H[:3, 3]
        self.data.qpos[a + 3 : a + 7] = [float(x) for x in _quat(H[:3, :3]).split()]

    def _ee(self) -> NDArray[np.float64]:
        d = self.data
        return se3.make_pose(
            d.site_xmat[self._site].reshape(3, 3).copy(), d.site_xpos[self._site].copy()
        )

    def _body_pose(self, bid: int) -> NDArray[np.float64]:
        d = self.data
        return se3.make_pose(d.xmat[bid].reshape(3, 3).copy(), d.xpos[bid].copy())

    def place(self, ee2world: NDArray[np.float64], iterations: int = 60) -> NDArray[np.float64]:
        A = super().place(ee2world, iterations)  # the kinematic solver finds the joints
        d = self.data
        d.qpos[self._arm_q] = self.ctrl.q
        d.qvel[:] = 0.0
        self._mj.mj_forward(self.model, d)
        A = self._ee()
        self.interp.reset(A)
        self.desired = A.copy()
        self.status.ee_frame = A.copy()
        self.status.ee_measured = A.copy()
        self.status.ee_desired = A.copy()
        return A

    def user2world(self) -> NDArray[np.float64]:
        return chair_pose(*self.data.qpos[self._chair_q])

    # ------------------------------------------------------------------ grasp
    def set_fingers(self, closed: bool) -> str | None:
        closed = bool(closed)
        if closed == self.fingers_closed:
            return None
        self.fingers_closed = closed
        ee = self._ee()
        self._sync_world()
        got = self.world.set_fingers(closed, ee)
        if closed and got is not None:
            self._grasp(got)
        elif not closed:
            self._release()
        return got

    def hold(self, ee2world: NDArray[np.float64]) -> str | None:
        """Close the fingers on the object the trial set-up put in the hand."""
        got = super().hold(ee2world)
        if got is not None:
            o = self.world.get(got)
            if o.kind == "graspable":  # it starts where the world says
                self._set_free_pose(got, o.pose())
                self._mj.mj_forward(self.model, self.data)
            self._grasp(got)
        return got

    def _grasp(self, oid: str) -> None:
        """Activate the grasp constraint of ``oid`` at the current relative pose.

        A free object: a weld with the object's pose in the hand frame (``eq_data[3:10]``); a
        drawer or door handle: a connect of the EE point (the hand origin) with the same point
        in the object's frame (``eq_data[3:6]``), so the handle can turn in the hooked hand.
        """
        m, d = self.model, self.data
        eq = self._grasp_eq[oid]
        ee = self._ee()
        obj = self._body_pose(self._body[oid])
        if self.world.get(oid).kind == "graspable":
            rel = se3.inv(ee) @ obj
            m.eq_data[eq, 0:3] = 0.0
            m.eq_data[eq, 3:6] = rel[:3, 3]
            m.eq_data[eq, 6:10] = [float(x) for x in _quat(rel[:3, :3]).split()]
        else:
            m.eq_data[eq, 0:3] = 0.0
            m.eq_data[eq, 3:6] = (se3.inv(obj) @ np.r_[ee[:3, 3], 1.0])[:3]
        d.eq_active[eq] = 1
        self._weld = oid

    def _release(self) -> None:
        if self._weld is not None:
            self.data.eq_active[self._grasp_eq[self._weld]] = 0
        self._weld = None

    def _grasp_wrench(self, p_ee: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        """Add the grasp constraint's wrench on the hand (world, about the EE point) to
        ``out``; break the grasp (the object slips out) above :data:`WELD_BREAK_N`.

        The equality rows come first among MuJoCo's constraints; their force is the force on
        the hand (``body1``), acting at the object origin (weld) or the EE point (connect).
        A weld's torque is read off the generalized constraint force on the object's free
        joint (rotational dofs: body frame).
        """
        d = self.data
        oid = self._weld
        ne = d.ne
        if ne < 3:
            return
        f = d.efc_force[0:3]
        if math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) > WELD_BREAK_N:
            self.slips += 1  # the object slips out of the hand
            self._release()
            self.world.attached = None
            self.world.obj_in_ee = None
            return
        out[:3] += f
        if ne >= 6 and oid in self._obj_dof:
            nv = self.model.nv
            a = self._obj_dof[oid]
            Jr = d.efc_J[: ne * nv].reshape(ne, nv)[:6, a + 3 : a + 6]
            bid = self._body[oid]
            tq_obj = d.xmat[bid].reshape(3, 3) @ (Jr.T @ d.efc_force[0:6])
            r = d.xpos[bid] - p_ee
            out[3:] += np.cross(r, f) - tq_obj

    # ------------------------------------------------------------------ control
    def _substeps(self) -> int:
        return int(round(self.rate / self.sct_rate))  # the 1 kHz samples of a period

    def _gain_matrix(
        self, chair_goal: NDArray[np.float64], want_f: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The joint-space part of the control law, linear in ``x = [q, q̇]`` of the 13
        controlled joints: ``τ = A·x + b`` — for one period, before the null space is set
        (:meth:`_null_space`).

        Rows: wheelchair PD to ``chair_goal`` (:data:`CHAIR_PD`), the arm's elbow null-space
        task (eq. 3.5), the finger PD to ``want_f``.
        """
        nc = self.N_CTRL
        A = np.zeros((nc, 2 * nc))
        b = np.zeros(nc)
        kc, dc = CHAIR_PD
        A[0:3, 0:3] = -np.diag(kc)
        A[0:3, nc : nc + 3] = -np.diag(dc)
        b[0:3] = kc * chair_goal
        kf, df = FINGER_PD
        A[11:13, 11:13] = -kf * np.eye(2)
        A[11:13, nc + 11 : nc + 13] = -df * np.eye(2)
        b[11:13] = kf * want_f
        return A, b

    def _null_space(self, J: NDArray[np.float64], A: NDArray[np.float64], b: NDArray[np.float64]):
        """Set the arm rows of ``A``, ``b`` to the null-space task ``N(k_n(q₀ − q) − q̇)`` with
        ``N = I − J⁺J``, ``J⁺ = Jᵀ(JJᵀ + λI)⁻¹`` (λ = 1e-9: the pseudo-inverse away from
        singularities, finite at them)."""
        nc = self.N_CTRL
        N = np.eye(8) - J.T @ np.linalg.solve(J @ J.T + 1e-9 * np.eye(6), J)
        kn = IMPEDANCE.k_null
        A[3:11, 3:11] = -kn * N
        A[3:11, nc + 3 : nc + 11] = -N
        b[3:11] = kn * (N @ self._q_home)

    def _control(self, targets: NDArray[np.float64], dt_period: float) -> SimStatus:
        mj, m, d = self._mj, self.model, self.data
        n = targets.shape[0]
        steps_per_target = max(1, int(round(dt_period / n / m.opt.timestep)))
        K = self.stiffness
        zeta = IMPEDANCE.damping_ratio
        Dv = np.r_[2 * zeta * np.sqrt(K[:3] * EFFECTIVE_MASS), 2 * zeta * np.sqrt(K[3:] * 0.05)]
        stop = False
        wrench = np.zeros(6)
        threshold = self.safety.threshold(self.safety_level)
        nc = self.N_CTRL

        site = self._site
        xpos, R = d.site_xpos[site], d.site_xmat[site].reshape(3, 3)
        jac6 = self._jac6
        jp, jr = jac6[:3], jac6[3:]
        J = jac6[:, 3:11]  # views: refreshed in place by mj_jacSite
        qd = d.qvel[3:11]
        qpos_c, qvel_c = d.qpos[:nc], d.qvel[:nc]
        bias = d.qfrc_bias[:11]  # gravity + Coriolis of wheelchair and arm
        applied = d.qfrc_applied[:nc]
        e = np.empty(6)
        e3 = e[:3]
        x = np.empty(2 * nc)
        raw = np.zeros(6)
        ext = self._ext
        sens = self._sens
        alpha, beta = self._alpha, 1.0 - self._alpha
        want_f = -0.02 if self.fingers_closed else 0.01
        # whole-body: the wheelchair follows the kinematic rule towards the period's target
        self.ctrl.q = d.qpos[3:11].copy()
        self.ctrl.chair = d.qpos[0:3].copy()
        self.ctrl.move_chair(targets[-1], dt_period)
        chair_goal = self.ctrl.chair.copy()
        boundaries = self.world.boundaries if len(self.world.boundaries) else None
        bforce = None
        A, b = self._gain_matrix(chair_goal, want_f)
        mj.mj_jacSite(m, d, jp, jr, site)
        for k in range(n):
            D = targets[k]
            pD, RD = D[:3, 3], D[:3, :3]
            if boundaries is not None and k % 10 == 0:
                bforce = boundaries.force(xpos) / K[:3]
            for _ in range(steps_per_target):
                mj.mj_jacSite(m, d, jp, jr, site)
                np.subtract(pD, xpos, out=e3)
                if bforce is not None:
                    e3 += bforce
                Me = RD @ R.T  # rotation error: sin(θ)·axis, the log to second order
                e[3] = 0.5 * (Me[2, 1] - Me[1, 2])
                e[4] = 0.5 * (Me[0, 2] - Me[2, 0])
                e[5] = 0.5 * (Me[1, 0] - Me[0, 1])
                if k % 10 == 0:
                    self._null_space(J, A, b)
                x[:nc] = qpos_c
                x[nc:] = qvel_c
                tau = A @ x
                tau += b
                tau[:11] += bias
                if self._recovery <= 0:  # compliant after a stop: gravity compensation only
                    tau[3:11] += J.T @ (K * e - Dv * (J @ qd))
                applied[:] = tau
                mj.mj_step(m, d)
                # the external wrench on the hand (world, about the EE point)
                if sens[0] > 0:
                    fx, fy, fz = -sens[1], -sens[2], -sens[3]
                    rx, ry, rz = sens[7] - xpos[0], sens[8] - xpos[1], sens[9] - xpos[2]
                    raw[0], raw[1], raw[2] = fx, fy, fz
                    raw[3] = -sens[4] + ry * fz - rz * fy
                    raw[4] = -sens[5] + rz * fx - rx * fz
                    raw[5] = -sens[6] + rx * fy - ry * fx
                else:
                    raw[:] = 0.0
                if self._weld is not None:
                    self._grasp_wrench(xpos, raw)
            # the estimate of the real arm is band-limited (a momentum observer): first-order
            # low-pass at WRENCH_BANDWIDTH_HZ, so contact impacts do not read as 100 N spikes
            ext *= beta
            ext += alpha * raw
            f = math.sqrt(ext[0] * ext[0] + ext[1] * ext[1] + ext[2] * ext[2])
            if f > self.max_force:
                self.max_force = f
            if self._recovery > 0:
                self._recovery -= dt_period / n
            elif f > threshold:
                stop = True
                self.safety_stops += 1
                self._recovery = self.safety.recovery_s
                M = self._ee()
                self.interp.reset(M)
                self.desired = M.copy()
                break
        if not stop:
            wrench = ext.copy()
        measured = self._ee()
        self._contacts()
        self._sync_world()
        self.ctrl.q = d.qpos[self._arm_q].copy()
        self.ctrl.chair = d.qpos[self._chair_q].copy()
        return self._end_period(targets[-1], measured, wrench, stop, dt_period)

    def step_shared(self, ee_sct, v_max=None, w_max=None):  # type: ignore[override]
        linear, frame = self.interp.period(ee_sct, v_max=v_max, w_max=w_max)
        if self._recovery > 0:
            here = self.status.ee_measured
            self.interp.reset(here)
            frame = np.repeat(here[None], frame.shape[0], axis=0)
        status = self._control(frame, frame.shape[0] / self.rate)
        return status, linear, frame

    def contact_points(self) -> list[tuple[NDArray[np.float64], float]]:
        """Every MuJoCo contact now, as ``(point (3,), normal force N)``."""
        mj, m, d = self._mj, self.model, self.data
        f6 = np.zeros(6)
        out = []
        for i in range(d.ncon):
            mj.mj_contactForce(m, d, i, f6)
            out.append((d.contact[i].pos.copy(), abs(float(f6[0]))))
        return out

    def _contacts(self) -> None:
        """Record the hand's contacts with table tops and the arm links' with tables."""
        mj, m, d = self._mj, self.model, self.data
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            table = self._table_geoms.get(g1) or self._table_geoms.get(g2)
            if table and (g1 in self._hand_geoms or g2 in self._hand_geoms):
                mj.mj_contactForce(m, d, i, f6)
                self.world.record_contact(table, abs(float(f6[0])))
                continue
            fixed = self._fixed_geoms.get(g1) or self._fixed_geoms.get(g2)
            if fixed and (g1 in self._arm_geoms or g2 in self._arm_geoms):
                mj.mj_contactForce(m, d, i, f6)
                self.world.record_contact(fixed, abs(float(f6[0])), part="arm")

    def _sync_world(self) -> None:
        d = self.data
        for oid, o in self.world.objects.items():
            a = self._obj_joint.get(oid)
            if a is None:
                continue
            if o.kind == "prismatic":
                o.q = float(d.qpos[a])
            elif o.kind == "revolute":
                _, sign = o.hinge()
                o.q = float(sign * d.qpos[a])
                o.__dict__.pop("_pose_cache", None)
            else:
                o.pose_ = self._body_pose(self._body[oid])
        if self.world.attached is not None and self._weld is not None:
            oid = self.world.attached
            ee = self._ee()
            o = self.world.get(oid)
            self.world.ee_in_obj = se3.inv(o.pose()) @ ee
            self.world.obj_in_ee = se3.inv(self.world.ee_in_obj)
