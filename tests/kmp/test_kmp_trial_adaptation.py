"""Adaptation inside simulated trials (``run_trials(adaptation=...)``, ``sctlearn run --adapt``).

The simulated person enters adaptation mode with a long press of the trigger, selects ŝ with
commands along the directrix, pushes it across, leaves the mode (a new model file) and goes
on with the task (§7.3.2, §7.4.2). Set-up: the pick-cup skill of ``test_kmp_sim`` (the KMP
fitted in the mug's frame on the bundled demos, its tightest std threshold) in the world with
the cup moved 15 cm towards the table centre, where its low approach runs into the table
edge; the script lifts the directrix over the table (``test_kmp_sim.lift_script``).
"""

from __future__ import annotations

import hashlib
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
import yaml
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.errors import ArgumentError
from sctlearn.sct import ObjectDatabase, load_skill
from sctlearn.sim import run_trials
from sctlearn.sim.trials import AdaptMove, ScriptedAdaptation, with_adapted_models

MOVED = Path(__file__).parent / "worlds" / "kitchen_cup_centre.yaml"
runner = CliRunner()


@pytest.fixture(scope="module")
def fitted(tmp_path_factory) -> tuple[Path, ScriptedAdaptation]:
    from test_kmp_sim import ADAPTATION, _fit, lift_script, pick_kmp

    from sctlearn.kmp.pipeline import fit_segment, tightest_threshold

    folder = _fit(tmp_path_factory.mktemp("trial_adapt") / "mug", "red_mug$0")
    model, fit = fit_segment(folder / "segments.json", 0)
    c = tightest_threshold(model.kmp, fit.positions)
    api = ADAPTATION | {"trigger": "api"}
    for name, spec in (("pick_kmp.yaml", ADAPTATION), ("api.yaml", api)):
        doc = pick_kmp("target", std_threshold=c, adaptation=spec)
        (folder / name).write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return folder, lift_script(model.kmp, MOVED)


@pytest.fixture()
def folder(fitted, tmp_path) -> Path:
    dst = tmp_path / "skill"
    shutil.copytree(fitted[0], dst)
    return dst


@pytest.fixture()
def script(fitted) -> ScriptedAdaptation:
    return fitted[1]


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_first_trial_adapts_by_the_trigger_and_later_trials_use_its_file(folder, script):
    original = folder / "approach.kmp.npz"
    before = _sha(original)
    rep = run_trials(folder / "pick_kmp.yaml", MOVED, "spacemouse", 2, seed=0, adaptation=script)
    a = rep.trials[0].outcome["adaptation"]
    assert a["entered_by"] == "trigger" and a["written"] and a["state"] == "approach"
    assert Path(a["model"]).name == "approach.adapted-1.kmp.npz"
    assert Path(a["original"]).name == "approach.kmp.npz"
    assert a["updates"] > 10
    # every push reached within the tolerance, at the selected phase
    assert [m["at"] for m in a["moves"]] == [m.at for m in script.moves]
    for m in a["moves"]:
        assert m["error_mm"] <= 5.0 and m["s_hat"] == pytest.approx(m["at"], abs=0.02)
    assert 2.0 < a["time_s"] < 40.0
    assert _sha(original) == before  # the original is never overwritten
    assert "adaptation" not in rep.trials[1].outcome
    assert [t.success for t in rep.trials] == [True, True], [t.outcome for t in rep.trials]
    assert all(t.outcome["hand_contacts"] == {} for t in rep.trials)
    assert sorted(p.name for p in folder.glob("*.kmp.npz")) == [
        "approach.adapted-1.kmp.npz",
        "approach.kmp.npz",
    ]


def test_without_the_adaptation_the_hand_runs_into_the_table(folder):
    rep = run_trials(folder / "pick_kmp.yaml", MOVED, "spacemouse", 3, seed=0)
    fails = [t.outcome["failure"] for t in rep.trials]
    assert fails.count("hand_contact:table$0") >= 2, fails


def test_every_trial_adapts_the_original_afresh_through_the_api(folder, script):
    script = replace(script, every_trial=True)
    rep = run_trials(folder / "api.yaml", MOVED, "spacemouse", 2, seed=0, adaptation=script)
    names = [Path(t.outcome["adaptation"]["model"]).name for t in rep.trials]
    assert names == ["approach.adapted-1.kmp.npz", "approach.adapted-2.kmp.npz"]
    assert all(t.outcome["adaptation"]["entered_by"] == "api" for t in rep.trials)
    assert all(t.success for t in rep.trials)


