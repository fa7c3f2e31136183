"""Mutation fuzzing of the documents and recordings sctlearn reads (typed errors
under fuzzing). Each test counts exceptions that are not :class:`SctlearnError` and asserts
there are none; a failing case prints its index, reproduced by ``np.random.default_rng([seed,
index])``."""

from __future__ import annotations

import contextlib
import io
import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from mutate import REPO, cases, mutate_bytes, mutate_tree, mutations_of, run_cases

from sctlearn.errors import SctlearnError
from sctlearn.textfiles import load_json, load_yaml

SKILLS = sorted((REPO / "library" / "skills").glob("*.yaml"))
OBJECTS = sorted((REPO / "library" / "objects").glob("*.yaml"))
WORLD = REPO / "library" / "worlds" / "kitchen.yaml"
DEMO = REPO / "demos" / "open_drawer" / "open_drawer_00.mcap"


_SINK = io.StringIO()


def _quiet(fn):
    def run(case):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with (
                contextlib.redirect_stdout(io.StringIO()),
                contextlib.redirect_stderr(io.StringIO()),
            ):
                return fn(case)

    return run


def _dump_yaml(tree) -> str | None:
    try:
        return yaml.safe_dump(tree, allow_unicode=True)
    except (yaml.YAMLError, UnicodeEncodeError, TypeError, ValueError):
        return None


def _write(path: Path, text: str | None) -> bool:
    if text is None:
        return False
    path.write_bytes(text.encode("utf-8", errors="surrogateescape"))
    return True


def _check(bad):
    assert not bad, f"{len(bad)} non-typed failures, first: {bad[:5]}"


def test_fuzz_skill_files(tmp_path):
    from sctlearn.sct import load_skill
    from sctlearn.sct.render import render

    trees = [(f.name, yaml.safe_load(f.read_text(encoding="utf-8"))) for f in SKILLS]

    def make(rng):
        name, tree = trees[int(rng.integers(len(trees)))]
        return name, mutate_tree(tree, rng, int(rng.integers(1, 4)))

    @_quiet
    def call(case):
        name, tree = case
        p = tmp_path / name
        if _write(p, _dump_yaml(tree)):
            sk = load_skill(p)
            for fmt in ("text", "mermaid", "yaml"):
                render(sk, fmt)

    _check(run_cases(cases(150), 11, make, call, (SctlearnError,)))


def test_fuzz_object_and_world_files(tmp_path):
    from sctlearn.sct import ObjectDatabase, WorldModel

    odb = ObjectDatabase.load()
    world = yaml.safe_load(WORLD.read_text(encoding="utf-8"))
    objects = {f.name: yaml.safe_load(f.read_text(encoding="utf-8")) for f in OBJECTS}

    def make(rng):
        if rng.random() < 0.5:
            return "world", mutate_tree(world, rng, int(rng.integers(1, 3)))
        name = sorted(objects)[int(rng.integers(len(objects)))]
        return name, mutate_tree(objects[name], rng, int(rng.integers(1, 3)))

    @_quiet
    def call(case):
        name, tree = case
        if name == "world":
            p = tmp_path / "world.yaml"
            if _write(p, _dump_yaml(tree)):
                WorldModel.from_yaml(p, odb)
            return
        lib = tmp_path / "objects"
        lib.mkdir(exist_ok=True)
        for other, t in objects.items():
            _write(lib / other, _dump_yaml(t))
        if _write(lib / name, _dump_yaml(tree)):
            ObjectDatabase.load(lib)

    _check(run_cases(cases(150), 12, make, call, (SctlearnError,)))


def test_fuzz_text_bytes(tmp_path):
    """Damaged bytes of skill files and a segments document: bounded parse, typed errors."""
    from sctlearn.sct import load_skill

    texts = [f.read_bytes() for f in SKILLS]

    def make(rng):
        return mutate_bytes(texts[int(rng.integers(len(texts)))], rng)

    @_quiet
    def call(data):
        p = tmp_path / "damaged.yaml"
        p.write_bytes(data)
        load_skill(p)
        q = tmp_path / "damaged.json"
        q.write_bytes(data)
        from sctlearn.textfiles import read_json

        read_json(q)

    _check(run_cases(cases(150), 13, make, call, (SctlearnError,)))


