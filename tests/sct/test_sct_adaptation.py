"""Adaptation mode of a running skill (thesis §7.3.2, §7.4.2): the user's commands reshape the
``kmp`` constraint of the active state through null-space actions; on exit the adapted model
is a new file and the skill goes on with it. Model: the bundled ``demos/pick_cup`` approach
segment (``segment --object red_mug$0`` + ``kmp fit``, fixture of test_sct_kmp.py)."""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import numpy as np
import pytest
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn import se3
from sctlearn.cli import app
from sctlearn.errors import DataWarning, InputFileError, SkillError
from sctlearn.kmp.io import load_model
from sctlearn.kmp.skill import load_cylinder
from sctlearn.sct import SkillInstance, check_skill, load_skill
from sctlearn.sct.adaptation import AdaptationEnd, AdaptationStart, adapted_model_path
from tests.sct.test_sct_kmp import local, model_dir, skill_dict, world, write_skill  # noqa: F401

runner = CliRunner()
DT = 1.0 / 30.0
K_TRANS = 0.1  # the skill default, m/s


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def adapt_skill(folder: Path, name: str, **adaptation) -> Path:
    d = skill_dict()
    d["states"]["approach"]["adaptation"] = adaptation or True
    return write_skill(folder, d, name)


@pytest.fixture()
def folder(model_dir, tmp_path) -> Path:  # noqa: F811
    """A private folder so written adapted files do not leak between tests; the model is a
    symbolic link to the fitted one (one cached cylinder for all tests)."""
    (tmp_path / "approach.kmp.npz").symlink_to(model_dir / "approach.kmp.npz")
    return tmp_path


