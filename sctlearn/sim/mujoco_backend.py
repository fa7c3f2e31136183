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
  compensates gravity for the recovery time.
* **Grasp**: closing the fingers within 3 cm / 0.5 rad of an object's grasp frame ties the
  object to the hand by a spring-damper "weld" (:data:`WELD_K`; position and orientation for
  free objects, position only for drawer and door handles, which turn in a hooked hand); it
  breaks (the object slips
  out, ``slips`` counts it) when its force exceeds :data:`WELD_BREAK_N`.
* **Contacts**: palm/finger contacts with tables are recorded as hand contacts (with their
  normal force) in the world, like the kinematic backend's.

The wrench the SCT runtime reads is the external wrench on the hand (contact forces on palm
and fingers plus the grasp spring) plus the reference noise — what the real arm's torque-based
estimate gives; unlike ``K·(x_D − x_M)`` it does not include the arm's own dynamic lag.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sctlearn import se3
from sctlearn._rotations import rot_log1
from sctlearn.sim.config import IMPEDANCE
from sctlearn.sim.engine import EdanSim, SimStatus
from sctlearn.sim.robot import DH_ALPHA, DH_D, HAND_OFFSET, JOINT_LIMITS, MOUNT_XYZ, chair_pose
from sctlearn.sim.world import SimWorld

__all__ = [
    "MujocoSim",
    "build_mjcf",
    "LINK_MASS",
    "EFFECTIVE_MASS",
    "WELD_K",
    "WELD_BREAK_N",
    "WRENCH_BANDWIDTH_HZ",
]

#: Link masses (kg): tilt-joint housing, then the seven LWR links (an LWR-III-like arm).
LINK_MASS = np.array([2.0, 2.7, 2.7, 2.7, 2.7, 1.7, 1.6, 0.6])
#: Effective Cartesian mass (kg) of the damping law ``D = 2ζ·sqrt(K·m_eff)``.
EFFECTIVE_MASS = 3.0
#: Stiffness (N/m, N·m/rad) of the grasp "weld" spring.
WELD_K = (4000.0, 40.0)
#: Rotor-like inertia (kg·m², and kg) added to free objects' joints so the grasp spring stays
#: stable at the 1 ms step for slender objects (a bottle's own inertia about its axis is
#: ~1e-4 kg·m²).
GRASP_ARMATURE = 0.01
#: Force (N) above which the grasp lets go (the object slips out of the hand).
WELD_BREAK_N = 120.0
#: Bandwidth (Hz) of the external-wrench estimate (first-order low-pass of the contact
#: forces, like the momentum observer of a torque-controlled arm).
WRENCH_BANDWIDTH_HZ = 10.0


