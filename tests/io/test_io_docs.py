"""The writer example of docs/io.md runs as written and produces a readable file."""

from __future__ import annotations

import re

import numpy as np
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from sctlearn import se3
from sctlearn.io import Ros2McapWriter, inspect_recording, load_demonstration


def test_io_docs_writer_example(repo_dir, tmp_path, monkeypatch):
    text = (repo_dir / "docs" / "io.md").read_text(encoding="utf-8")
    block = next(
        b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "with Ros2McapWriter(" in b
    )
    n = 5
    t = np.arange(n) * 0.1
    ns = {
        "Ros2McapWriter": Ros2McapWriter,
        "t": t,
        "H": se3.identity(n),
        "W": np.zeros((n, 6)),
        "q": np.full((n, 1), 0.04),
        "H_drawer2world": se3.identity(n),
        "H_table2world": se3.identity(n),
        "foxglove_scene_update": SceneUpdate(),
    }
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "docs/io.md", "exec"), ns)  # noqa: S102 - our own documentation
    info = inspect_recording(tmp_path / "out.mcap")
    assert {tp["name"] for tp in info["topics"]} == {
        "/ee_pose",
        "/ee_wrench",
        "/trigger",
        "/state",
        "/gripper/joint_states",
        "/tf",
        "/tf_static",
        "/scene",
    }
    d = load_demonstration(tmp_path / "out.mcap")
    assert d.n == n and sorted(d.objects) == ["drawer", "table"]


def test_io_docs_check_wrench_example(repo_dir, monkeypatch):
    text = (repo_dir / "docs" / "io.md").read_text(encoding="utf-8")
    block = next(
        b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "check_wrench(demo)" in b
    )
    monkeypatch.chdir(repo_dir)
    ns: dict = {}
    exec(compile(block, "docs/io.md", "exec"), ns)  # noqa: S102 - our own documentation
    assert ns["res"].informative and ns["res"].held_fraction < 0.01