def _instance(path: Path, world) -> SkillInstance:  # noqa: F811
    """An instance whose hand starts on the directrix at mid-phase."""
    _, gc = load_cylinder(path.parent / "approach.kmp.npz")
    p = gc.centers[len(gc.s) // 2]
    H0 = world.pose("red_mug$0") @ se3.make_pose(np.eye(3), p)
    return SkillInstance(load_skill(path), world, {"target": "red_mug$0"}, H0)


def _across_up(a, world) -> tuple[np.ndarray, np.ndarray]:  # noqa: F811
    """The upward direction normal to the directrix at ŝ: model frame, and as a command (the
    user frame is the world here)."""
    t = a.tangent(a.s_hat) / np.linalg.norm(a.tangent(a.s_hat))
    up = np.array([0.0, 0.0, 1.0]) - t[2] * t
    up /= np.linalg.norm(up)
    return up, world.pose("red_mug$0")[:3, :3] @ up


def test_api_across_command_displaces_mean_at_selection(folder, world) -> None:  # noqa: F811
    """1 s of a full command across the directrix at ŝ (the upward direction normal to it; the
    approach climbs) moves the mean at ŝ by k_trans·1 s = 10 cm along that command and leaves ŝ
    where it was; the mean far from ŝ (single pattern, P = 1) moves by less than at ŝ."""
    inst = _instance(adapt_skill(folder, "a.yaml"), world)
    inst.start_adaptation()
    assert inst.adapting
    a = inst.adaptation
    s0 = a.s_hat
    kmp0 = load_model(folder / "approach.kmp.npz").kmp
    up, u = _across_up(a, world)
    for _ in range(30):
        inst.step(u, dt=DT)
    assert abs(a.s_hat - s0) < 0.02
    d = a.model.predict_mean([a.s_hat])[0] - kmp0.predict_mean([a.s_hat])[0]
    np.testing.assert_allclose(d, K_TRANS * 1.0 * up, atol=0.005)
    far = 0.0 if s0 > 0.5 else 1.0
    d_far = a.model.predict_mean([far])[0] - kmp0.predict_mean([far])[0]
    assert np.linalg.norm(d_far) < 0.5 * np.linalg.norm(d)
    # the hand followed the adapted directrix point at ŝ (up to the velocity limit lag)
    p_hand = local(world, inst.ee_target)[:3, 3]
    p_sel = a.model.predict_mean([a.s_hat])[0]
    assert np.linalg.norm(p_hand - p_sel) < 0.01


def test_along_command_moves_selection_only(folder, world) -> None:  # noqa: F811
    """A command along the directrix moves ŝ (u⊥ nullified, §7.4.2); the model is unchanged and
    leaving writes no file."""
    inst = _instance(adapt_skill(folder, "a.yaml"), world)
    inst.start_adaptation()
    a = inst.adaptation
    s0 = a.s_hat
    ds_expected = 0.0
    for _ in range(15):  # 0.5 s along the directrix, following its turns
        t_loc = a.tangent(a.s_hat)
        ds_expected += K_TRANS * DT / np.linalg.norm(t_loc)
        u = world.pose("red_mug$0")[:3, :3] @ (t_loc / np.linalg.norm(t_loc))  # user = world
        inst.step(u, dt=DT)
    assert a.s_hat - s0 == pytest.approx(ds_expected, rel=1e-6)
    assert a.n_steps == 0
    before = sorted(p.name for p in folder.iterdir())
    assert inst.stop_adaptation() == str(folder / "approach.kmp.npz")
    assert sorted(p.name for p in folder.iterdir()) == before


def test_exit_writes_new_file_and_skill_goes_on_with_it(folder, world) -> None:  # noqa: F811
    orig = folder / "approach.kmp.npz"
    sha = _sha(orig)
    inst = _instance(adapt_skill(folder, "a.yaml"), world)
    inst.step([0.0, 0.0, 0.0], dt=DT)
    inst.start_adaptation()
    _, u = _across_up(inst.adaptation, world)
    for _ in range(30):
        inst.step(u, dt=DT)
    adapted_kmp = inst.adaptation.model
    s_sel = inst.adaptation.s_hat
    path = Path(inst.stop_adaptation())
    res = inst.step([0.0, 0.0, 0.0], dt=DT)
    assert path == folder / "approach.adapted-1.kmp.npz" == adapted_model_path(orig)
    assert _sha(orig) == sha  # the original is never overwritten
    assert not inst.adapting and inst.adapted_models == {str(orig.resolve()): str(path)}
    m = load_model(path)
    g = np.linspace(0, 1, 51)
    np.testing.assert_allclose(m.kmp.predict_mean(g), adapted_kmp.predict_mean(g), atol=1e-9)
    assert m.meta["adapted_from"] == "approach.kmp.npz"
    assert m.frame == load_model(orig).frame and m.object_class == "red_mug"
    # the running state now constrains to the adapted cylinder: a pose on the adapted
    # directrix (10 cm across the original one there, outside its cylinder) is left as it is
    p_new = m.kmp.predict_mean([s_sel])[0]
    _, gc0 = load_cylinder(orig)
    assert gc0.normalized_radius(p_new[None])[0] > 1.5
    H = world.pose("red_mug$0") @ se3.make_pose(np.eye(3), p_new)
    np.testing.assert_allclose(inst.project(H), H, atol=1e-9)
    assert "approach.adapted-1.kmp.npz" in inst._cs.constraints[0].ac.model_file
    (end,) = [e for e in res.events if isinstance(e, AdaptationEnd)]
    assert end.model == str(path) and end.original == str(orig)
    # a second adaptation counts on: adapted-2, adapted-1 untouched
    sha1 = _sha(path)
    inst.start_adaptation()
    for _ in range(5):
        inst.step([0.0, 0.0, -1.0], dt=DT)
    path2 = Path(inst.stop_adaptation())
    assert path2.name == "approach.adapted-2.kmp.npz" and _sha(path) == sha1
    assert inst.adapted_models[str(orig.resolve())] == str(path2)


def test_events_of_adaptation(folder, world) -> None:  # noqa: F811
    inst = _instance(adapt_skill(folder, "a.yaml"), world)
    inst.start_adaptation()
    r1 = inst.step([0.0, 0.0, 1.0], dt=DT)
    inst.stop_adaptation()
    r2 = inst.step([0.0, 0.0, 0.0], dt=DT)
    (start,) = [e for e in r1.events if isinstance(e, AdaptationStart)]
    assert start.state == "approach" and start["type"] == "adaptation_start"
    assert 0.0 <= start.s_hat <= 1.0 and start.model.endswith("approach.kmp.npz")
    (end,) = [e for e in r2.events if isinstance(e, AdaptationEnd)]
    assert end.written and end.n_updates == 1 and end.model.endswith(".adapted-1.kmp.npz")


def test_nan_command_ignored_with_warning_model_unchanged(folder, world) -> None:  # noqa: F811
    inst = _instance(adapt_skill(folder, "a.yaml"), world)
    inst.start_adaptation()
    inst.step([0.0, 0.0, 1.0], dt=DT)
    a = inst.adaptation
    g = np.linspace(0, 1, 41)
    before = a.model.predict_mean(g)
    H_before = inst.ee_target
    for bad in ([np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [0.0, 0.0, -np.inf]):
        with pytest.warns(DataWarning, match="NaN or inf was ignored"):
            res = inst.step(bad, dt=DT)
        assert np.all(np.isfinite(res.ee_target))
    np.testing.assert_array_equal(a.model.predict_mean(g), before)
    assert a.n_steps == 1
    assert np.linalg.norm(inst.ee_target[:3, 3] - H_before[:3, 3]) < 0.01
    # outside adaptation mode a NaN command is still an error
    inst.stop_adaptation()
    with pytest.raises(Exception, match="finite"):
        inst.step([np.nan, 0.0, 0.0], dt=DT)


def test_long_press_trigger_enters_and_leaves(folder, world) -> None:  # noqa: F811
    """``adaptation: {trigger: long_press, hold: 0.5}``: holding the trigger 0.5 s enters the
    mode (no transition fires), holding it again leaves it (file written); a short press
    fires the trigger transition on its release."""
    inst = _instance(adapt_skill(folder, "lp.yaml", trigger="long_press", hold=0.5), world)
    for _ in range(16):  # 0.53 s held
        res = inst.step([0.0, 0.0, 0.0], trigger=True, dt=DT)
        assert res.state == "approach"
    assert inst.adapting
    inst.step([0.0, 0.0, 0.0], trigger=False, dt=DT)
    for _ in range(10):
        inst.step([0.0, 0.0, 1.0], dt=DT)
    for _ in range(16):
        inst.step([0.0, 0.0, 0.0], trigger=True, dt=DT)
    assert not inst.adapting
    assert (folder / "approach.adapted-1.kmp.npz").is_file()
    res = inst.step([0.0, 0.0, 0.0], trigger=False, dt=DT)
    assert res.state == "approach"  # releasing a long press fires nothing
    inst.step([0.0, 0.0, 0.0], trigger=True, dt=DT)
    res = inst.step([0.0, 0.0, 0.0], trigger=True, dt=DT)
    assert res.state == "approach"  # still held: nothing yet
    res = inst.step([0.0, 0.0, 0.0], trigger=False, dt=DT)
    assert res.state == "exit" and res.done


def test_without_long_press_the_trigger_fires_on_the_rising_edge(folder, world) -> None:  # noqa: F811
    inst = _instance(adapt_skill(folder, "api.yaml", trigger="api"), world)
    res = inst.step([0.0, 0.0, 0.0], trigger=True, dt=DT)
    assert res.done and not inst.adapting


def test_explicit_out_never_overwrites(folder, world) -> None:  # noqa: F811
    taken = folder / "mine.kmp.npz"
    taken.write_bytes(b"keep")
    inst = _instance(adapt_skill(folder, "a.yaml"), world)
    inst.start_adaptation()
    inst.step([0.0, 0.0, 1.0], dt=DT)
    with pytest.raises(InputFileError, match="exists already"):
        inst.stop_adaptation(out=taken)
    assert taken.read_bytes() == b"keep" and not inst.adapting
    assert not list(folder.glob(".adapted.*"))  # no temporaries left


def test_start_adaptation_errors(folder, world) -> None:  # noqa: F811
    d = skill_dict(constraint=False)
    inst = _instance(write_skill(folder, d, "none.yaml"), world)
    with pytest.raises(SkillError, match="no kmp active constraint"):
        inst.start_adaptation()
    inst = _instance(adapt_skill(folder, "a.yaml"), world)
    with pytest.raises(SkillError, match="at index 3"):
        inst.start_adaptation(constraint=3)
    inst.start_correction()
    with pytest.raises(SkillError, match="target correction"):
        inst.start_adaptation()


def test_validation_of_the_adaptation_key(folder) -> None:
    ok, issues = check_skill(adapt_skill(folder, "ok.yaml", trigger="long_press", hold=1.5))
    assert not issues.errors, [str(i) for i in issues.errors]
    a = ok.states["approach"].adaptation
    assert (a.trigger, a.hold, a.pattern, a.decorrelate) == ("long_press", 1.5, "single", True)
    # round trip through to_dict keeps it
    assert ok.to_dict()["states"]["approach"]["adaptation"]["hold"] == 1.5
    cases = {
        "bad_trigger.yaml": ({"trigger": "double"}, "adaptation.trigger"),
        "bad_hold.yaml": ({"hold": -1}, "adaptation.hold"),
        "bad_pattern.yaml": ({"pattern": "zigzag"}, "adaptation.pattern"),
        "bad_key.yaml": ({"hodl": 1}, "adaptation.hodl"),
    }
    for name, (kw, where) in cases.items():
        _, issues = check_skill(adapt_skill(folder, name, **kw))
        assert len(issues.errors) == 1 and where in str(issues.errors[0]), [
            str(i) for i in issues.errors
        ]
    d = skill_dict(constraint=False)
    d["states"]["approach"]["adaptation"] = {"trigger": "api"}
    p = write_skill(folder, d, "nokmp.yaml")
    _, issues = check_skill(p)
    assert len(issues.errors) == 1 and "has none" in str(issues.errors[0])
    res = runner.invoke(app, ["validate", str(p)])
    assert res.exit_code != 0 and "states.approach.adaptation" in res.output + res.stderr
    res = runner.invoke(app, ["show", str(folder / "bad_pattern.yaml")])
    one_error(res, "zigzag")


def test_schema_accepts_adaptation_and_rejects_typos(folder) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from sctlearn.sct import skill_schema

    sch = skill_schema()
    d = skill_dict()
    d["states"]["approach"]["adaptation"] = {"trigger": "long_press", "hold": 1.0}
    jsonschema.validate(d, sch)
    for bad in ({"trigger": "double"}, {"hold": 0}, {"pattern": "zigzag"}, {"hodl": 1}):
        d["states"]["approach"]["adaptation"] = bad
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(d, sch)


def test_adapted_model_path_counts_on() -> None:
    assert adapted_model_path("m/approach.kmp.npz").as_posix() == "m/approach.adapted-1.kmp.npz"
    assert adapted_model_path("approach.adapted-3.kmp.npz", 4).name == "approach.adapted-4.kmp.npz"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert adapted_model_path("x.npz", 2).name == "x.adapted-2.kmp.npz"


def test_show_names_the_adaptation_mode(folder) -> None:
    """``sctlearn show`` (text, mermaid, dot) says which state can be adapted and how."""
    from sctlearn.sct.render import render

    skill = load_skill(adapt_skill(folder, "show.yaml", trigger="long_press", hold=0.5))
    text = render(skill, "text")
    assert "adapt       adaptation of its kmp model (trigger held 0.5 s, pattern single" in text
    for fmt in ("mermaid", "dot"):
        assert "adaptation of its kmp model" in render(skill, fmt)
    res = CliRunner().invoke(app, ["show", str(folder / "show.yaml")])
    assert res.exit_code == 0 and "adaptation of its kmp model" in res.output
