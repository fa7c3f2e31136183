"""``kmp`` active constraints and input mappings in skill files: a generalized cylinder grown
from a KMP fitted on the bundled ``demos/pick_cup`` approach segment, expressed in the target
entity's object frame; parsing, schema, validation, rendering, runtime projection, batched ==
looped, and bad inputs as one-line errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_checks import one_error
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from sctlearn import se3
from sctlearn.cli import app
from sctlearn.errors import SkillError
from sctlearn.kmp.skill import load_cylinder
from sctlearn.sct import ObjectDatabase, SkillInstance, WorldModel, check_skill, load_skill
from sctlearn.sct.render import render
from tests.sct.conftest import KITCHEN

REPO = Path(__file__).resolve().parents[2]
PICK = sorted(str(p) for p in (REPO / "demos" / "pick_cup").glob("*.mcap"))
runner = CliRunner()
TOL = 1e-12
AC_PATH = "states.approach.active_constraints[0].kmp"


def skill_dict(im_kmp: dict | None = None, constraint: bool = True, **kmp) -> dict:
    entry = {"model": "approach.kmp.npz", "frame": "EE", "reference": "target", **kmp}
    im = {"mapping": ["tx", "ty", "tz", 0, 0, 0]}
    if im_kmp is not None:
        im["kmp"] = {"model": "approach.kmp.npz", "reference": "target", **im_kmp}
    return {
        "schema_version": 1,
        "name": "kmp_approach",
        "entities": {"target": {"class": "red_mug"}},
        "start": "approach",
        "states": {
            "approach": {
                "input_mapping": [im],
                "active_constraints": [{"kmp": entry}] if constraint else [],
                "transitions": [{"to": "exit", "predicates": [{"trigger": True}]}],
            }
        },
    }


def write_skill(folder: Path, d: dict, name: str = "kmp_approach.yaml") -> Path:
    p = folder / name
    p.write_text(yaml.safe_dump(d, sort_keys=False), encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory) -> Path:
    """``segment`` + ``kmp fit`` on the pick_cup demos (positions in the mug's object frame)."""
    if not PICK:
        pytest.skip("demos/pick_cup is not present")
    d = tmp_path_factory.mktemp("kmp_skill")
    seg = d / "segments.json"
    res = runner.invoke(app, ["segment", *PICK, "--object", "red_mug$0", "--out", str(seg)])
    assert res.exit_code == 0, res.stderr
    out = d / "approach.kmp.npz"
    args = ["kmp", "fit", str(seg), "--segment", "0", "--out", str(out)]
    res = runner.invoke(app, [*args, "--object-class", "red_mug"])
    assert res.exit_code == 0, res.stderr
    return d


@pytest.fixture(scope="module")
def skill_path(model_dir) -> Path:
    return write_skill(model_dir, skill_dict())


@pytest.fixture(scope="module")
def world() -> WorldModel:
    return WorldModel.from_dict(KITCHEN, ObjectDatabase.load())


def _factory(sk, world):
    def make() -> SkillInstance:
        H0 = se3.make_pose(np.eye(3), np.array([0.35, 0.1, 0.8]))
        return SkillInstance(sk, world, {"target": "red_mug$0"}, H0)

    return make


@pytest.fixture(scope="module")
def inst_factory(skill_path, world):
    return _factory(load_skill(skill_path), world)


@pytest.fixture(scope="module", params=["constraint", "mapping", "both"])
def any_factory(request, model_dir, world):
    """Instances of a kmp constraint, a kmp input mapping (λ_IM, eq. 7.9), or both."""
    d = skill_dict(
        im_kmp=None if request.param == "constraint" else {"lambda_min": 0.3},
        constraint=request.param != "mapping",
    )
    return _factory(load_skill(write_skill(model_dir, d, f"{request.param}.yaml")), world)


def local(world: WorldModel, H: np.ndarray) -> np.ndarray:
    """Poses in the red mug's object frame (the model's frame)."""
    return se3.inv(world.pose("red_mug$0")) @ H


# --------------------------------------------------------------------------- files


def test_validates_and_renders(skill_path) -> None:
    sk, issues = check_skill(skill_path)
    assert not issues.errors and not issues.warnings, [str(i) for i in issues.errors]
    c = sk.states["approach"].active_constraints[0]
    assert c.kind == "kmp" and c.reference.origin == "target"
    assert Path(c.model_file) == skill_path.parent / "approach.kmp.npz"
    res = runner.invoke(app, ["validate", str(skill_path)])
    assert res.exit_code == 0, res.output
    for fmt in ("text", "mermaid"):
        assert "kmp cylinder(approach.kmp.npz) in target" in render(sk, fmt)
    res = runner.invoke(app, ["show", str(skill_path)])
    assert res.exit_code == 0 and "kmp cylinder(approach.kmp.npz)" in res.stdout


def test_model_path_is_relative_to_the_skill_file(model_dir, tmp_path, monkeypatch) -> None:
    sub = tmp_path / "skills" / "models"
    sub.mkdir(parents=True)
    shutil.copy(model_dir / "approach.kmp.npz", sub / "approach.kmp.npz")
    p = write_skill(tmp_path / "skills", skill_dict(model="models/approach.kmp.npz"))
    monkeypatch.chdir(tmp_path)  # the current directory has no models/ folder
    sk, issues = check_skill(p)
    assert not issues.errors, [str(i) for i in issues.errors]
    # a skill importing this one from elsewhere keeps the path relative to the imported file
    top = {
        "schema_version": 1,
        "name": "outer",
        "entities": {"target": {"class": "red_mug"}},
        "states": {
            "go": {
                "import_skill": "skills/kmp_approach.yaml",
                "transitions": [{"to": "exit", "predicates": [{"timeout": 1.0}]}],
            }
        },
    }
    q = write_skill(tmp_path, top, "outer.yaml")
    sk, issues = check_skill(q)
    assert not issues.errors, [str(i) for i in issues.errors]


def test_schema_accepts_kmp_and_rejects_typos() -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from sctlearn.sct import skill_schema

    sch = skill_schema()
    jsonschema.validate(skill_dict(std_threshold=20.0), sch)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(skill_dict(std_treshold=20.0), sch)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(skill_dict(std_threshold=-1.0), sch)


def test_std_threshold_override(model_dir, world) -> None:
    m, gc = load_cylinder(model_dir / "approach.kmp.npz")
    _, gc10 = load_cylinder(model_dir / "approach.kmp.npz", 10.0)
    assert gc.std_threshold == m.std_threshold == 25.0
    np.testing.assert_allclose(gc10.semi_axes, gc.semi_axes * 10.0 / 25.0, rtol=1e-12)
    sk, issues = check_skill(write_skill(model_dir, skill_dict(std_threshold=10.0), "c10.yaml"))
    assert not issues.errors
    assert "c=10" in sk.states["approach"].active_constraints[0].label()


# --------------------------------------------------------------------------- runtime


def test_outside_pose_is_projected_inside(inst_factory, world, model_dir) -> None:
    """A pose 3 ellipse radii away from the directrix (mid-phase, in the mug frame) lands on
    the elliptic cylinder: normalised radius 1, in-plane distance to μ_i ≤ the largest
    semi-axis; the orientation is untouched and a second projection changes nothing."""
    inst = inst_factory()
    _, gc = load_cylinder(model_dir / "approach.kmp.npz")
    i = len(gc.s) // 2
    mug = world.pose("red_mug$0")
    p_loc = gc.centers[i] + 3.0 * gc.semi_axes[i, 0] * gc.axes[i, 0]
    R = se3.so3_exp(np.array([0.3, -0.2, 0.5]))
    H = mug @ se3.make_pose(R, p_loc)
    assert gc.normalized_radius(local(world, H)[None])[0] > 2.9
    P = inst.project(H)
    q = local(world, P)[:3, 3]
    j = int(np.argmin(np.linalg.norm(gc.centers - q, axis=1)))
    d = q - gc.centers[j]
    in_plane = d - (d @ gc.tangents[j]) * gc.tangents[j]
    assert np.linalg.norm(in_plane) <= gc.semi_axes[j].max() + 1e-9
    assert gc.normalized_radius(q[None])[0] <= 1.0 + 1e-9
    assert abs(gc.normalized_radius(q[None])[0] - 1.0) < 1e-6  # onto the surface, not deeper
    np.testing.assert_allclose(P[:3, :3], H[:3, :3], atol=1e-12)
    np.testing.assert_allclose(inst.project(P), P, atol=1e-12)
    assert inst.constraint_distances(P)[0] < 1e-9
    assert inst.constraint_distances(H)[0] > 1.9 * gc.semi_axes[i, 0]  # ≈ 2 radii (curved)
    # a pose inside the cylinder is left where it is
    H_in = mug @ se3.make_pose(R, gc.centers[i] + 0.5 * gc.semi_axes[i, 1] * gc.axes[i, 1])
    np.testing.assert_allclose(inst.project(H_in), H_in, atol=1e-12)


def test_step_keeps_the_hand_in_the_cylinder(inst_factory, world, model_dir) -> None:
    """30 Hz steps with a command pushing sideways: every E_SCT stays inside the cylinder."""
    inst = inst_factory()
    _, gc = load_cylinder(model_dir / "approach.kmp.npz")
    for _ in range(60):
        inst.step(np.array([0.0, 1.0, 0.3]), 1 / 30)
        assert gc.normalized_radius(local(world, inst.H)[None])[0] <= 1.0 + 1e-9


unit = st.floats(-1.0, 1.0, allow_nan=False)
commands = st.lists(st.tuples(unit, unit, unit), min_size=1, max_size=12).map(np.array)


def _poses(seed: int, H0: np.ndarray, K: int, spread: float) -> np.ndarray:
    r = np.random.default_rng(seed)
    D = se3.make_pose(se3.so3_exp(r.normal(0, 0.4, (K, 3))), r.normal(0, spread, (K, 3)))
    return H0 @ D


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(u=commands, seed=st.integers(0, 2**31 - 1), one_start=st.booleans())
def test_preview_batch_equals_looped_on_kmp_state(any_factory, u, seed, one_start) -> None:
    inst = any_factory()
    K = len(u)
    H = _poses(seed, inst.H, 1 if one_start else K, 0.1)
    got = inst.preview_batch(u, H[0] if one_start else H)
    for k in range(K):
        want = inst.preview(u[k], H[0] if one_start else H[k])
        np.testing.assert_allclose(got[k], want, atol=TOL, rtol=0)


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 12))
def test_project_batch_equals_looped_on_kmp_state(any_factory, seed, n) -> None:
    inst = any_factory()
    H = _poses(seed, inst.H, n, 0.2)
    got = inst.project_batch(H)
    for k in range(n):
        np.testing.assert_allclose(got[k], inst.project(H[k]), atol=TOL, rtol=0)