def _slice(idx: NDArray[np.int64]) -> slice | NDArray[np.int64]:
    """A slice for contiguous indices (cheaper in the 1 kHz loop), else the indices."""
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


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
            parts.append(
                f'<geom type="capsule" fromto="0 0 0 0 0 {DH_D[k]:.4f}" size="0.05" '
                f'contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>'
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
    """One world object (static: contype 1, conaffinity 7 — hand, fingers and objects hit it)."""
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
            f'size="{sx / 2} {sy / 2} 0.015" contype="1" conaffinity="7" rgba="0.6 0.45 0.3 1"/>'
            f'<geom type="box" pos="0 0 {(top - 0.03) / 2}" size="0.05 0.05 {(top - 0.03) / 2}" '
            f'contype="1" conaffinity="7"/></body>'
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


def build_mjcf(world: SimWorld) -> str:
    """MJCF of the wheelchair, the arm (reference DH table) and every object of ``world``."""
    objs = "\n".join(_object_xml(o) for o in world.objects.values())
    return f"""<mujoco model="edan">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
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
</mujoco>
"""


class MujocoSim(EdanSim):
    """:class:`EdanSim` with MuJoCo rigid-body physics under the impedance controller.

    Same interface and parameters as :class:`EdanSim` (``controller_hz`` is fixed at the
    1 kHz physics rate). The world's object states (drawer opening, door angle, free-body
    poses) are read back from MuJoCo after each period, so tasks, success tests, the liquid
    model and recording work unchanged.
    """

    def __init__(self, world: SimWorld, seed: int = 0, **kw: Any) -> None:
        import mujoco

        self._mj = mujoco
        kw["controller_hz"] = 1000.0
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(world))
        self.data = mujoco.MjData(self.model)
        m = self.model
        jid = {m.joint(i).name: i for i in range(m.njnt)}
        self._arm_q = np.array([m.jnt_qposadr[jid[f"q{k}"]] for k in range(8)])
        self._arm_v = np.array([m.jnt_dofadr[jid[f"q{k}"]] for k in range(8)])
        self._chair_q = np.array(
            [m.jnt_qposadr[jid[n]] for n in ("chair_x", "chair_y", "chair_yaw")]
        )
        self._chair_v = np.array(
            [m.jnt_dofadr[jid[n]] for n in ("chair_x", "chair_y", "chair_yaw")]
        )
        self._finger_v = np.array([m.jnt_dofadr[jid[f"finger_{s}"]] for s in ("l", "r")])
        self._finger_q = np.array([m.jnt_qposadr[jid[f"finger_{s}"]] for s in ("l", "r")])
        self._slices = tuple(
            _slice(x)
            for x in (
                self._arm_v,
                self._arm_q,
                self._chair_v,
                self._chair_q,
                self._finger_v,
                self._finger_q,
            )
        )
        self._site = m.site("ee").id
        self._hand_body = m.body("hand").id
        self._obj_joint = {}
        for oid, o in world.objects.items():
            if o.kind in ("prismatic", "revolute"):
                self._obj_joint[oid] = m.jnt_qposadr[jid[f"{oid}/joint"]]
            elif o.kind == "graspable":
                self._obj_joint[oid] = m.jnt_qposadr[jid[f"{oid}/free"]]
        self._body = {oid: m.body(oid).id for oid in world.objects}
        self._table_geoms = {
            m.geom(f"{oid}/top").id: oid for oid, o in world.objects.items() if o.kind == "fixed"
        }
        self._hand_geoms = {m.geom(n).id for n in ("palm", "finger_l", "finger_r")}
        self._is_hand = np.zeros(m.ngeom, bool)
        self._is_hand[list(self._hand_geoms)] = True
        self._jac_p = np.zeros((3, m.nv))
        self._jac_r = np.zeros((3, m.nv))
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
                a = self._obj_joint[oid]
                H = o.pose()
                d.qpos[a : a + 3] = H[:3, 3]
                d.qpos[a + 3 : a + 7] = [float(x) for x in _quat(H[:3, :3]).split()]
        mj.mj_forward(m, d)
        self._weld: tuple[str, NDArray[np.float64]] | None = None
        self._weld_f = np.zeros(6)
        self._ext = np.zeros(6)
        self._alpha = 1.0 - math.exp(-2 * math.pi * WRENCH_BANDWIDTH_HZ * m.opt.timestep)
        self._q_home = self.ctrl.q.copy()
        self.slips = 0
        ee = self._ee()
        self.interp.reset(ee)
        self.desired = ee.copy()
        self.status = SimStatus.at_rest(ee, self.ctrl.q, self.ctrl.chair)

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
            obj = self._body_pose(self._body[got])
            self._weld = (got, se3.inv(ee) @ obj)  # obj2ee at the grasp
        elif not closed:
            self._weld = None
        return got

    def hold(self, ee2world: NDArray[np.float64]) -> str | None:
        """Close the fingers on the object the trial set-up put in the hand."""
        got = super().hold(ee2world)
        if got is not None:
            self._hold_start_pose(got)
        return got

    def _hold_start_pose(self, oid: str) -> None:
        """A free object placed in the hand by the trial set-up starts where the world says."""
        o = self.world.get(oid)
        if o.kind != "graspable":
            return
        a = self._obj_joint[oid]
        H = o.pose()
        d = self.data
        d.qpos[a : a + 3] = H[:3, 3]
        d.qpos[a + 3 : a + 7] = [float(x) for x in _quat(H[:3, :3]).split()]
        self._mj.mj_forward(self.model, d)
        self._weld = (oid, se3.inv(self._ee()) @ H)

    def _weld_forces(self, ee: NDArray[np.float64]) -> None:
        """Spring-damper between the grasp pose and the object; breaks above the limit."""
        if self._weld is None:
            return
        oid, obj2ee = self._weld
        mj, m, d = self._mj, self.model, self.data
        bid = self._body[oid]
        want = ee @ obj2ee
        cur = self._body_pose(bid)
        v_obj, v_hand = np.zeros(6), np.zeros(6)
        mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, bid, v_obj, 0)
        mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, self._hand_body, v_hand, 0)
        kp, kr = WELD_K
        mass = float(m.body_subtreemass[bid]) + GRASP_ARMATURE
        # critically damped for the object alone (explicit forces: stable at the 1 ms step)
        f = kp * (want[:3, 3] - cur[:3, 3]) - 2.0 * math.sqrt(kp * mass) * (v_obj[3:] - v_hand[3:])
        tq = kr * rot_log1(want[:3, :3] @ cur[:3, :3].T) - 2.0 * math.sqrt(kr * GRASP_ARMATURE) * (
            v_obj[:3] - v_hand[:3]
        )
        if self.world.get(oid).kind != "graspable":
            tq = np.zeros(3)  # a hooked handle turns in the hand: position only
        if float(np.linalg.norm(f)) > WELD_BREAK_N:
            self.slips += 1  # the object slips out of the hand
            self._weld = None
            self.world.attached = None
            self.world.obj_in_ee = None
            return
        self._weld_f = np.r_[f, tq]
        mj.mj_applyFT(m, d, f, tq, cur[:3, 3], bid, d.qfrc_applied)
        mj.mj_applyFT(m, d, -f, -tq, cur[:3, 3], self._hand_body, d.qfrc_applied)

    # ------------------------------------------------------------------ control
    def _substeps(self) -> int:
        return 10**6  # every 1 kHz interpolator sample goes to the controller

    def _control(self, targets: NDArray[np.float64], dt_period: float) -> SimStatus:
        mj, m, d = self._mj, self.model, self.data
        n = targets.shape[0]
        steps_per_target = max(1, int(round(dt_period / n / m.opt.timestep)))
        K = self.stiffness
        zeta = IMPEDANCE.damping_ratio
        Dlin = 2 * zeta * np.sqrt(K[:3] * EFFECTIVE_MASS)
        Drot = 2 * zeta * np.sqrt(K[3:] * 0.05)
        stop = False
        wrench = np.zeros(6)
        N = None
        av, aq, cvi, cqi, fv, fq = self._slices
        threshold = self.safety.threshold(self.safety_level)

        xpos, xmat = d.site_xpos[self._site], d.site_xmat[self._site]
        J = np.empty((6, 8))
        e = np.empty(6)
        F = np.zeros(6)
        Dv = np.r_[Dlin, Drot]
        kc, dc = np.array([8000.0, 8000.0, 3000.0]), np.array([1600.0, 1600.0, 600.0])
        want_f = -0.02 if self.fingers_closed else 0.01
        # whole-body: the wheelchair follows the kinematic rule towards the period's target
        self.ctrl.q = d.qpos[aq].copy()
        self.ctrl.chair = d.qpos[cqi].copy()
        self.ctrl.move_chair(targets[-1], dt_period)
        chair_goal = self.ctrl.chair.copy()
        bforce = np.zeros(3)
        for k in range(n):
            D = targets[k]
            pD, RD = D[:3, 3], D[:3, :3]
            if len(self.world.boundaries) and k % 10 == 0:
                bforce = self.world.boundaries.force(xpos) / K[:3]
            for _ in range(steps_per_target):
                d.qfrc_applied[:] = 0.0
                mj.mj_jacSite(m, d, self._jac_p, self._jac_r, self._site)
                J[:3] = self._jac_p[:, av]
                J[3:] = self._jac_r[:, av]
                qd = d.qvel[av]
                xd = J @ qd
                R = xmat.reshape(3, 3)
                e[:3] = pD - xpos + bforce
                Me = RD @ R.T  # rotation error: sin(θ)·axis, the log to second order
                e[3] = 0.5 * (Me[2, 1] - Me[1, 2])
                e[4] = 0.5 * (Me[0, 2] - Me[2, 0])
                e[5] = 0.5 * (Me[1, 0] - Me[0, 1])
                if self._recovery > 0:
                    F[:] = 0.0  # compliant: gravity compensation only
                else:
                    F = K * e - Dv * xd
                tau = J.T @ F + d.qfrc_bias[av]
                if N is None or k % 10 == 0:
                    N = np.eye(8) - np.linalg.pinv(J) @ J
                tau += N @ (IMPEDANCE.k_null * (self._q_home - d.qpos[aq]) - qd)
                d.qfrc_applied[av] = tau
                d.qfrc_applied[cvi] = (
                    kc * (chair_goal - d.qpos[cqi]) - dc * d.qvel[cvi] + d.qfrc_bias[cvi]
                )
                d.qfrc_applied[fv] = 200.0 * (want_f - d.qpos[fq]) - 5.0 * d.qvel[fv]
                if self._weld is not None:
                    self._weld_forces(self._ee())
                mj.mj_step(m, d)
            # the estimate of the real arm is band-limited (a momentum observer): first-order
            # low-pass at WRENCH_BANDWIDTH_HZ, so contact impacts do not read as 100 N spikes
            self._ext += self._alpha * (self._external_wrench() - self._ext)
            ext = self._ext.copy()
            f = float(np.sqrt((ext[:3] ** 2).sum()))
            self.max_force = max(self.max_force, f)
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
            wrench = ext
        measured = self._ee()
        self._contacts()
        self._sync_world()
        self.desired = measured.copy() if stop else targets[-1].copy()
        noise = self._wrench_noise(dt_period)
        self.world.flow(dt_period)
        self.t += dt_period
        self.ctrl.q = d.qpos[self._arm_q].copy()
        self.ctrl.chair = d.qpos[self._chair_q].copy()
        self.status = SimStatus(
            t=self.t,
            ee_frame=self.interp.output.copy(),
            ee_measured=measured,
            ee_desired=self.desired.copy(),
            wrench=wrench + noise,
            q=self.ctrl.q.copy(),
            chair=self.ctrl.chair.copy(),
            fingers_closed=self.fingers_closed,
            attached=self.world.attached,
            safety_stop=stop,
        )
        return self.status

    def step_shared(self, ee_sct, v_max=None, w_max=None):  # type: ignore[override]
        linear, frame = self.interp.period(ee_sct, v_max=v_max, w_max=w_max)
        if self._recovery > 0:
            here = self.status.ee_measured
            self.interp.reset(here)
            frame = np.repeat(here[None], frame.shape[0], axis=0)
        status = self._control(frame, frame.shape[0] / self.rate)
        return status, linear, frame

    def _external_wrench(self) -> NDArray[np.float64]:
        """Wrench the environment exerts on the hand (world frame, N, N·m about the EE point):
        contact forces on the palm and fingers plus the grasp spring (a held object's weight
        and inertia) — what a momentum observer of the real arm estimates."""
        mj, m, d = self._mj, self.model, self.data
        out = np.zeros(6)
        p0 = d.site_xpos[self._site]
        f6 = np.zeros(6)
        n = d.ncon
        if n:
            hits = np.flatnonzero(
                self._is_hand[d.contact.geom1[:n]] | self._is_hand[d.contact.geom2[:n]]
            )
        else:
            hits = ()
        for i in hits:
            c = d.contact[int(i)]
            mj.mj_contactForce(m, d, int(i), f6)
            fw = c.frame.reshape(3, 3).T @ f6[:3]  # on geom2, world
            if int(c.geom1) in self._hand_geoms:
                fw = -fw
            out[:3] += fw
            out[3:] += np.cross(c.pos - p0, fw)
        if self._weld is not None:
            out[:3] -= self._weld_f[:3]
            out[3:] -= self._weld_f[3:]
        return out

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
        mj, m, d = self._mj, self.model, self.data
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            hand = g1 in self._hand_geoms or g2 in self._hand_geoms
            table = self._table_geoms.get(g1) or self._table_geoms.get(g2)
            if hand and table:
                mj.mj_contactForce(m, d, i, f6)
                self.world.record_contact(table, abs(float(f6[0])))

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