def test_fuzz_mcap_bytes(tmp_path):
    """Damaged recordings: a typed error, or the exact same content, or a warning (a file
    without CRCs) — never silently different poses or wrench."""
    from sctlearn.io import load_demonstration

    data = DEMO.read_bytes()
    ref = load_demonstration(DEMO)
    silent: list[int] = []

    def make(rng):
        return mutate_bytes(data, rng)

    def call(b):
        p = tmp_path / "damaged.mcap"
        p.write_bytes(b)
        with warnings.catch_warnings(record=True) as warned:
            warnings.simplefilter("always")
            with (
                contextlib.redirect_stdout(io.StringIO()),
                contextlib.redirect_stderr(io.StringIO()),
            ):
                d = load_demonstration(p)
        same = d.poses.shape == ref.poses.shape and np.allclose(d.poses, ref.poses)
        if ref.wrench is not None:
            same = same and d.wrench is not None and d.wrench.shape == ref.wrench.shape
            same = same and np.allclose(d.wrench, ref.wrench)
        if not same and not warned:
            silent.append(1)
        assert np.all(np.isfinite(d.poses))

    _check(run_cases(cases(100), 14, make, call, (SctlearnError,)))
    assert not silent, f"{len(silent)} damaged files read as different data without a word"


def test_fuzz_rosbag2_metadata(tmp_path):
    from sctlearn.io.mcap_read import scan_recording
    from sctlearn.io.mcap_write import Ros2McapWriter

    bag = tmp_path / "bag"
    bag.mkdir()
    t = np.arange(5) * 0.01
    H = np.broadcast_to(np.eye(4), (5, 4, 4))
    with Ros2McapWriter(bag / "bag_0.mcap") as w:
        w.write_pose("/pose", t, H, "base")
    meta = {
        "rosbag2_bagfile_information": {
            "version": 5,
            "storage_identifier": "mcap",
            "relative_file_paths": ["bag_0.mcap"],
            "duration": {"nanoseconds": 40000000},
        }
    }

    def make(rng):
        if rng.random() < 0.3:
            return mutate_bytes(yaml.safe_dump(meta).encode(), rng)
        return _dump_yaml(mutate_tree(meta, rng, int(rng.integers(1, 3))))

    @_quiet
    def call(case):
        p = bag / "metadata.yaml"
        if isinstance(case, bytes):
            p.write_bytes(case)
        elif not _write(p, case):
            return
        scan_recording(bag)

    _check(run_cases(cases(150), 15, make, call, (SctlearnError,)))


def test_fuzz_segments_documents(tmp_path):
    """segments.json mutated (types, numbers, deletions) into the loader that fit uses."""
    from sctlearn.fit.pipeline import load_segments
    from sctlearn.io import load_demonstrations
    from sctlearn.segment import segment_demonstrations
    from sctlearn.segment.document import write_segments

    demos = load_demonstrations([DEMO], object="drawer_handle$0")
    doc_path = tmp_path / "segs.json"
    write_segments(segment_demonstrations(demos), doc_path)
    tree = json.loads(doc_path.read_text(encoding="utf-8"))

    make = mutations_of(tree)

    @_quiet
    def call(t):
        p = tmp_path / "m.json"
        try:
            text = json.dumps(t)
        except (TypeError, ValueError):
            return
        p.write_bytes(text.encode("utf-8", errors="surrogateescape"))
        for seg in load_segments(p):
            poses = np.asarray(seg.poses)
            assert np.all(np.isfinite(poses)), "non-finite poses from a segments document"

    _check(run_cases(cases(60), 16, make, call, (SctlearnError,)))


@pytest.mark.parametrize(
    "text, fragment",
    [
        (
            "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
            + "".join(
                f"b{i}: &b{i} [{', '.join(['*' + ('a' if i == 0 else f'b{i - 1}')] * 10)}]\n"
                for i in range(7)
            )
            + "description: *b6\n",
            "expand to more than",
        ),
        ("x: " + "[" * 3000 + "]" * 3000, "nested deeper than"),
        ("a: &r [1, *r]", "recursive"),
    ],
    ids=["alias-bomb", "deep-nesting", "recursive-alias"],
)
def test_fuzz_regression_yaml_limits(text, fragment):
    with pytest.raises(SctlearnError, match=fragment):
        load_yaml(text, "bomb.yaml")


