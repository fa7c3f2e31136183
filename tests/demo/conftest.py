"""One small report of the main job shared by the demo tests (open-drawer, 2 trials)."""

from __future__ import annotations

import warnings

import pytest

#: The default suite's run: one task, 2 trials per run, M = 3 CMA-ES restarts (the command
#: itself always uses the thesis M = 20 and 200 ranked displacements; the full-settings run is
#: the slow test).
SMALL = {
    "tasks": "open-drawer",
    "trials": 2,
    "jobs": 2,
    "restarts": 3,
    "rank_displacements": 8,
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