def test_kmp_input_mapping_scales_by_lambda_im(model_dir, world) -> None:
    """Eq. 7.9 with λ_min = 0.2 at a feature position of normalised elliptic radius m = 0.5:
    a command away from the directrix moves 0.2 + 0.8·(1 − 0.5) = 0.6 as far as without the
    scaling, one towards it or along the directrix is unchanged; with a kmp constraint on top
    the hand cannot be pushed out."""
    d = skill_dict(im_kmp={"lambda_min": 0.2}, constraint=False)
    sk = load_skill(write_skill(model_dir, d, "im_only.yaml"))
    c = sk.states["approach"].mappings[0]
    assert "kmp-scaled by approach.kmp.npz in target (λ_min 0.2)" in c.label()
    plain = load_skill(write_skill(model_dir, skill_dict(constraint=False), "plain.yaml"))
    _, gc = load_cylinder(model_dir / "approach.kmp.npz")
    i = len(gc.s) // 2
    mug = world.pose("red_mug$0")
    p_loc = gc.centers[i] + 0.5 * gc.semi_axes[i, 0] * gc.axes[i, 0]
    H = mug @ se3.make_pose(np.eye(3), p_loc)
    assert abs(gc.normalized_radius(p_loc[None])[0] - 0.5) < 1e-9
    scaled = SkillInstance(sk, world, {"target": "red_mug$0"}, H)
    free = SkillInstance(plain, world, {"target": "red_mug$0"}, H)
    R_u = world.user2world[:3, :3]
    for axis, want in ((gc.axes[i, 0], 0.6), (-gc.axes[i, 0], 1.0), (gc.tangents[i], 1.0)):
        u = R_u.T @ mug[:3, :3] @ axis  # a unit command that moves the hand along `axis`
        a = scaled.preview(u, H, dt=0.02)[:3, 3] - H[:3, 3]
        b = free.preview(u, H, dt=0.02)[:3, 3] - H[:3, 3]
        assert np.linalg.norm(b) > 1e-4
        np.testing.assert_allclose(a, want * b, atol=1e-12)


