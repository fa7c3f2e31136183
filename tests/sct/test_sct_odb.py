"""Object database (single inheritance) and world model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sctlearn.errors import ObjectDatabaseError, WorldError
from sctlearn.sct import ObjectDatabase, WorldModel, library_dir

WORLD = """
wheelchair: {pose: {xyz: [0.1, 0, 0], yaw: 0.5}}
user: {mouth: {xyz: [0.05, 0.0, 1.15]}}
objects:
  - {id: "table$0", class: table, xyz: [0.75, 0.1, 0.0], yaw: 0}
  - {id: "drawer_handle$0", class: kitchen_drawer, xyz: [0.7, -0.3, 0.55], yaw: 3.1416,
     joint: {travel: 0.35, friction: 8.0}}
  - {id: "red_mug$0", class: red_mug, xyz: [0.65, 0.15, 0.75], fill_ml: 0}
  - {id: "thermos$0", class: thermos, xyz: [0.7, 0.35, 0.75], fill_ml: 400}
"""


def test_library_dir_has_the_bundled_files() -> None:
    d = library_dir()
    assert (d / "skills" / "open_drawer.yaml").is_file()
    assert (d / "objects").is_dir()


def test_inheritance_chain_and_overrides() -> None:
    odb = ObjectDatabase.load()
    mug = odb.get("red_mug")
    assert mug.ancestors == ("red_mug", "_mug", "_container", "_graspable")
    assert mug.is_a("_container") and not mug.is_a("_drawer_handle")
    assert mug.attributes["capacity_ml"] == 300  # _mug overrides _container's 0
    assert mug.attributes["mass"] == 0.3
    assert {"grasp_frame", "pre_grasp_frame", "tip_frame"} <= set(mug.frames)
    assert mug.configs["grasp"]["fingers"] == "power"
    assert set(mug.skills) >= {"pick", "release", "drink"}
    for name in (
        "table",
        "kitchen_drawer",
        "cabinet_door",
        "room_door",
        "red_mug",
        "bottle",
        "thermos",
    ):
        assert name in odb
    th = odb.get("thermos")
    assert th.attributes["capacity_ml"] > 0 and th.attributes["opening_radius"] > 0
    np.testing.assert_allclose(th.frames["tip_frame"][:3, 3], [0, 0, 0.3])
    assert "kitchen_drawer" in odb.subclasses("_drawer_handle")


def test_grasp_frames_are_rotations() -> None:
    odb = ObjectDatabase.load()
    for cname in odb:
        for H in odb.get(cname).frames.values():
            R = H[:3, :3]
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(R) == pytest.approx(1.0)


def test_bad_databases() -> None:
    with pytest.raises(ObjectDatabaseError, match="inheritance cycle: a -> b -> a"):
        ObjectDatabase.from_dict({"a": {"inherits": "b"}, "b": {"inherits": "a"}})
    with pytest.raises(ObjectDatabaseError, match="a.inherits: unknown class 'zz'"):
        ObjectDatabase.from_dict({"a": {"inherits": "zz"}})
    with pytest.raises(ObjectDatabaseError, match="a.frames.f.xyz: expected a list of 3 numbers"):
        ObjectDatabase.from_dict({"a": {"frames": {"f": {"xyz": [1, 2]}}}})
    with pytest.raises(ObjectDatabaseError, match="unknown key"):
        ObjectDatabase.from_dict({"a": {"franes": {}}})
    with pytest.raises(ObjectDatabaseError, match="unknown object class 'nope'"):
        ObjectDatabase.from_dict({}).get("nope")


def test_duplicate_class_across_files(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("x: {}\n")
    (tmp_path / "b.yaml").write_text("x: {}\n")
    with pytest.raises(ObjectDatabaseError, match="class 'x' already defined in a.yaml"):
        ObjectDatabase.load(tmp_path)


def test_yaml_error_in_database(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("x: {frames: [\n")
    with pytest.raises(
        ObjectDatabaseError, match=r"a.yaml: YAML syntax error at line \d+, column \d+"
    ):
        ObjectDatabase.load(tmp_path)


def test_world_from_yaml(tmp_path: Path) -> None:
    p = tmp_path / "kitchen.yaml"
    p.write_text(WORLD)
    w = WorldModel.from_yaml(p)
    assert set(w.instances) == {"table$0", "drawer_handle$0", "red_mug$0", "thermos$0", "mouth$0"}
    d = w.get("drawer_handle$0")
    assert d.class_name == "kitchen_drawer"
    assert d.extra == {"joint": {"travel": 0.35, "friction": 8.0}}
    assert w.get("thermos$0").extra == {"fill_ml": 400}
    np.testing.assert_allclose(d.obj2world[:3, 0], [np.cos(3.1416), np.sin(3.1416), 0], atol=1e-12)
    np.testing.assert_allclose(w.user2world[:3, 3], [0.1, 0, 0])
    np.testing.assert_allclose(w.pose("mouth$0")[:3, 3], [0.05, 0, 1.15])
    v = w.version
    H = w.pose("red_mug$0").copy()
    H[0, 3] += 0.1
    w.update_pose("red_mug$0", H)
    assert w.version == v + 1 and w.pose("red_mug$0")[0, 3] == pytest.approx(0.75)
    assert [i.id for i in w.of_class("_container")] == ["red_mug$0", "thermos$0"]


def test_bad_worlds(tmp_path: Path) -> None:
    odb = ObjectDatabase.load()
    with pytest.raises(WorldError, match=r"objects\[0\] \(a\$0\): unknown object class 'ufo'"):
        WorldModel.from_dict({"objects": [{"id": "a$0", "class": "ufo"}]}, odb)
    with pytest.raises(WorldError, match="duplicate object id"):
        WorldModel.from_dict(
            {"objects": [{"id": "t", "class": "table"}, {"id": "t", "class": "table"}]}, odb
        )
    with pytest.raises(WorldError, match="unknown object instance 'x'"):
        WorldModel(odb).get("x")
    with pytest.raises(WorldError, match="expected a finite number"):
        WorldModel.from_dict({"objects": [{"id": "t", "class": "table", "yaw": "a lot"}]}, odb)


def test_attached_skills_exist_and_accept_the_class() -> None:
    from sctlearn.sct import load_skill

    odb = ObjectDatabase.load()
    for cname in odb:
        for sk_name in odb.get(cname).skills:
            sk = load_skill(sk_name, odb)
            # some entity of the skill accepts this class
            assert any(e.cls is None or odb.get(cname).is_a(e.cls) for e in sk.entities.values()), (
                cname,
                sk_name,
            )
