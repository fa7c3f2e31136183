"""``sctlearn build``: segments + fits (+ transferred states) → a skill file that validates."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.sct import load_skill

REPO = Path(__file__).resolve().parents[2]
DRAWER = REPO / "demos" / "open_drawer"
runner = CliRunner()


@pytest.fixture(scope="module")
def drawer(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("build")
    segs, fits = d / "segs.json", d / "fits.json"
    files = [str(DRAWER / f"open_drawer_0{i}.mcap") for i in range(3)]
    res = runner.invoke(app, ["segment", *files, "--object", "drawer_handle$0", "--out", str(segs)])
    assert res.exit_code == 0, res.stderr
    from sctlearn.fit.kmp_volume import write_fits
    from sctlearn.fit.pipeline import fit_segments, load_segments

    report = fit_segments(
        load_segments(segs), models="Line,Prismatic,Cone,Cylinder,KMP", restarts=1
    )
    write_fits(report, fits)  # fits.json and its fits.seg<K>.kmp.npz beside it
    return {"dir": d, "segs": segs, "fits": fits}


def _build(drawer, *args: str) -> tuple[object, Path]:
    out = drawer["dir"] / "built.yaml"
    res = runner.invoke(
        app,
        ["build", str(drawer["segs"]), "--fits", str(drawer["fits"]), "--out", str(out), *args],
    )
    return res, out


def test_build_writes_a_valid_skill_with_provenance(drawer):
    res, out = _build(drawer, "--name", "my_drawer", "--task", "open_drawer")
    assert res.exit_code == 0, res.stderr
    text = out.read_text()
    data = yaml.safe_load(text)
    n = len(json.loads(drawer["segs"].read_text())["segments"])
    assert data["task"] == "open_drawer" and data["name"] == "my_drawer"
    assert list(data["states"]) == [f"segment_{k}" for k in range(1, n + 1)]
    assert data["entities"] == {"target": {"class": "_drawer_handle"}}
    # provenance: every state has comments on its segment, mapping and constraint
    assert text.count("# segment ") == n and "fit" in text and "p95 demo speed" in text
    # re-expressed in the object frame: every explicit model is relative to the target
    for st in data["states"].values():
        for ac in st.get("active_constraints", []):
            if "explicit_model" in ac:
                assert ac["explicit_model"]["reference"] == "target"
    # the first state is the suggested volume (approach), the last exits
    first = data["states"]["segment_1"]["active_constraints"][-1]["explicit_model"]
    assert first["name"] in ("Cone", "Cylinder")
    last = data["states"][f"segment_{n}"]["transitions"]
    assert any(t["to"] == "exit" for t in last)
    # validates with no errors (sctlearn validate) and loads
    v = runner.invoke(app, ["validate", str(out), "--json"])
    assert v.exit_code == 0, v.stdout + v.stderr
    sk = load_skill(out)
    assert sk.task == "open_drawer"


def test_build_transition_from_the_grasp_is_a_force_threshold_with_margin(drawer):
    res, out = _build(drawer)
    assert res.exit_code == 0, res.stderr
    data = yaml.safe_load(out.read_text())
    segs = json.loads(drawer["segs"].read_text())["segments"]
    k = next(s["index"] for s in segs if s["event"] == "gripper_close")  # 0-based next
    tr = data["states"][f"segment_{k}"]["transitions"][0]
    aux = tr["predicates"][0]["aux_fct"]
    assert aux["wrench"] == "EE" and aux["relative"] == "start_of_state"
    assert aux["range"][0] == -np.inf and 6.5 <= aux["range"][1] < 15.0
    # pressing down: the handle pushes up (+z of the object frame)
    assert aux["mapping"][2] > 0.8


def test_build_select_and_transfer(drawer):
    res, out = _build(drawer, "--select", "2=Line,3=none", "--transfer", "1=open_drawer.approach")
    assert res.exit_code == 0, res.stderr
    data = yaml.safe_load(out.read_text())
    names = list(data["states"])
    assert names[0] == "approach"
    lib = load_skill("open_drawer").to_dict()["states"]["approach"]
    assert data["states"]["approach"]["active_constraints"] == lib["active_constraints"]
    assert data["states"]["approach"]["input_mapping"] == lib["input_mapping"]
    assert data["states"]["segment_2"]["active_constraints"][-1]["explicit_model"]["name"] == "Line"
    assert "active_constraints" not in data["states"]["segment_3"]
    load_skill(out)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--select", "9=Cone"], "there is no segment 9"),
        (["--select", "1=Cube"], "the fit table has no Cube for segment 1"),
        (["--select", "1=Plane"], "the fit table has no Plane for segment 1"),
        (["--select", "1:Cone"], "expected SEGMENT=VALUE"),
        (["--transfer", "9=open_drawer.approach"], "there is no segment 9"),
        (["--transfer", "1=open_drawer.fly"], "has no state 'fly'"),
        (["--transfer", "1=open_drawer"], "expected SKILL.STATE"),
        (["--transfer", "1=nowhere.yaml:approach"], "nowhere.yaml"),
        (["--transfer", "1=no_such_skill.approach"], "no_such_skill"),
    ],
)
def test_build_bad_input(drawer, args, fragment, tmp_path):
    out = tmp_path / "x.yaml"
    res = runner.invoke(
        app,
        ["build", str(drawer["segs"]), "--fits", str(drawer["fits"]), "--out", str(out), *args],
    )
    one_error(res, fragment)
    assert not out.exists()


def test_build_fit_table_of_other_segments(drawer, tmp_path):
    fits = json.loads(drawer["fits"].read_text())
    fits["segments"] = fits["segments"][:2]
    bad = tmp_path / "fits.json"
    bad.write_text(json.dumps(fits))
    res = runner.invoke(
        app, ["build", str(drawer["segs"]), "--fits", str(bad), "--out", str(tmp_path / "x.yaml")]
    )
    one_error(res, "the fit table has 2 segments")


def test_build_json_keys_are_documented_in_cli_md(drawer):
    from test_docs_cli import undocumented

    res, _ = _build(drawer, "--json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert undocumented(doc, "build", skip=frozenset({"skill"})) == []
    assert (
        undocumented(doc["skill"], "build", skip=frozenset({"entities", "parameters", "states"}))
        == []
    )


def _segments(drawer) -> list[dict]:
    return json.loads(drawer["segs"].read_text())["segments"]


def test_build_contact_segments_follow_the_hand_and_free_ones_leave_room(drawer):
    res, out = _build(drawer)
    assert res.exit_code == 0, res.stderr
    data = yaml.safe_load(out.read_text())
    fits = json.loads(drawer["fits"].read_text())["segments"]
    for s, row in zip(_segments(drawer), fits, strict=True):
        st = data["states"][f"segment_{s['index'] + 1}"]
        em = st["active_constraints"][-1]["explicit_model"]
        if s["event"] in ("contact_on", "gripper_close"):
            # the fitted surface, its line through the hand where the state starts
            assert em["name"] == row["suggested"]["surface"]
            if em["name"] in ("Line", "Prismatic"):
                assert em["kwargs"]["point"] == {
                    "origin_frame": "EE.START_OF_STATE",
                    "axis": "position",
                }
        else:
            # the fitted volume, 2 cm wider than fitted (the perception error)
            assert em["name"] == row["suggested"]["volume"]
            fitted = next(v for v in row["volumes"] if v["model"] == em["name"])["params"]
            for r in ("radius", "mouth_radius", "neck_radius"):
                if r in em["kwargs"]:
                    assert em["kwargs"][r] >= fitted[r] + 0.02 - 1e-4


def test_build_touch_of_the_handle_is_a_force_transition(drawer):
    res, out = _build(drawer)
    assert res.exit_code == 0, res.stderr
    data = yaml.safe_load(out.read_text())
    k = next(s["index"] for s in _segments(drawer) if s["event"] == "contact_on")
    aux = data["states"][f"segment_{k}"]["transitions"][0]["predicates"][0]["aux_fct"]
    # pushing onto the handle: it pushes back out of the drawer (+x of the object frame)
    assert aux["wrench"] == "EE" and aux["range"][1] == pytest.approx(6.5)
    assert aux["mapping"][0] > 0.9


def test_build_select_kmp_copies_the_model_beside_the_skill(drawer, tmp_path):
    out = tmp_path / "sub" / "kmp_drawer.yaml"
    out.parent.mkdir()
    res = runner.invoke(
        app,
        [
            "build", str(drawer["segs"]), "--fits", str(drawer["fits"]), "--select", "2=KMP",
            "--name", "kmp_drawer", "--out", str(out),
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.stderr
    data = yaml.safe_load(out.read_text())
    ac = data["states"]["segment_2"]["active_constraints"][-1]["kmp"]
    assert ac["model"] == "kmp_drawer.seg2.kmp.npz" and ac["reference"] == "target"
    copied = out.parent / ac["model"]
    assert copied.read_bytes() == (drawer["dir"] / "fits.seg1.kmp.npz").read_bytes()
    v = runner.invoke(app, ["validate", str(out), "--json"])
    assert v.exit_code == 0, v.stdout + v.stderr
    sk = load_skill(out)
    assert sk.state("segment_2").active_constraints[-1].kind == "kmp"


def test_build_select_kmp_without_its_model_file(drawer, tmp_path):
    fits = tmp_path / "fits.json"
    fits.write_text(drawer["fits"].read_text())  # the *.kmp.npz files stay behind
    out = tmp_path / "x.yaml"
    res = runner.invoke(
        app,
        ["build", str(drawer["segs"]), "--fits", str(fits), "--select", "2=KMP", "--out", str(out)],
    )
    one_error(res, "fits.seg1.kmp.npz")
    assert not out.exists()
