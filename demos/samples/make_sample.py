"""Generate ``drawer_demo.mcap``: a small synthetic drawer-opening demonstration.

The end-effector approaches the drawer handle, pushes against it (contact, trigger pressed,
gripper closes), then pulls the drawer 0.25 m open along a straight line and releases.
Written with sctlearn's own ROS 2 MCAP writer; seeded, so reruns give the same data
on the same machine and library versions (another CPU may differ in the last bit of a float;
``tests/io/test_io_reproducible.py`` compares the decoded values with tolerances).

Topics: ``/ee_pose`` (PoseStamped, world), ``/ee_wrench`` (WrenchStamped), ``/trigger``
(Bool), ``/gripper/joint_states`` (JointState), ``/tf`` (world → drawer_handle).

Run: ``python demos/samples/make_sample.py [OUT.mcap]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from sctlearn import se3
from sctlearn.io import Demonstration, write_demonstration

RATE = 50.0  # Hz
SEED = 20261213


def make_demo(seed: int = SEED) -> Demonstration:
    """The drawer demonstration (world frame), ~9 s at 50 Hz."""
    rng = np.random.default_rng(seed)
    handle0 = np.array([0.65, 0.0, 0.45])  # closed drawer handle position (m)
    pull_dir = np.array([-1.0, 0.0, 0.0])  # the drawer slides towards the robot
    # phases (s): approach, push (contact), pull, hold/release
    t_app, t_push, t_pull, t_end = 3.0, 4.0, 7.5, 8.5
    t = np.arange(0.0, t_end, 1.0 / RATE)
    start = np.array([0.30, 0.25, 0.60])
    grasp = handle0 - 0.005 * pull_dir  # 5 mm into the handle when pushing
    open_dist = 0.25

    def smooth(s: np.ndarray) -> np.ndarray:  # minimum-jerk profile on [0, 1]
        s = np.clip(s, 0.0, 1.0)
        return 10 * s**3 - 15 * s**4 + 6 * s**5

    s_app = smooth(t / t_app)
    s_push = smooth((t - t_app) / (t_push - t_app))
    s_pull = smooth((t - t_push) / (t_pull - t_push))
    pos = start + s_app[:, None] * (handle0 - start)
    pos = pos + s_push[:, None] * (grasp - handle0)
    pos = pos + s_pull[:, None] * (open_dist * pull_dir + (handle0 - grasp))
    pos += rng.normal(scale=3e-4, size=pos.shape)  # tracking noise

    # gripper z axis points at the drawer (+x); a small wrist rotation during the approach
    R_grasp = se3.matrices_from_euler_xyz([0.0, np.pi / 2, 0.0])
    R_start = se3.matrices_from_euler_xyz([0.3, np.pi / 2 - 0.4, 0.2])
    R = se3.slerp(R_start, R_grasp, s_app)
    poses = se3.make_pose(R, pos)

    # handle: fixed until the pull starts, then moves with the end-effector along the line
    handle = handle0 + s_pull[:, None] * open_dist * pull_dir
    handle_poses = se3.make_pose(np.eye(3), handle)

    # wrench on the end-effector (world frame): contact push, then drawer friction
    wrench = rng.normal(scale=0.15, size=(t.shape[0], 6))
    wrench[:, 3:] *= 0.1
    push = (t >= t_app) & (t < t_push)
    wrench[push, 0] += -8.0 * np.sin(np.pi * (t[push] - t_app) / (t_push - t_app))
    pull = (t >= t_push) & (t < t_pull)
    wrench[pull, 0] += 6.0 + 2.0 * np.sin(2 * np.pi * (t[pull] - t_push) / (t_pull - t_push))

    gripper = np.where((t >= t_app + 0.5) & (t < t_pull + 0.3), 0.02, 0.08)
    triggers = np.array([t_app + 0.5, t_pull + 0.3])  # grasp, release
    return Demonstration(
        t=t,
        poses=poses,
        wrench=wrench,
        gripper=gripper,
        triggers=triggers,
        objects={"drawer_handle": handle_poses},
    )


def main(out: str | None = None) -> Path:
    path = Path(out) if out else Path(__file__).with_name("drawer_demo.mcap")
    return write_demonstration(make_demo(), path)


if __name__ == "__main__":
    print(main(sys.argv[1] if len(sys.argv) > 1 else None))