@pytest.mark.parametrize(
    "text, fragment",
    [("[" * 5000 + "]" * 5000, "nested deeper than"), ('{"rate": NaN}', "NaN")],
    ids=["deep-nesting", "nan-literal"],
)
def test_fuzz_regression_json_limits(text, fragment):
    with pytest.raises(SctlearnError, match=fragment):
        load_json(text, "doc.json")


def test_fuzz_regression_non_utf8_skill(tmp_path):
    from sctlearn.sct import load_skill

    p = tmp_path / "latin1.yaml"
    p.write_bytes(SKILLS[0].read_bytes().replace(b"name:", b"n\xe4me:", 1))
    with pytest.raises(SctlearnError, match=r"latin1\.yaml: not UTF-8 text \(byte 0xe4"):
        load_skill(p)


def _segments_tree(tmp_path):
    from sctlearn.io import load_demonstrations
    from sctlearn.segment import segment_demonstrations
    from sctlearn.segment.document import write_segments

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        demos = load_demonstrations([DEMO], object="drawer_handle$0")
        p = tmp_path / "segs.json"
        write_segments(segment_demonstrations(demos), p)
    return json.loads(p.read_text(encoding="utf-8"))


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (lambda t: t["demos"][0].__setitem__("rate", 0), "demos[0].rate: expected a positive"),
        (lambda t: t["demos"][0].__setitem__("rate", "30"), "demos[0].rate: expected a positive"),
        (lambda t: t["demos"][0].__setitem__("rate", 1e6), "up to 10000"),
        (lambda t: t["demos"][0].__setitem__("pose_topic", ["/a"]), "demos[0].pose_topic: exp"),
        (lambda t: t["demos"][0].__setitem__("n_poses", -3), "demos[0].n_poses: expected a non"),
        (lambda t: t.__setitem__("params", 5), "params: expected an object"),
    ],
    ids=["rate-0", "rate-str", "rate-huge", "topic-list", "n-negative", "params-int"],
)
def test_fuzz_regression_segments_record_fields(tmp_path, edit, fragment):
    """Found by fuzzing: each was a ZeroDivisionError / TypeError / an 11 GB allocation."""
    from sctlearn.fit.pipeline import load_segments

    tree = _segments_tree(tmp_path)
    edit(tree)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(tree), encoding="utf-8")
    with pytest.raises(SctlearnError, match=re.escape(fragment)):
        load_segments(p)


def test_fuzz_regression_ee_config_names_must_be_strings(tmp_path):
    """Found by fuzzing: a mapping as config_name was an unhashable-type TypeError."""
    from sctlearn.sct import load_skill

    tree = yaml.safe_load((REPO / "library" / "skills" / "open_drawer.yaml").read_text())
    tree["states"]["approach"]["parameters"]["EE_config"]["config_name"] = {"a": 1}
    p = tmp_path / "open_drawer.yaml"
    p.write_text(yaml.safe_dump(tree), encoding="utf-8")
    with pytest.raises(SctlearnError, match=r"EE_config: expected \{entity: NAME"):
        load_skill(p)


_SKILL_EDITS = {
    "k_trans-inf": ("open_drawer", ("parameters", "k_trans"), float("inf"), "must be finite"),
    "k_trans-1e308": ("open_drawer", ("parameters", "k_trans"), 1e308, "must be <= 2"),
    "k_rot-inf": ("open_drawer", ("parameters", "k_rot"), float("inf"), "must be finite"),
    "tilt-angle-inf": (
        "pour",
        ("states", "tilt_towards_target", "active_constraints", 0, "angle"),
        [float("inf"), 0.0],
        "each in [-pi, pi]",
    ),
    "distance-weight-negative": (
        "open_drawer",
        ("states", "approach", "transitions", 0, "predicates", 0, "aux_fct", "mapping"),
        [-1, 1, 1, 0, 0, 0],
        "distance weights must be >= 0",
    ),
    "dof-fix-inf": (
        "open_drawer",
        ("states", "approach", "active_constraints", 0, "mapping"),
        ["x", "x", "x", float("inf"), 0, 1.5708],
        "mapping[3]: must be finite",
    ),
}


