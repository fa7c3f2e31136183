"""Where the true phases of the bundled recordings are (``demos/<task>/truth.json``)."""

from __future__ import annotations

import json
from pathlib import Path

DEMOS = Path(__file__).resolve().parents[2] / "demos"


def phase_time(task: str, phase: str, demo: int = 0) -> float:
    """Mid-time (s) of a true phase of a bundled recording, so that tests find a segment by
    what it is, not by a time that regenerating the demos moves."""
    truth = json.loads((DEMOS / task / "truth.json").read_text())
    p = next(p for p in truth["demos"][demo]["phases"] if p["name"] == phase)
    return 0.5 * (p["t_start"] + p["t_end"])