# --------------------------------------------------------------------------- bad input


def _issue(path: Path) -> str:
    _, issues = check_skill(path)
    assert len(issues.errors) == 1, [str(i) for i in issues.errors]
    return str(issues.errors[0])


def test_missing_model_file(model_dir, tmp_path) -> None:
    p = write_skill(tmp_path, skill_dict(model="nowhere.kmp.npz"))
    msg = _issue(p)
    assert msg.startswith(f"{AC_PATH}.model: ") and "no such file" in msg and "\n" not in msg
    with pytest.raises(SkillError, match=r"kmp\.model: .*no such file"):
        load_skill(p)
    one_error(runner.invoke(app, ["show", str(p)]), "no such file")
    res = runner.invoke(app, ["validate", str(p), "--json"])
    assert res.exit_code == 1
    assert f"{AC_PATH}.model" in json.dumps(json.loads(res.stdout))


@pytest.mark.parametrize(
    ("content", "fragment"),
    [(b"not a zip archive at all", "truncated or corrupted"), (b"PK\x03\x04junk", "corrupted")],
)
def test_corrupt_model_file(tmp_path, content, fragment) -> None:
    (tmp_path / "approach.kmp.npz").write_bytes(content)
    p = write_skill(tmp_path, skill_dict())
    msg = _issue(p)
    assert msg.startswith(f"{AC_PATH}.model: ") and fragment in msg and "\n" not in msg
    one_error(runner.invoke(app, ["show", str(p)]), fragment)


