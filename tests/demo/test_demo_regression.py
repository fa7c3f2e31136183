"""Regression of the main job on the bundled demos.

Expectations come from the simulator's ground truth ``demos/<task>/truth.json`` (phases, the
drawer's pull axis, the sensor noise) where it has one, and otherwise from a recorded full run
at the defaults, with tolerances (suggested models and their costs, success rates less a
margin); goals that are genuinely missed are xfails with the reason:

* the default suite checks the small open-drawer report (M = 2, 1 trial);
* the slow tests run ``run_demo("all")`` at the command's defaults (M = 20, 10 trials), or
  check the report of such a run (``SCTLEARN_DEMO_REPORT=sctlearn-demo``): segment counts
  against truth.json, suggested models and costs against recorded values with tolerances,
  success rates of the learned skills.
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
@pytest.mark.parametrize("task", list(FOLDERS))
def test_full_segment_counts_are_the_true_phases(full_report, task):
    row = full_report["rows"][task]
    assert row["segments"] == len(truth(FOLDERS[task])["demos"][0]["phases"])


#: Suggested surface, cost, volume, cost per segment of the full run at the defaults
#: (recorded 2026-12-16 on the demos regenerated with spread start poses, with the nested
#: volume step and the surfaces' one noise scale per segment of sctlearn.fit.ranking — the
#: latter turned open-drawer 0 Line → Plane, open-cabinet 1 Prismatic → Planar and pour 1-3
#: Planar → Plane; costs in eq. 6.3 units, m + 0.2 m/rad). Regression
#: values: the models must stay, the costs within :data:`COST_RTOL` (or :data:`COST_ATOL`).
SUGGESTED_TABLE = """
open-drawer  Plane 0.02447 Cone 0.00325 | Prismatic 0.00419 Cone 0.00025
             Prismatic 0.00291 Cylinder 0.00017 | Prismatic 0.00287 Cylinder 0.00022
             Planar 0.00210 Cylinder 0.00011
open-cabinet Plane 0.01928 Cone 0.00377 | Planar 0.00274 Cone 0.00031
             AxialRotation 0.00294 CurvedFunnel 0.00118 | Planar 0.00204 Cylinder 0.00006
pick-cup     Plane 0.00582 Cone 0.00048 | Prismatic 0.00521 Cone 0.00044
             Prismatic 0.00286 Cone 0.00034 | Prismatic 0.00285 Cone 0.00039
pour         Prismatic 0.00366 Cone 0.00046 | Plane 0.00223 Cylinder 0.00012
             Plane 0.00080 Cone 0.00026 | Plane 0.00226 Cylinder 0.00013
