"""Trial outcomes: :class:`TrialResult` per trial, :class:`RunReport` per run."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np


@dataclass
class TrialResult:
    """Outcome of one trial (the per-trial object of ``sctlearn run --json``)."""

    trial: int
    seed: int
    success: bool
    time_s: float
    spill_ml: float
    max_force_n: float
    safety_stops: int
    mode_switches: int
    states_visited: list[str]
    outcome: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunReport:
    """All trials of one ``sctlearn run``."""

    skill: str
    world: str
    user: str
    control: str
    trials: list[TrialResult]

    @property
    def success_rate(self) -> float:
        return float(np.mean([t.success for t in self.trials])) if self.trials else 0.0

    @property
    def median_time_s(self) -> float | None:
        ok = [t.time_s for t in self.trials if t.success]
        return float(np.median(ok)) if ok else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "skill": self.skill,
            "world": self.world,
            "user": self.user,
            "control": self.control,
            "trials": [asdict(t) for t in self.trials],
            "success_rate": self.success_rate,
            "median_time_s": self.median_time_s,
        }
