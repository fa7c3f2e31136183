"""Regression of the main job on the bundled demos, against ``demos/<task>/truth.json``.

Expectations come from the simulator's ground truth (phases, the drawer's pull axis, the
sensor noise) and from the task success tests, not from the current outputs, so the
segmentation and fitting packages can keep improving under them:

* the default suite checks the small open-drawer report (M = 3, 2 trials);
* the slow test runs ``run_demo("all")`` at the command's defaults (M = 20, 10 trials).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

DEMOS = Path(__file__).resolve().parents[2] / "demos"


def truth(folder: str) -> dict:
    return json.loads((DEMOS / folder / "truth.json").read_text(encoding="utf-8"))


#: Fitted pull direction vs. the true drawer axis (degrees), as tests/test_pipeline_bundled.py.
MAX_ANGLE_DEG = 3.0
#: Cost bound of the pull model: the demos carry 1 mm / 0.5° sensor noise per axis
#: (docs/sim.md), a mean Dist (eq. 6.1, α = 0.2) of ≈ 2-3 mm about a perfect fit; 1 cm leaves
#: room for the demonstrator's own ±jitter while any wrong model (an arc, a plane across the
#: drawer travel) costs several cm.
MAX_PULL_COST = 0.01


def _pull_segment(task_dir, task_truth):
    """The segment whose demo-0 time range overlaps the true pull_open phase the most."""
    segs = json.loads((task_dir / "segments.json").read_text())["segments"]
    phase = next(p for p in task_truth["demos"][0]["phases"] if p["name"] == "pull_open")

    def overlap(seg):
        t0, t1 = seg["times"][0]
        return max(0.0, min(t1, phase["t_end"]) - max(t0, phase["t_start"]))

    return max(range(len(segs)), key=lambda k: overlap(segs[k]))


def _check_pull(task_dir):
    tr = truth("open_drawer")
    k = _pull_segment(task_dir, tr)
    seg = json.loads((task_dir / "fits.json").read_text())["segments"][k]
    sug = seg["suggested"]["surface"]
    assert sug in ("Prismatic", "Line"), (k, sug)
    fit = next(m for m in seg["surfaces"] if m["model"] == sug)
    d = np.asarray(fit["params"]["direction"], float)
    axis = np.asarray(tr["demos"][0]["pull_open"]["axis_obj"], float)
    cosang = abs(d @ axis) / (np.linalg.norm(d) * np.linalg.norm(axis))
    assert np.rad2deg(np.arccos(min(1.0, cosang))) < MAX_ANGLE_DEG
    assert fit["cost"] < MAX_PULL_COST


def test_small_open_drawer_segments_as_the_true_phases(small_report):
    (t,) = small_report["summary"].tasks
    phases = truth("open_drawer")["demos"][0]["phases"]
    assert t.n_demos == len(truth("open_drawer")["demos"])
    assert t.segments == len(phases) == len(t.models)


def test_small_open_drawer_pull_is_prismatic_along_the_drawer(small_report):
    _check_pull(small_report["out"] / "open-drawer")


def test_small_open_drawer_direct_baseline_and_ratio(small_report):
    (t,) = small_report["summary"].tasks
    direct = t.trials["direct/direct"]
    assert direct["control"] == "direct"
    assert direct["n"] == small_report["summary"].settings["trials"]
    lib = t.trials["library/spacemouse"]["median_time_s"]
    if lib is not None and direct["median_time_s"]:
        assert t.shared_direct_ratio["library"] == pytest.approx(
            lib / direct["median_time_s"], abs=1e-4
        )  # rounded to 4 decimals


# --------------------------------------------------------------------------- full run (slow)

FOLDERS = {"open-drawer": "open_drawer", "open-cabinet": "open_cabinet", "pick-cup": "pick_cup"}
FOLDERS["pour"] = "pour"
_SEGMENTER = (
    "the segmentation does not recover this task's truth.json phases yet (extra contact or "
    "curvature boundaries, or missed ones); see docs/segment.md"
)


#: The command's defaults a full report must have been made with (no reduced settings).
DEFAULTS = {"trials": 10, "restarts": 20, "rank_displacements": 200, "max_trial_s": 120.0}


@pytest.fixture(scope="module")
def full_report(tmp_path_factory):
    """``run_demo("all")`` at the command's defaults — or, to check a run that was already
    made (it takes minutes of CPU), the report folder ``sctlearn demo all`` wrote, named by
    the environment variable ``SCTLEARN_DEMO_REPORT``; its settings must be the defaults."""
    import os

    given = os.environ.get("SCTLEARN_DEMO_REPORT")
    if given:
        out = Path(given)
    else:
        from sctlearn.demo import run_demo

        out = tmp_path_factory.mktemp("demo_full") / "sctlearn-demo"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run_demo("all", out=out)
    doc = json.loads((out / "summary.json").read_text())
    assert {k: doc["settings"][k] for k in DEFAULTS} == DEFAULTS
    return {"out": out, "doc": doc, "rows": {t["task"]: t for t in doc["tasks"]}}


@pytest.mark.slow
@pytest.mark.parametrize(
    "task",
    [
        "open-drawer",
        pytest.param("open-cabinet", marks=pytest.mark.xfail(strict=False, reason=_SEGMENTER)),
        pytest.param("pick-cup", marks=pytest.mark.xfail(strict=False, reason=_SEGMENTER)),
        pytest.param("pour", marks=pytest.mark.xfail(strict=False, reason=_SEGMENTER)),
    ],
)
def test_full_segment_counts_are_the_true_phases(full_report, task):
    row = full_report["rows"][task]
    assert row["segments"] == len(truth(FOLDERS[task])["demos"][0]["phases"])


@pytest.mark.slow
def test_full_open_drawer_pull_model(full_report):
    _check_pull(full_report["out"] / "open-drawer")


@pytest.mark.slow
@pytest.mark.parametrize("task", list(FOLDERS))
def test_full_library_skills_succeed(full_report, task):
    """The hand-written skills with the simulated spacemouse person: docs/sim.md documents
    70-100 % per task over 10 seeded trials (the persons vary by seed); with 10 trials here
    at least half must succeed. The EMG person's 10-50 % is recorded, not asserted."""
    tr = full_report["rows"][task]["trials"]
    assert tr["library/spacemouse"]["success_rate"] >= 0.5
    assert tr["library/spacemouse"]["n"] == tr["library/emg"]["n"] == 10


@pytest.mark.slow
@pytest.mark.parametrize(
    "task",
    [
        pytest.param(
            "open-drawer",
            marks=pytest.mark.xfail(
                strict=False,
                reason="the skill built from the suggested models (no transferred states) does "
                "not yet open the drawer in the simulated trials",
            ),
        )
    ],
)
def test_full_learned_skill_succeeds(full_report, task):
    tr = full_report["rows"][task]["trials"]
    assert tr["learned/spacemouse"]["success_rate"] >= 0.9
    assert tr["learned/emg"]["success_rate"] >= 0.8


@pytest.mark.slow
def test_full_report_has_every_task(full_report):
    out, doc = full_report["out"], full_report["doc"]
    assert [t["task"] for t in doc["tasks"]] == list(FOLDERS)
    for t in doc["tasks"]:
        for rel in t["files"].values():
            assert (out / rel).is_file(), rel
        assert t["learned"]["available"]
        assert t["validation"]["learned"]["errors"] == []