def test_truncated_model_file(model_dir, tmp_path) -> None:
    data = (model_dir / "approach.kmp.npz").read_bytes()
    (tmp_path / "approach.kmp.npz").write_bytes(data[: len(data) // 2])
    msg = _issue(write_skill(tmp_path, skill_dict()))
    assert msg.startswith(f"{AC_PATH}.model: ") and "corrupted" in msg


def test_unknown_entity(model_dir, tmp_path) -> None:
    shutil.copy(model_dir / "approach.kmp.npz", tmp_path / "approach.kmp.npz")
    p = write_skill(tmp_path, skill_dict(reference="cup"))
    msg = _issue(p)
    assert msg.startswith(f"{AC_PATH}.reference: unknown entity 'cup'")
    one_error(runner.invoke(app, ["show", str(p)]), "unknown entity 'cup'")


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"model": 3}, "kmp.model: expected the path of a *.kmp.npz model file"),
        ({"std_threshold": -2}, "kmp.std_threshold: must be > 0"),
        ({"projection": "inside"}, "kmp.projection"),
    ],
)
def test_bad_entries(model_dir, tmp_path, change, fragment) -> None:
    shutil.copy(model_dir / "approach.kmp.npz", tmp_path / "approach.kmp.npz")
    p = write_skill(tmp_path, skill_dict(**change))
    assert fragment in _issue(p)
    one_error(runner.invoke(app, ["show", str(p)]), fragment)


def test_class_mismatch_is_a_warning(model_dir, tmp_path) -> None:
    shutil.copy(model_dir / "approach.kmp.npz", tmp_path / "approach.kmp.npz")
    d = skill_dict()
    d["entities"]["target"]["class"] = "thermos"
    _, issues = check_skill(write_skill(tmp_path, d))
    assert not issues.errors
    assert any("fitted in the frame of a red_mug" in str(w) for w in issues.warnings)


@pytest.mark.parametrize(
    ("im_kmp", "fragment"),
    [
        ({"model": "nowhere.kmp.npz"}, "input_mapping[0].kmp.model: "),
        ({"lambda_min": 2}, "input_mapping[0].kmp.lambda_min: must be <= 1"),
        ({"reference": "cup"}, "input_mapping[0].kmp.reference: unknown entity 'cup'"),
        ({"lamda_min": 0.2}, "input_mapping[0].kmp.lamda_min"),
    ],
)
def test_bad_kmp_input_mapping(model_dir, tmp_path, im_kmp, fragment) -> None:
    shutil.copy(model_dir / "approach.kmp.npz", tmp_path / "approach.kmp.npz")
    p = write_skill(tmp_path, skill_dict(im_kmp=im_kmp, constraint=False))
    msg = _issue(p)
    assert fragment in msg and "\n" not in msg, msg
    one_error(runner.invoke(app, ["show", str(p)]), fragment)