@pytest.mark.parametrize("case", sorted(_SKILL_EDITS))
def test_fuzz_regression_skills_that_validated_then_failed(tmp_path, case):
    """Each of these passed validate and then gave NaN poses or a math domain error."""
    from sctlearn.sct import load_skill

    name, path, value, fragment = _SKILL_EDITS[case]
    tree = yaml.safe_load((REPO / "library" / "skills" / f"{name}.yaml").read_text())
    node = tree
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(tree), encoding="utf-8")
    with pytest.raises(SctlearnError, match=re.escape(fragment)):
        load_skill(p)


@pytest.mark.parametrize("name", [f.stem for f in SKILLS])
def test_fuzz_regression_show_yaml_round_trips(tmp_path, name):
    """`show -f yaml` writes infinite ranges so that the file validates again."""
    from sctlearn.sct import load_skill
    from sctlearn.sct.render import render

    p = tmp_path / f"{name}.yaml"
    p.write_text(render(load_skill(name), "yaml"), encoding="utf-8")
    again = load_skill(p)
    assert sorted(again.states) == sorted(load_skill(name).states)


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (lambda w: w.__setitem__("wheelchair", [1, 2]), "wheelchair: expected a mapping"),
        (lambda w: w.__setitem__("user", 5), "user: expected a mapping"),
        (lambda w: w["objects"][4].__setitem__("fill_ml", {"a": 1}), "fill_ml: expected a finite"),
        (lambda w: w["objects"][4].__setitem__("fill_ml", -5), "fill_ml: must be >= 0"),
        (lambda w: w["objects"][1].__setitem__("joint", 5), "joint: expected a mapping"),
        (lambda w: w["objects"][1]["joint"].__setitem__("travel", ".inf"), "joint.travel"),
        (lambda w: w.__setitem__("boundaries", 3), "boundaries: expected a list"),
    ],
    ids=[
        "wheelchair-list",
        "user-int",
        "fill-dict",
        "fill-negative",
        "joint-int",
        "joint-str",
        "boundaries-int",
    ],
)
def test_fuzz_regression_world_sections(tmp_path, edit, fragment):
    """Found by fuzzing: `run --world` accepted each and then crashed in the simulator."""
    from sctlearn.sct import ObjectDatabase, WorldModel
    from sctlearn.sim.world import SimWorld

    tree = yaml.safe_load(WORLD.read_text(encoding="utf-8"))
    edit(tree)
    p = tmp_path / "world.yaml"
    p.write_text(yaml.safe_dump(tree), encoding="utf-8")
    with pytest.raises(SctlearnError, match=re.escape(fragment)):
        WorldModel.from_yaml(p, ObjectDatabase.load())
    with pytest.raises(SctlearnError, match=re.escape(fragment)):
        SimWorld.from_yaml(p)


def test_fuzz_sim_world_files(tmp_path):
    """Mutated world files into the simulator's world (what `run --world` builds)."""
    from sctlearn.sim.world import SimWorld

    world = yaml.safe_load(WORLD.read_text(encoding="utf-8"))

    make = mutations_of(world)

    @_quiet
    def call(tree):
        p = tmp_path / "world.yaml"
        if _write(p, _dump_yaml(tree)):
            SimWorld.from_yaml(p)

    _check(run_cases(cases(100), 17, make, call, (SctlearnError,)))


def test_fuzz_regression_huge_resampling_rate_is_refused_before_allocating():
    """`rate: 1e6` in a segments document took 192 s and 11 GB before a typed error."""
    from sctlearn.io import load_demonstration

    d = load_demonstration(DEMO)
    with pytest.raises(SctlearnError, match="samples, more than 1e"):
        d.resample(1e9)


def _column_words() -> list[str]:
    """The reader's own column names plus names it must refuse."""
    from sctlearn.io.tabular import COLUMN_NAMES

    return [*COLUMN_NAMES, "bogus", "", "x x", "1"]


