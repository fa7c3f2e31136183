"""The simulated EDAN (thesis ch. 3): worlds, the robot and its controller, simulated users.

Public entry points:

* :func:`run_trials` — seeded trials of a skill with a simulated user (``sctlearn run``),
  giving a :class:`RunReport` of :class:`TrialResult`;
* :func:`record_demonstrations` — scripted kinesthetic demonstrations with ground truth
  (``sctlearn record``);
* :class:`SimWorld` (built from :class:`sctlearn.sct.WorldModel`), :class:`EdanSim` (the
  kinematic backend), the task registry :data:`TASKS` / :func:`task_for`, the user models
  (:func:`make_user`) and the reference parameters (:mod:`sctlearn.sim.config`).
"""

from sctlearn.sim.config import (
    IMPEDANCE,
    SAFETY,
    WRENCH_NOISE,
    Impedance,
    SafetyLevels,
    WrenchNoise,
    impedance_wrench,
)
from sctlearn.sim.demonstrator import record_demonstrations
from sctlearn.sim.engine import EdanSim, SimStatus
from sctlearn.sim.results import RunReport, TrialResult
from sctlearn.sim.runner import run_trials
from sctlearn.sim.tasks import DIRECT_TASKS, TASKS, Task, TaskContext, task_for
from sctlearn.sim.users import USER_MODELS, DirectUser, UserModel, make_user
from sctlearn.sim.world import SimWorld, resolve_world

__all__ = [
    "run_trials",
    "RunReport",
    "TrialResult",
    "record_demonstrations",
    "SimWorld",
    "resolve_world",
    "EdanSim",
    "SimStatus",
    "TASKS",
    "DIRECT_TASKS",
    "Task",
    "TaskContext",
    "task_for",
    "USER_MODELS",
    "UserModel",
    "DirectUser",
    "make_user",
    "Impedance",
    "WrenchNoise",
    "SafetyLevels",
    "IMPEDANCE",
    "WRENCH_NOISE",
    "SAFETY",
    "impedance_wrench",
]
