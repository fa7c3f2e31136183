"""``sctlearn segment`` end to end: MCAP demos in, segments.json / JSON / plot out."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from segment_generator import drawer_task, make_demos
from typer.testing import CliRunner

from sctlearn import se3
from sctlearn.cli import app
from sctlearn.io.mcap_write import write_demonstration
from sctlearn.segment.document import read_segments

runner = CliRunner()


@pytest.fixture(scope="module")
def drawer_files(tmp_path_factory):
    """Five open-drawer demos recorded in the world frame, the drawer at a different pose
    each time (on /tf)."""
    rng = np.random.default_rng(11)
    sd = make_demos(drawer_task(), 5, rng)
    d = tmp_path_factory.mktemp("drawer")
    paths = []
    for i, demo in enumerate(sd.demos):
        yaw = rng.uniform(-0.5, 0.5)
        drawer2world = se3.make_pose(
            se3.matrices_from_euler_xyz([0, 0, yaw]), rng.uniform(-1, 1, size=3)
        )
        world = replace(
            demo,
            poses=se3.compose(demo.poses, drawer2world),
            wrench=np.concatenate(
                [
                    demo.wrench[:, :3] @ drawer2world[:3, :3].T,
                    demo.wrench[:, 3:] @ drawer2world[:3, :3].T,
                ],
                axis=1,
            ),
            objects={"drawer": np.broadcast_to(drawer2world, (demo.n, 4, 4)).copy()},
            frame="world",
        )
        paths.append(write_demonstration(world, d / f"drawer_{i}.mcap"))
    return paths, sd


def test_segment_writes_document_json_and_plot(drawer_files, tmp_path):
    paths, sd = drawer_files
    out = tmp_path / "segments.json"
    png = tmp_path / "segments.png"
    res = runner.invoke(
        app,
        [
            "segment",
            *map(str, paths),
            "--object",
            "drawer",
            "--out",
            str(out),
            "--json",
            "--plot",
            str(png),
        ],
    )
    assert res.exit_code == 0, res.stderr
    data = json.loads(res.stdout)
    ev = [s["event"] for s in data["segments"]]
    # push down -> pull: a path turn or an in-contact change (one family)
    assert ev[:3] == ["start", "curvature", "contact_on"] and len(ev) == 4
    assert ev[3] in ("curvature", "orientation", "contact_change")
    assert [r["path"] for r in data["demos"]] == [str(p) for p in paths]
    assert all(r["pose_frame"] == "drawer" and r["object"] == "drawer" for r in data["demos"])
    assert json.loads(out.read_text()) == data
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    # reload the poses from the files through the document: same as the in-memory result
    doc = read_segments(out)
    assert [d.n for d in doc.demos] == [r["n_poses"] for r in data["demos"]]
    for k in range(4):
        poses = doc.segment_poses(k)
        for i, P in enumerate(poses):
            a, b = data["segments"][k]["ranges"][i]
            assert P.shape == (b - a, 4, 4)
    # in the drawer frame, the pull-open segment moves along +x of the handle
    pull = doc.segment_poses(3)[0][:, :3, 3]
    assert pull[-1, 0] - pull[0, 0] > 0.2
    # boundaries close to the truth (+-3 % of the duration)
    for i in range(5):
        found = [b["times"][i] for b in data["boundaries"]]
        t0 = doc.demos[i].t[0]
        np.testing.assert_allclose(
            np.array(found) - t0, sd.boundaries[i], atol=0.03 * doc.demos[i].duration
        )


def test_segment_table_output(drawer_files):
    paths, _ = drawer_files
    res = runner.invoke(app, ["segment", *map(str, paths), "--object", "drawer"])
    assert res.exit_code == 0, res.stderr
    assert "5 demos → 4 segments" in res.stdout
    assert "contact_on" in res.stdout


def test_contact_without_wrench(drawer_files, tmp_path):
    paths, sd = drawer_files
    bare = write_demonstration(
        replace(sd.demos[0], wrench=None, frame="world"), tmp_path / "bare.mcap"
    )
    res = runner.invoke(app, ["segment", str(paths[1]), str(bare), "--method", "contact"])
    assert res.exit_code == 2
    assert "error: --method: contact needs a wrench" in res.stderr
    assert "bare.mcap" in res.stderr and "drawer_1" not in res.stderr


def test_single_demo_warns(drawer_files):
    paths, _ = drawer_files
    res = runner.invoke(app, ["segment", str(paths[0]), "--object", "drawer", "--json"])
    assert res.exit_code == 0
    assert "warning: only one demonstration: consensus is off" in res.stderr
    assert len(json.loads(res.stdout)["demos"]) == 1


def test_unknown_object_and_method(drawer_files):
    paths, _ = drawer_files
    res = runner.invoke(app, ["segment", str(paths[0]), "--object", "cupboard"])
    assert res.exit_code == 2 and "error:" in res.stderr and "cupboard" in res.stderr
    res = runner.invoke(app, ["segment", str(paths[0]), "--method", "magic"])
    assert res.exit_code == 2 and "error: --method must be one of" in res.stderr


def test_too_short(drawer_files):
    paths, _ = drawer_files
    res = runner.invoke(app, ["segment", *map(str, paths[:2]), "--min-length", "6"])
    assert res.exit_code == 2
    assert "error: demonstrations shorter than two minimum segment lengths" in res.stderr
