"""§7.4 in simulation: a pick-cup skill whose approach state is a KMP constraint learned from
the bundled ``demos/pick_cup`` recordings in the mug's frame (object-centric), run with
simulated spacemouse and EMG users (``sctlearn.sim.run_trials``, 20 seeded trials each); then
the cup moved 15 cm towards the table centre (``worlds/kitchen_cup_centre.yaml``), without and
with one adaptation of the approach state inside the trials (§7.4.2: the simulated person
enters adaptation mode by a long press, lifts the directrix, leaves; the trials go on with
the adapted model file).

The recordings approach low, as in the thesis (Fig. 7.8/7.9): below the table top outside the
table edge, climbing to the grasp height just inside it. Moved with the cup 15 cm into the
table, that approach runs into the table edge: the hand–table contact fails the trial
(``outcome.failure = hand_contact:table$0``).

The skill: ``approach`` (translational mapping, grasp orientation fixed, the KMP cylinder in
the mug's frame at the tightest std threshold the demonstrations allow,
:func:`~sctlearn.kmp.pipeline.tightest_threshold`) → ``reach_in`` once the hand is within 4 cm
of the pre-grasp frame (the hand stays ≥ 3.5 cm above the cup's base, orientation fixed) → the
library ``pick`` states (trigger closes the hand, lifting 10 cm ends the skill). Figures are in
docs/kmp.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.sct import ObjectDatabase, WorldModel, library_dir
from sctlearn.sim import run_trials
from sctlearn.sim.trials import AdaptMove, ScriptedAdaptation

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
PICK = sorted(str(p) for p in (REPO / "demos" / "pick_cup").glob("*.mcap"))
MOVED = Path(__file__).parent / "worlds" / "kitchen_cup_centre.yaml"
N_TRIALS = 20
#: EMG successes out of 20 required (the goal, ≥ 80 %; measured 20/20 with the simulated EMG
#: person of sim/users.py as of this test's last figures, docs/kmp.md)
EMG_MIN = 16
runner = CliRunner()


def _fit(folder: Path, obj: str | None) -> Path:
    """``segment`` (in ``obj``'s frame, else the world's) + ``kmp fit`` of segment 0 into
    ``folder/approach.kmp.npz``; skips without the bundled demos."""
    if not PICK:
        pytest.skip("demos/pick_cup is not present")
    folder.mkdir()
    seg = folder / "segments.json"
    args = ["segment", *PICK, "--out", str(seg)] + (["--object", obj] if obj else [])
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.stderr
    res = runner.invoke(
        app, ["kmp", "fit", str(seg), "--segment", "0", "--out", str(folder / "approach.kmp.npz")]
    )
    assert res.exit_code == 0, res.stderr
    return folder


def pick_kmp(
    reference: str | None,
    model: str = "approach.kmp.npz",
    std_threshold: float | None = None,
    adaptation: dict | None = None,
) -> dict:
    """The library ``pick`` skill with a KMP approach and a ``reach_in`` state."""
    d = yaml.safe_load((library_dir() / "skills" / "pick.yaml").read_text(encoding="utf-8"))
    kmp = {"model": model, "frame": "EE"} | ({"reference": reference} if reference else {})
    if std_threshold is not None:
        kmp["std_threshold"] = float(std_threshold)
    near_pre = {
        "aux_fct": {
            "frame": "EE",
            "reference": "target.pre_grasp_frame",
            "function": "EuclideanDistance",
            "mapping": [1, 1, 1, 0, 0, 0],
            "range": [0.04, math.inf],
        }
    }
    approach = d["states"]["approach"]
    approach["active_constraints"].append({"kmp": kmp})
    if adaptation is not None:
        approach["adaptation"] = adaptation
    approach["transitions"] = [
        {"to": "reach_in", "predicates": [near_pre]},
        {"to": "close_gripper", "predicates": [{"trigger": True}]},
    ]
    reach_in = {
        "parameters": {"EE_config": {"entity": "target", "config_name": "pre_grasp"}},
        "input_mapping": [{"mapping": ["tx", "ty", "tz", 0, 0, 0]}],
        "active_constraints": [
            {"mapping": ["x", "x", "x", 0, 0, 0], "reference": "target.grasp_frame"},
            {"mapping": ["x", "x", [0.035, 0.1], "x", "x", "x"], "reference": "target"},
        ],
        "transitions": [{"to": "close_gripper", "predicates": [{"trigger": True}]}],
    }
    rest = {k: v for k, v in d["states"].items() if k != "approach"}
    d["states"] = {"approach": approach, "reach_in": reach_in, **rest}
    d["name"] = "pick_kmp"
    d["task"] = "pick"
    d["entities"] = {"target": {"class": "red_mug"}}
    return d


def _write(folder: Path, d: dict, name: str) -> Path:
    p = folder / name
    p.write_text(yaml.safe_dump(d, sort_keys=False), encoding="utf-8")
    return p


#: The adaptation mode of the approach state: a long press of the trigger (1 s) enters and
#: leaves it; each push is spread by the ``wide`` pattern (Fig. 7.5 C) — at the thesis
#: settings a single null-space action deforms the mean over about one reference spacing
#: only (docs/kmp.md), and the stretch to lift spans a third of the path.
ADAPTATION = {"trigger": "long_press", "hold": 1.0, "pattern": "wide"}
#: Grasp height above the table top (the mug's grasp frame, 5 cm above its base), m.
GRASP_HEIGHT = 0.05


@pytest.fixture(scope="module")
def skill(tmp_path_factory) -> dict:
    """The object-centric model, its tightest std threshold and the skill file."""
    from sctlearn.kmp.pipeline import fit_segment, tightest_threshold

    folder = _fit(tmp_path_factory.mktemp("kmp_sim") / "mug", "red_mug$0")
    model, fitted = fit_segment(folder / "segments.json", 0)
    c = tightest_threshold(model.kmp, fitted.positions)
    doc = pick_kmp("target", std_threshold=c, adaptation=ADAPTATION)
    return {"path": _write(folder, doc, "pick_kmp.yaml"), "c": c, "kmp": model.kmp}


def _trials(skill: Path, world: str | Path, user: str, adaptation=None):
    rep = run_trials(skill, world, user=user, trials=N_TRIALS, seed=0, adaptation=adaptation)
    ok = sum(t.success for t in rep.trials)
    contact = [max(t.outcome["hand_contacts"].values(), default=0.0) for t in rep.trials]
    fails = [t.outcome.get("failure") for t in rep.trials if not t.success]
    return ok, contact, fails, rep


def lift_script(kmp, world: Path) -> ScriptedAdaptation:
    """The scripted adaptation of §7.4.2, as a person looking at the moved cup would do it:
    from the phase where the approach first runs over the table on, every 0.15 of phase
    while the directrix lies more than 1 cm below the grasp height, select that phase and lift
    the directrix to the grasp height (world z)."""
    odb = ObjectDatabase.load()
    wm = WorldModel.from_yaml(world, odb)
    mug = wm.pose("red_mug$0")
    top = float(mug[2, 3])  # the mug stands on the table top
    moves = []
    for s_at in np.arange(0.15, 0.95, 0.15):
        z = (mug[:3, :3] @ kmp.predict_mean([s_at])[0] + mug[:3, 3])[2]
        lift = top + GRASP_HEIGHT - z
        if lift > 0.01:
            moves.append(AdaptMove(round(float(s_at), 2), (0.0, 0.0, float(lift))))
    return ScriptedAdaptation(tuple(moves))


def test_tightest_threshold_keeps_the_demonstrations(skill):
    """The approach cylinder is as tight as the demonstrations allow (every one ≥ 95 %
    inside; half a std less loses one of them)."""
    assert 5.0 < skill["c"] < 15.0


def test_pick_with_kmp_approach(skill):
    """Object-centric model: ≥ 95 % of 20 spacemouse trials, no hand–table contact."""
    ok, contact, fails, _ = _trials(skill["path"], "kitchen", "spacemouse")
    assert ok >= 19, fails
    assert max(contact) <= 1.0


def test_pick_with_kmp_approach_emg(skill):
    """EMG: ≥ 80 % of 20 trials (``EMG_MIN``)."""
    ok, _, fails, _ = _trials(skill["path"], "kitchen", "emg")
    assert ok >= EMG_MIN, fails


def test_moved_cup_runs_into_the_table_without_adaptation(skill):
    """The approach moved with the cup 15 cm into the table: most trials end with the hand
    pressed on the table edge (> 15 N)."""
    ok, _, fails, _ = _trials(skill["path"], MOVED, "spacemouse")
    assert ok <= N_TRIALS // 2 - 1, fails
    assert fails.count("hand_contact:table$0") >= N_TRIALS // 2 + 1, fails


def test_moved_cup_after_one_adaptation_in_the_trials(skill):
    """One scripted adaptation inside the first trial (long press, lift, long press); every
    trial then runs the adapted file: ≥ 90 % succeed and no trial touches the table."""
    script = lift_script(skill["kmp"], MOVED)
    assert 2 <= len(script.moves) <= 4
    ok, contact, fails, rep = _trials(skill["path"], MOVED, "spacemouse", adaptation=script)
    a = rep.trials[0].outcome["adaptation"]
    assert a["entered_by"] == "trigger" and a["written"]
    assert Path(a["model"]).name == "approach.adapted-1.kmp.npz"
    assert all(m["error_mm"] <= 5.0 for m in a["moves"])
    assert ok >= 18, fails
    assert max(contact) == 0.0, contact
