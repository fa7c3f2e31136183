"""The simulated EDAN control chain (thesis Fig. 3.2): interpolator → whole-body impedance.

:class:`EdanSim` advances the robot and the world one SCT period (1/30 s) at a time:

* shared control: :meth:`EdanSim.step_shared` takes ``E_SCT``, runs the 1 kHz frame
  interpolator over the period in closed form (one vectorised batch), and feeds the samples
  to the whole-body controller at ``controller_hz`` (default 30 Hz = once per period at the
  period's last sample; the controller's target moves at most ``v_max/30`` m between calls
  so a few damped-least-squares iterations track it — see ``docs/sim.md``);
* direct control: :meth:`EdanSim.step_direct` integrates the decoded velocity with eq. 3.8
  (stopping at workspace boundaries) to give ``E_VEL`` and feeds it to the same controller.

The controller's reached pose is passed through the world's quasi-static contact model and
the workspace boundaries to give ``E_MEASURED``; the impedance wrench estimate is
``K·(x_D − x_contact)`` plus an estimation error uniform within ±3 N (±0.3 N·m) that drifts
slowly (5 s correlation; the thesis reports a fluctuation within [-3, 3] N, §4.4.2), and a
safety stop (§3.4.3) fires when its force magnitude exceeds the active threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.special import erf

from sctlearn import se3
from sctlearn.sim.config import (
    IMPEDANCE,
    SAFETY,
    WRENCH_NOISE,
    WRENCH_SIGN,
    SafetyLevels,
    impedance_wrench,
)
from sctlearn.sim.interpolator import FrameInterpolator
from sctlearn.sim.robot import HOME_Q, JOINT_LIMITS, WholeBodyController, forward_kinematics
from sctlearn.sim.world import SimWorld

__all__ = ["EdanSim", "SimStatus", "SAFETY_LEVELS", "WRENCH_SIGN"]

#: Force thresholds (N) of the safety stop (§3.4.3) by ``torque_safety_level``
#: (:class:`~sctlearn.sim.config.SafetyLevels`).
SAFETY_LEVELS = {k: SAFETY.threshold(k) for k in ("default", "normal", "low", "high")}

_SQRT2 = np.sqrt(2.0)


@dataclass
class SimStatus:
    """Robot status after a period (what the SCT runtime reads, §4.5).

    Attributes
    ----------
    t : float
        Simulated time, s.
    ee_frame, ee_measured, ee_desired : (4, 4) arrays
        ``E_FRAME`` (interpolator output), ``E_MEASURED`` and the controller's desired pose.
    wrench : (6,) array
        Impedance wrench estimate exerted by the environment on the end-effector, world frame,
        N and N·m (see :data:`WRENCH_SIGN`).
    q : (8,) array
        Arm joints, rad.
    chair : (3,) array
        Wheelchair ``(x, y, yaw)``.
    fingers_closed : bool
    attached : str or None
    safety_stop : bool
        True in the period a safety stop fired.
    """

    t: float
    ee_frame: NDArray[np.float64]
    ee_measured: NDArray[np.float64]
    ee_desired: NDArray[np.float64]
    wrench: NDArray[np.float64]
    q: NDArray[np.float64]
    chair: NDArray[np.float64]
    fingers_closed: bool = False
    attached: str | None = None
    safety_stop: bool = False
    extra: dict = field(default_factory=dict)

    @classmethod
    def at_rest(
        cls, ee: NDArray[np.float64], q: NDArray[np.float64], chair: NDArray[np.float64]
    ) -> SimStatus:
        """The status before the first period: every EE pose ``ee``, no wrench, ``t = 0``."""
        return cls(0.0, ee.copy(), ee.copy(), ee.copy(), np.zeros(6), q.copy(), chair.copy())


class EdanSim:
    """Simulated EDAN in a :class:`~sctlearn.sim.world.SimWorld`.

    Parameters
    ----------
    world : SimWorld
    seed : int
        Seed of the wrench-noise generator.
    v_max, w_max : float
        Interpolator limits (m/s, rad/s); states may lower them per period.
    controller_hz : float
        Whole-body controller rate (Hz); a multiple of 30 up to 1000.
    noise : float
        Half-width of the uniform force noise, N (torque noise is a tenth, N·m).
    noise_tau : float
        Correlation time of the wrench noise, s.
    home_q : (8,) array, optional
        Start configuration of the arm (default :data:`~sctlearn.sim.robot.HOME_Q`).
    safety : SafetyLevels
        Safety-stop thresholds (§3.4.3).
    """

    sct_rate = 30.0
    rate = 1000.0

    def __init__(
        self,
        world: SimWorld,
        seed: int = 0,
        v_max: float = 0.1,
        w_max: float = 0.5,
        controller_hz: float = 30.0,
        noise: float = WRENCH_NOISE.force,
        noise_tau: float = WRENCH_NOISE.tau,
        home_q: NDArray[np.float64] | None = None,
        safety: SafetyLevels = SAFETY,
    ) -> None:
        self.safety = safety
        self.stiffness = IMPEDANCE.stiffness
        self.world = world
        self.seed = int(seed)
        self.v_max, self.w_max = float(v_max), float(w_max)
        self.controller_hz = float(controller_hz)
        self.noise = float(noise)
        self.noise_tau = float(noise_tau)
        self.home_q = HOME_Q.copy() if home_q is None else np.asarray(home_q, float)
        self.reset(seed)

    # ------------------------------------------------------------------ state
    def reset(
        self,
        seed: int | None = None,
        chair_offset: NDArray[np.float64] | None = None,
        q_offset: NDArray[np.float64] | None = None,
    ) -> None:
        """Reset robot, wheelchair, world and noise generator.

        Parameters
        ----------
        seed : int, optional
        chair_offset : (3,) array, optional
            Start of the wheelchair relative to the world file's, ``(dx, dy, dyaw)`` (m, rad).
        q_offset : (8,) array, optional
            Start configuration of the arm relative to :attr:`home_q`, rad (clipped to the
            joint limits).
        """
        if seed is not None:
            self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self._noise_state = self.rng.normal(size=6)
        self._noise_key: tuple[float, float, float] | None = None
        self.world.reset()
        chair = self.world.chair_start.copy()
        if chair_offset is not None:
            chair = chair + np.asarray(chair_offset, float)
        q = self.home_q.copy()
        if q_offset is not None:
            q = np.clip(q + np.asarray(q_offset, float), -JOINT_LIMITS, JOINT_LIMITS)
        self.ctrl = WholeBodyController(chair=chair, q=q)
        self._recovery = 0.0
        self.set_impedance(None)
        ee = self.ctrl.ee2world()
        self.interp = FrameInterpolator(ee, self.v_max, self.w_max, self.rate, self.sct_rate)
        self.t = 0.0
        self.fingers_closed = False
        self.safety_level = "default"
        self.safety_stops = 0
        self.max_force = 0.0
        self.desired = ee.copy()
        self.status = SimStatus.at_rest(ee, self.ctrl.q, self.ctrl.chair)

    def place(self, ee2world: NDArray[np.float64], iterations: int = 60) -> NDArray[np.float64]:
        """Move the arm (without simulated time passing) to ``ee2world``; returns the reached pose.

        Used to set up a trial that starts with an object in the hand.
        """
        for _ in range(iterations):
            A = self.ctrl.track(ee2world, 0.0)
        self.interp.reset(A)
        self.desired = A.copy()
        self.status.ee_frame = A.copy()
        self.status.ee_measured = A.copy()
        self.status.ee_desired = A.copy()
        self.status.q = self.ctrl.q.copy()
        return A

    def ee_home(self) -> NDArray[np.float64]:
        """End-effector pose of the home configuration at the wheelchair start."""
        from sctlearn.sim.robot import chair_pose

        return chair_pose(*self.world.chair_start) @ forward_kinematics(self.home_q)

    def user2world(self) -> NDArray[np.float64]:
        """Current wheelchair (user) frame."""
        return self.ctrl.chair2world()

    # ------------------------------------------------------------------ stepping
    def _substeps(self) -> int:
        return max(1, int(round(self.controller_hz / self.sct_rate)))

    def _control(self, targets: NDArray[np.float64], dt_period: float) -> SimStatus:
        """Run the controller over ``targets`` ``(m, 4, 4)`` (evenly spread over the period)."""
        m = targets.shape[0]
        dt = dt_period / m
        K = self.world.stiffness
        stop = False
        wrench = np.zeros(6)
        measured = self.status.ee_measured
        for k in range(m):
            D = targets[k]
            M = self.world.constrain(D, dt)
            if len(self.world.boundaries):
                M[:3, 3] = self.world.boundaries.project_out(M[:3, 3])
            A = self.ctrl.track(M, dt)
            if len(self.world.boundaries):
                # the virtual-environment forces act on the real end-effector (§3.4.2): the
                # arm's own tracking error (≤ 1 mm when reachable) cannot carry it inside
                A[:3, 3] = self.world.boundaries.project_out(A[:3, 3])
            measured = A
            # the impedance spring is stretched by the contact (D → M); tracking errors of the
            # arm itself (reach, joint limits) are not external forces; the hand also carries
            # the held object
            wrench = impedance_wrench(D, M, K, self.world.held_weight())
            f3 = wrench[:3]
            f = math.sqrt(float(f3 @ f3))  # = np.linalg.norm (sqrt of the dot product)
            self.max_force = max(self.max_force, f)
            if f > self.safety.threshold(self.safety_level):
                stop = True
                self.safety_stops += 1
                self._recovery = self.safety.recovery_s
                self.interp.reset(A)  # maximally compliant: the desired pose yields
                self.desired = A.copy()
                wrench = np.zeros(6)
                break
        return self._end_period(targets[-1], measured, wrench, stop, dt_period)

    def _end_period(
        self,
        target: NDArray[np.float64],
        measured: NDArray[np.float64],
        wrench: NDArray[np.float64],
        stop: bool,
        dt_period: float,
    ) -> SimStatus:
        """Close a controller period (both backends): the desired pose (the period's target,
        or the measured pose after a stop), the wrench noise, the liquid, the clock and
        :attr:`status` from :attr:`ctrl`'s joints."""
        self.desired = measured.copy() if stop else target.copy()
        noise = self._wrench_noise(dt_period)
        self.world.flow(dt_period)
        self.t += dt_period
        self.status = SimStatus(
            t=self.t,
            ee_frame=self.interp.output.copy(),
            ee_measured=measured.copy(),
            ee_desired=self.desired.copy(),
            wrench=wrench + noise,
            q=self.ctrl.q.copy(),
            chair=self.ctrl.chair.copy(),
            fingers_closed=self.fingers_closed,
            attached=self.world.attached,
            safety_stop=stop,
        )
        return self.status

    def _wrench_noise(self, dt: float) -> NDArray[np.float64]:
        """Estimation error of the wrench: uniform within ±noise N, drifting slowly.

        A unit Ornstein-Uhlenbeck process (correlation time :attr:`noise_tau`) is mapped
        through the normal CDF, so each sample is uniform on ±``noise`` (reference) while
        consecutive samples are correlated like a calibration error (the thesis' "fluctuating
        within [-3, 3] N"); white noise of that size would fire the 5 N relative thresholds
        of the library skills at random.
        """
        key = (dt, self.noise_tau, self.noise)
        if key != self._noise_key:  # per period length: the same numbers every period
            rho = float(np.exp(-dt / self.noise_tau))
            half = np.array([self.noise] * 3 + [0.1 * self.noise] * 3)
            self._noise_coef = (rho, np.sqrt(1 - rho * rho), half)
            self._noise_key = key
        rho, gain, half = self._noise_coef
        self._noise_state = rho * self._noise_state + gain * self.rng.normal(size=6)
        u = erf(self._noise_state / _SQRT2)  # uniform on (-1, 1)
        return u * half

    def contact_points(self) -> list[tuple[NDArray[np.float64], float]]:
        """Physics contacts of the last period as ``(point (3,), normal force N)``: none in the
        kinematic backend (its contacts are geometric), MuJoCo's in :class:`MujocoSim`."""
        return []

    def set_impedance(self, parameters: dict | None) -> None:
        """Cartesian stiffness from the active state's parameters (eq. 3.1–3.5).

        ``stiffness: K`` (N/m; rotation K/10 N·m/rad) or ``stiffness: [k_trans, k_rot]``;
        absent: the reference :data:`~sctlearn.sim.config.IMPEDANCE`. The kinematic backend's
        wrench estimate and joint-friction play scale with it; the MuJoCo backend's
        controller uses it.
        """
        k = (parameters or {}).get("stiffness")
        if k is None:
            K = IMPEDANCE.stiffness
        elif isinstance(k, (int, float)):
            K = np.array([float(k)] * 3 + [0.1 * float(k)] * 3)
        else:
            kt, kr = (float(x) for x in k)
            K = np.array([kt] * 3 + [kr] * 3)
        self.world.stiffness = K
        self.stiffness = K

    def hold(self, ee2world: NDArray[np.float64]) -> str | None:
        """Close the fingers at ``ee2world`` on what the trial set-up put there (wide catch)."""
        self.fingers_closed = True
        return self.world.set_fingers(True, ee2world, radius=0.05)

    def set_fingers(self, closed: bool) -> str | None:
        """Open or close the fingers at the measured pose; returns a newly grasped id."""
        closed = bool(closed)
        if closed == self.fingers_closed:
            return None
        self.fingers_closed = closed
        return self.world.set_fingers(closed, self.status.ee_measured)

    def step_shared(
        self,
        ee_sct: NDArray[np.float64],
        v_max: float | None = None,
        w_max: float | None = None,
    ) -> tuple[SimStatus, NDArray[np.float64], NDArray[np.float64]]:
        """One SCT period towards ``E_SCT``.

        Returns
        -------
        status : SimStatus
        linear, frame : (n, 4, 4) arrays
            The 1 kHz interpolator samples (before / after the filter).
        """
        if self._recovery > 0:
            # after a safety stop the arm stays compliant for the recovery time (§3.4.3): it
            # holds where it is, whatever is commanded, and the time counts in the trial
            self._recovery -= 1.0 / self.sct_rate
            here = self.status.ee_measured
            self.interp.reset(here)
            n = self.interp.samples_per_period()
            frame = np.repeat(here[None], n, axis=0)
            status = self._control(frame[-1:], n / self.rate)
            return status, frame, frame
        linear, frame = self.interp.period(ee_sct, v_max=v_max, w_max=w_max)
        m = self._substeps()
        if m == 1:  # the controller runs once, at the period's last sample
            targets = frame[-1:]
        else:
            targets = frame[np.linspace(0, frame.shape[0] - 1, m + 1)[1:].round().astype(int)]
        status = self._control(targets, frame.shape[0] / self.rate)
        return status, linear, frame

    def step_direct(
        self, velocity: NDArray[np.float64], angular: NDArray[np.float64] | None = None
    ) -> SimStatus:
        """One period of direct control: velocity integration with eq. 3.8 → controller.

        Parameters
        ----------
        velocity : (3,) array
            Desired translational velocity ``k_trans·u`` in the world, m/s.
        angular : (3,) array, optional
            Desired angular velocity in the world, rad/s.
        """
        dt = 1.0 / self.sct_rate
        if self._recovery > 0:  # compliant after a safety stop: no motion for the recovery time
            self._recovery -= dt
            velocity, angular = np.zeros(3), None
        D = self.desired.copy()
        if len(self.world.boundaries):
            p, _ = self.world.boundaries.integrate_velocity(D[:3, 3], velocity, dt)
        else:
            p = D[:3, 3] + np.asarray(velocity, float) * dt
        R = D[:3, :3]
        if angular is not None and np.any(angular):
            R = se3.so3_exp(np.asarray(angular, float) * dt) @ R
        new = se3.make_pose(R, p)
        m = self._substeps()
        s = np.arange(1, m + 1) / m
        targets = se3.interpolate(D, new, s)
        status = self._control(targets, dt)
        self.interp.reset(self.desired)
        return status