"""


def _suggested() -> dict[str, list[tuple[str, float, str, float]]]:
    """:data:`SUGGESTED_TABLE` per task: (surface, cost, volume, cost) per segment."""
    out: dict[str, list[tuple[str, float, str, float]]] = {}
    task = ""
    for line in SUGGESTED_TABLE.strip().splitlines():
        if not line.startswith(" "):
            task, line = line.split(maxsplit=1)
        for cell in line.split("|"):
            sm, sc, vm, vc = cell.split()
            out.setdefault(task, []).append((sm, float(sc), vm, float(vc)))
    return out


SUGGESTED = _suggested()
COST_RTOL, COST_ATOL = 0.3, 0.0005


@pytest.mark.slow
@pytest.mark.parametrize("task", list(FOLDERS))
def test_full_suggested_models_and_costs(full_report, task):
    fits = json.loads((full_report["out"] / task / "fits.json").read_text())
    got = []
    for seg in fits["segments"]:
        sug = seg["suggested"]
        row = {r["model"]: r["cost"] for r in seg["surfaces"] + seg["volumes"]}
        got.append((sug["surface"], row[sug["surface"]], sug["volume"], row[sug["volume"]]))
    want = SUGGESTED[task]
    assert [(g[0], g[2]) for g in got] == [(w[0], w[2]) for w in want]
    for g, w in zip(got, want, strict=True):
        assert g[1] == pytest.approx(w[1], rel=COST_RTOL, abs=COST_ATOL)
        assert g[3] == pytest.approx(w[3], rel=COST_RTOL, abs=COST_ATOL)


@pytest.mark.slow
def test_full_open_drawer_pull_model(full_report):
    _check_pull(full_report["out"] / "open-drawer")


@pytest.mark.slow
@pytest.mark.parametrize("task", list(FOLDERS))
def test_full_library_skills_succeed(full_report, task):
    """The hand-written skills with the simulated spacemouse person: docs/sim.md documents
    70-100 % per task over 10 seeded trials (the persons vary by seed); with 10 trials here
    at least half must succeed (recorded run: 10, 10, 8, 9 of 10; EMG 8, 10, 9, 9 of 10,
    recorded, not asserted)."""
    tr = full_report["rows"][task]["trials"]
    assert tr["library/spacemouse"]["success_rate"] >= 0.5
    assert tr["library/spacemouse"]["n"] == tr["library/emg"]["n"] == 10


_POUR = (
    "the learned pour (carried bottle, tip arc) spills where the library skill does not: 7/10 "
    "spacemouse and 4/10 EMG trials in the recorded run, the library skill 9/10 and 9/10 "
    "(docs/transfer.md: the person steers the hand while the spout is what must move)"
)

#: Least spacemouse success of the learned skill over its 10 trials: the recorded run's rate
#: (open-drawer 10/10, open-cabinet 9/10, pick-cup 7/10 with the KMP approach; 20-trial runs
#: in docs/transfer.md and docs/kmp.md) less up to one trial of margin.
LEARNED_SPACEMOUSE = {"open-drawer": 0.9, "open-cabinet": 0.9, "pick-cup": 0.7}


@pytest.mark.slow
@pytest.mark.parametrize(
    "task",
    [
        *LEARNED_SPACEMOUSE,
        pytest.param("pour", marks=pytest.mark.xfail(strict=False, reason=_POUR)),
    ],
)
def test_full_learned_skill_succeeds_with_the_spacemouse(full_report, task):
    tr = full_report["rows"][task]["trials"]
    assert tr["learned/spacemouse"]["n"] == 10
    assert tr["learned/spacemouse"]["success_rate"] >= LEARNED_SPACEMOUSE.get(task, 0.9)


@pytest.mark.slow
@pytest.mark.parametrize(
    "task",
    [
        "open-drawer",
        "open-cabinet",
        "pick-cup",
        pytest.param("pour", marks=pytest.mark.xfail(strict=False, reason=_POUR)),
    ],
)
def test_full_learned_skill_with_emg_is_no_worse_than_the_library(full_report, task):
    """The learned skill with the trained EMG person does as well as the hand-written one,
    within two trials (recorded run: learned 9, 10, 10 of 10; library 8, 10, 9 of 10)."""
    tr = full_report["rows"][task]["trials"]
    assert tr["learned/emg"]["success_rate"] >= tr["library/emg"]["success_rate"] - 0.2


@pytest.mark.slow
def test_full_pick_cup_approach_is_the_kmp_cylinder(full_report):
    row = full_report["rows"]["pick-cup"]
    assert row["kmp"]["learned_state"] == "segment_1"
    assert min(row["kmp"]["meta"]["inside_fraction"]) >= 0.9
    text = (full_report["out"] / row["files"]["learned_yaml"]).read_text()
    assert "kmp: {model: pick_learned.seg1.kmp.npz" in text
    for key in ("kmp", "kmp_mesh", "kmp_plot"):
        assert (full_report["out"] / row["files"][key]).is_file()


@pytest.mark.slow
def test_full_report_has_every_task(full_report):
    out, doc = full_report["out"], full_report["doc"]
    assert [t["task"] for t in doc["tasks"]] == list(FOLDERS)
    for t in doc["tasks"]:
        for rel in t["files"].values():
            assert (out / rel).is_file(), rel
        assert t["learned"]["available"]
        assert t["validation"]["learned"]["errors"] == []