def test_fuzz_tables_and_column_specs(tmp_path):
    """Random column specs, damaged CSV bytes and odd numbers into the table reader."""
    from sctlearn.io.tabular import load_table

    words = _column_words()
    rng0 = np.random.default_rng(5)
    n = 40
    rows = np.c_[np.arange(n) * 0.02, rng0.normal(size=(n, 3)), rng0.normal(size=(n, 4))]
    csv = "t,x,y,z,qx,qy,qz,qw\n" + "\n".join(",".join(f"{v:.6g}" for v in r) for r in rows)

    def make(rng):
        k = int(rng.integers(0, 10))
        spec = " ".join(str(rng.choice(words)) for _ in range(k)) if k else None
        data = csv.encode()
        if rng.random() < 0.5:
            data = mutate_bytes(data, rng)
        if rng.random() < 0.2:
            data = data.replace(b"0.", str(rng.choice(["nan", "inf", "1e308", "x"])).encode(), 3)
        rate = [None, None, 30.0, 0.0, -1.0, 1e12][int(rng.integers(6))]
        return data, spec, rate

    @_quiet
    def call(case):
        data, spec, rate = case
        p = tmp_path / "track.csv"
        p.write_bytes(data)
        d = load_table(p, columns=spec, rate=rate)
        assert np.all(np.isfinite(d.poses)), "non-finite poses from a table"

    _check(run_cases(cases(150), 18, make, call, (SctlearnError,)))


@pytest.fixture(scope="module")
def drawer_fits(tmp_path_factory):
    """A small real segments + fits pair (one demo, four models, one restart)."""
    from sctlearn.fit.pipeline import fit_segments, segments_from_document
    from sctlearn.io import load_demonstrations
    from sctlearn.segment import segment_demonstrations

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        demos = load_demonstrations([DEMO], object="drawer_handle$0")
        doc = segment_demonstrations(demos)
        report = fit_segments(
            segments_from_document(doc), models="Plane,Line,Prismatic,Cone", restarts=1
        )
    return doc, report.document


def test_fuzz_fits_documents_into_build(drawer_fits):
    """Mutated fits documents into the skill builder: typed errors only."""
    from sctlearn.transfer.build import build_skill

    doc, fits = drawer_fits
    selects = [None, None, "1=Cone", "9=Line", "1=Bogus", "x=y", "1=none,2=Line", ""]

    def make(rng):
        return mutate_tree(fits, rng, int(rng.integers(1, 3))), selects[int(rng.integers(8))]

    @_quiet
    def call(case):
        f, sel = case
        build_skill(doc, f, select=sel, name="fuzzed", task="open_drawer")

    _check(run_cases(cases(60), 19, make, call, (SctlearnError,)))


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (lambda f: f["segments"][0].pop("n_poses"), "segments[0].n_poses: expected"),
        (lambda f: f["segments"][0].__setitem__("suggested", True), "suggested: expected"),
        (lambda f: f["segments"][0]["surfaces"][0].pop("model"), "surfaces[0].model: expected"),
        (lambda f: f["segments"][0]["surfaces"].__setitem__(0, 3), "surfaces[0]: expected an"),
        (lambda f: f["segments"][0]["surfaces"][0].__setitem__("params", [1]), "params: expected"),
        (lambda f: f["segments"][0]["surfaces"][0].__setitem__("cost", "x"), "cost: expected"),
    ],
    ids=["no-n_poses", "suggested-bool", "no-model", "row-int", "params-list", "cost-str"],
)
def test_fuzz_regression_fits_fields(drawer_fits, edit, fragment):
    """Found by fuzzing `build`: each was a KeyError / TypeError / AttributeError."""
    import copy

    from sctlearn.fit.document import check_fits_document

    _, fits = drawer_fits
    f = copy.deepcopy(fits)
    edit(f)
    with pytest.raises(SctlearnError, match=re.escape(fragment)):
        check_fits_document(f, "fits.json")


@pytest.mark.parametrize("value", [{"a": 1}, ["_mug"], 3, True])
def test_fuzz_regression_entity_class_must_be_a_name(tmp_path, value):
    """Found by the 10 000-case run: a mapping or list as an entity's class was an
    unhashable-type TypeError in validate."""
    from sctlearn.sct import load_skill

    tree = yaml.safe_load((REPO / "library" / "skills" / "pick.yaml").read_text())
    tree["entities"]["target"]["class"] = value
    p = tmp_path / "pick.yaml"
    p.write_text(yaml.safe_dump(tree), encoding="utf-8")
    with pytest.raises(SctlearnError, match=r"entities\.target: expected \{class: CLASS"):
        load_skill(p)
