"""One small report of the main job shared by the demo tests (open-drawer, 1 trial per run)."""

from __future__ import annotations

import warnings

import pytest

#: The default suite's run: one task, 1 trial per run (each at most 40 s simulated), M = 2
#: CMA-ES restarts, 4 ranked displacements (the command itself always uses the thesis M = 20,
#: 200 ranked displacements and 120 s trials; the full-settings run is the slow test).
SMALL = {
    "tasks": "open-drawer",
    "trials": 1,
    "jobs": 2,
    "restarts": 2,
    "rank_displacements": 4,
    "max_trial_s": 40.0,
}


@pytest.fixture(scope="session")
def small_report(tmp_path_factory):
    """``run_demo`` on open-drawer into a folder that already holds an older report (marker,
    a stale file): the run must replace it as a whole."""
    from sctlearn.demo import MARKER, run_demo

    out = tmp_path_factory.mktemp("demo") / "report"
    out.mkdir()
    (out / MARKER).write_text("{}")
    (out / "stale.txt").write_text("from an older report")
    events = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = run_demo(out=out, progress=events.append, **SMALL)
    return {"out": out, "summary": summary, "events": events}
