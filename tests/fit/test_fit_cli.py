"""``sctlearn fit`` through typer's CliRunner: JSON shape, tables, files, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn import se3
from sctlearn.cli import app
from sctlearn.fit.synthetic import make_segment

runner = CliRunner()


def _write_demo(path, poses):
    """A tiny table file: t x y z qx qy qz qw."""
    p, q = se3.pq_from_poses(poses)
    t = np.arange(len(p)) * 0.05
    np.savetxt(path, np.column_stack([t, p, q]), header="t x y z qx qy qz qw", comments="")


def _segments_json(tmp_path, segs):
    """A segments.json in the documented shape, pointing at table files we write."""
    demos, ranges = [], [[] for _ in segs]
    for i in range(len(segs[0].demos)):
        parts = [s.demos[i] for s in segs]
        f = tmp_path / f"demo{i}.csv"
        _write_demo(f, np.concatenate(parts))
        n = sum(len(x) for x in parts)
        demos.append({"path": str(f), "n_poses": n, "loader": "sctlearn.io"})
        start = 0
        for k, x in enumerate(parts):
            ranges[k].append([start, start + len(x)])
            start += len(x)
    doc = {
        "schema_version": 1,
        "method": "events",
        "demos": demos,
        "segments": [
            {
                "index": k,
                "event": "start" if k == 0 else "curvature",
                "ranges": r,
                "times": [[a * 0.05, (b - 1) * 0.05] for a, b in r],
            }
            for k, r in enumerate(ranges)
        ],
        "boundaries": [],
    }
    path = tmp_path / "segments.json"
    path.write_text(json.dumps(doc))
    return path


def test_fit_cli_on_demo_folder_json_shape(tmp_path):
    d = tmp_path / "demos"
    d.mkdir()
    seg_a = make_segment("Prismatic", n_demos=1, random_state=1)
    seg_b = make_segment("Cone", n_demos=1, random_state=2)
    _write_demo(d / "a.csv", seg_a.poses)
    _write_demo(d / "b.csv", seg_b.poses)
    out = tmp_path / "fits.json"
    res = runner.invoke(
        app,
        [
            "fit",
            str(d),
            "--out",
            str(out),
            "--restarts",
            "2",
            "--json",
            "--seed",
            "3",
            "--models",
            "Plane,Line,Prismatic,Cone,Cylinder",
        ],
    )
    assert res.exit_code == 0, res.output + res.stderr
    doc = json.loads(res.stdout)
    assert json.loads(out.read_text()) == doc
    assert [s["index"] for s in doc["segments"]] == [0, 1]
    for seg in doc["segments"]:
        assert set(seg) >= {"index", "n_poses", "surfaces", "volumes", "suggested"}
        assert set(seg["suggested"]) == {"surface", "volume"}
        for row in seg["surfaces"] + seg["volumes"]:
            assert set(row) >= {"model", "cost", "params"}
        assert seg["n_poses"] == 80
    assert doc["segments"][0]["suggested"]["surface"] == "Prismatic"
    assert doc["settings"]["restarts"] == 2


def test_fit_cli_segments_json_tables_plot_and_mesh(tmp_path):
    segs = [
        make_segment("Cone", n_demos=3, n_per_demo=40, random_state=5),
        make_segment("Prismatic", n_demos=3, n_per_demo=40, random_state=6),
    ]
    path = _segments_json(tmp_path, segs)
    out, png, glb = tmp_path / "fits.json", tmp_path / "fits.png", tmp_path / "fits.glb"
    res = runner.invoke(
        app,
        ["fit", str(path), "-o", str(out), "-M", "2", "--plot", str(png), "--mesh", str(glb)]
        + ["--models", "Plane,Line,Prismatic,Cone"],
    )
    assert res.exit_code == 0, res.output + res.stderr
    assert "parameterised surfaces (eq. 6.2)" in res.stdout
    assert "parameterised volumes (eq. 6.3)" in res.stdout
    assert "← suggested" in res.stdout
    doc = json.loads(out.read_text())
    assert [s["n_poses"] for s in doc["segments"]] == [120, 120]
    assert doc["segments"][1]["event"] == "curvature"
    assert doc["segments"][1]["suggested"]["surface"] == "Prismatic"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert glb.read_bytes()[:4] == b"glTF"
    import trimesh

    scene = trimesh.load(glb)
    assert any("Prismatic" in name for name in scene.geometry)


def test_fit_cli_unknown_model(tmp_path):
    d = tmp_path / "a.csv"
    _write_demo(d, make_segment("Line", n_demos=1, random_state=0).poses)
    res = runner.invoke(app, ["fit", str(d), "--out", str(tmp_path / "f.json"), "--models", "Cube"])
    assert res.exit_code == 2
    assert res.stderr.startswith("error: unknown constraint model 'Cube' (valid: ArcCircle,")
    assert not (tmp_path / "f.json").exists()


def test_fit_cli_nan_and_missing_input(tmp_path):
    res = runner.invoke(
        app, ["fit", str(tmp_path / "nope.json"), "--out", str(tmp_path / "f.json")]
    )
    assert res.exit_code == 2 and res.stderr.startswith("error: ")
    assert "nope.json" in res.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--restarts", "0"], "restarts must be >= 1"),
        (["--jobs", "0"], "--jobs: must be >= 1"),
        (["--volume-projection", "around"], "projection must be one of"),
        (["--backend", "spark"], "--backend: 'spark': expected one of loky, dask"),
        (["--backend", "dask"], "--backend: dask needs a scheduler address"),
        (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler: only used with the dask backend"),
    ],
)
def test_fit_cli_bad_options(tmp_path, args, message):
    d = tmp_path / "a.csv"
    _write_demo(d, make_segment("Line", n_demos=1, random_state=0).poses)
    res = runner.invoke(app, ["fit", str(d), "--out", str(tmp_path / "f.json"), *args])
    one_error(res, message)
    assert not (tmp_path / "f.json").exists()