def test_with_adapted_models_renames_constraints_and_mappings(folder):
    from test_kmp_sim import pick_kmp

    doc = pick_kmp("target")
    doc["states"]["approach"]["input_mapping"][0]["kmp"] = {"model": "approach.kmp.npz"}
    p = folder / "both.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    sk = load_skill(p, ObjectDatabase.load())
    new = str(folder / "approach.adapted-7.kmp.npz")
    out = with_adapted_models(sk, {str((folder / "approach.kmp.npz").resolve()): new})
    st = out.states["approach"]
    assert [c.model_file for c in st.active_constraints if c.kind == "kmp"] == [new]
    assert st.input_mapping[0].kmp.model_file == new
    # the original skill is left as it was
    orig = sk.states["approach"]
    assert [c.model_file for c in orig.active_constraints if c.kind == "kmp"] != [new]


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"at": 1.5, "delta": (0, 0, 0.1)}, "phase 'at' must be in [0, 1]"),
        ({"at": 0.5, "delta": (0, 0)}, "delta must be 3 finite numbers"),
        ({"at": 0.5, "delta": (0, float("nan"), 0)}, "delta must be 3 finite numbers"),
        ({"at": 0.5, "delta": (0, 0, 0), "frame": "user"}, "frame must be world or model"),
    ],
)
def test_bad_moves_are_argument_errors(kwargs, fragment):
    with pytest.raises(ArgumentError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        AdaptMove(**kwargs)


def test_bad_adaptation_runs_are_argument_errors(folder, script):
    with pytest.raises(ArgumentError, match="start state 'approach' of skill 'pick' has no kmp"):
        run_trials("pick", "kitchen", "spacemouse", 1, adaptation=script)
    with pytest.raises(ArgumentError, match="adaptation: needs shared control"):
        run_trials(folder / "pick_kmp.yaml", MOVED, "direct", 1, adaptation=script)
    with pytest.raises(ArgumentError, match="adaptation: no moves given"):
        run_trials(
            folder / "pick_kmp.yaml", MOVED, "spacemouse", 1, adaptation=ScriptedAdaptation(())
        )


def test_cli_run_adapt(folder, script):
    adapt = []
    for m in script.moves:
        adapt += ["--adapt", f"{m.at}:{','.join(repr(x) for x in m.delta)}"]
    res = runner.invoke(
        app, ["run", str(folder / "pick_kmp.yaml"), "--world", str(MOVED), *adapt, "--json"]
    )
    assert res.exit_code == 0, res.stderr
    import json

    doc = json.loads(res.stdout)
    from test_docs_cli import undocumented

    assert undocumented(doc, "run", skip=frozenset({"hand_contacts", "arm_contacts"})) == []
    a = doc["trials"][0]["outcome"]["adaptation"]
    assert a["written"] and Path(a["model"]).name == "approach.adapted-1.kmp.npz"
    assert doc["trials"][0]["success"]
    res = runner.invoke(app, ["run", str(folder / "pick_kmp.yaml"), "--adapt", "0.5:0,0,0"])
    assert res.exit_code == 0, res.stderr
    assert "model unchanged" in res.stdout


@pytest.mark.parametrize(
    ("item", "fragment"),
    [
        ("0.5", "--adapt '0.5': expected S:DX,DY,DZ"),
        ("x:0,0,0", "--adapt 'x:0,0,0': expected S:DX,DY,DZ"),
        ("0.5:0,0", "--adapt '0.5:0,0': expected three displacements"),
        ("1.5:0,0,0", "--adapt '1.5:0,0,0': phase 'at' must be in [0, 1]"),
    ],
)
def test_cli_bad_adapt_is_one_error(item, fragment):
    one_error(runner.invoke(app, ["run", "pick", "--adapt", item]), fragment)


def test_cli_adapt_on_a_skill_without_kmp_is_one_error():
    one_error(
        runner.invoke(app, ["run", "pick", "--adapt", "0.5:0,0,0.1"]),
        "--adapt: start state 'approach' of skill 'pick' has no kmp active constraint",
    )


def test_an_emg_person_cannot_hold_the_trigger_for_the_long_press(folder, script):
    """The EMG decoder's trigger is a pulse: the long press never happens, the phase ends at
    its time limit without entering the mode, nothing is written, the trial goes on."""
    short = replace(script, max_time=4.0)
    t = run_trials(folder / "pick_kmp.yaml", MOVED, "emg", 1, seed=0, adaptation=short).trials[0]
    a = t.outcome["adaptation"]
    assert a["entered_by"] is None and not a["written"] and a["updates"] == 0
    assert a["model"] == a["original"] and a["moves"] == []
    assert a["time_s"] == pytest.approx(4.0, abs=0.05)
    assert sorted(p.name for p in folder.glob("*.kmp.npz")) == ["approach.kmp.npz"]
