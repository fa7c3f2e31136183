"""The KMP generalized cylinder as a volume row of the fits document (``--models …,KMP``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_fit_cli import _segments_json

from sctlearn.errors import FitError
from sctlearn.fit.document import check_fits_document, read_fits
from sctlearn.fit.kmp_volume import write_fits
from sctlearn.fit.pipeline import fit_segments, load_segments, parse_models, segment_from_poses
from sctlearn.fit.synthetic import make_segment
from sctlearn.kmp.skill import load_cylinder

REPO = Path(__file__).resolve().parents[2]
PICK = sorted(str(p) for p in (REPO / "demos" / "pick_cup").glob("*.mcap"))
BETA = 0.4


def _check_row(row, seg_poses, folder):
    """The row's cost is eq. 6.3 of the saved tube on the segment's poses."""
    assert row["model"] == "KMP" and row["projection"] == "inside"
    assert row["bic"] is None and row["dofs"] == [3, 3] and row["n_params"] == 29
    model, gc = load_cylinder(folder / row["params"]["file"])
    assert row["params"]["n_reference"] == model.kmp.n_inputs_ == 100
    assert row["params"]["std_threshold"] == pytest.approx(model.std_threshold)
    d = np.linalg.norm(gc.project_positions(seg_poses[:, :3, 3]) - seg_poses[:, :3, 3], axis=1)
    assert row["cost"] == pytest.approx(d.mean() + BETA * gc.volume(), rel=0, abs=1e-12)
    assert row["volume"] == pytest.approx(gc.volume(), rel=1e-12)
    return gc


def test_kmp_row_on_a_synthetic_line(tmp_path):
    seg = make_segment("Line", n_demos=4, n_per_demo=80, random_state=0)
    path = _segments_json(tmp_path, [seg])
    segs = load_segments(path)
    rep = fit_segments(segs, models="Line,Cylinder,KMP", restarts=2, kmp_stem="fits")
    written = write_fits(rep, tmp_path / "fits.json")
    assert [p.name for p in written] == ["fits.json", "fits.seg0.kmp.npz"]
    doc = read_fits(tmp_path / "fits.json")
    s = doc["segments"][0]
    assert [r["model"] for r in s["volumes"]] == sorted(
        ["Cylinder", "KMP"], key=lambda m: next(r["cost"] for r in s["volumes"] if r["model"] == m)
    )
    assert s["suggested"]["volume"] == "Cylinder"  # KMP has no BIC and is never suggested
    row = next(r for r in s["volumes"] if r["model"] == "KMP")
    gc = _check_row(row, segs[0].poses, tmp_path)
    # the directrix follows the true line within a few noise widths (2 mm noise)
    t = seg.truth.get_params()
    a, u = np.asarray(t["point"]), np.asarray(t["direction"])
    rel = gc.centers - a
    off = np.linalg.norm(rel - np.outer(rel @ u, u), axis=1)
    assert off.max() < 0.006
    assert row["params"]["frame"] == "world" and row["params"]["object_class"] is None


@pytest.mark.skipif(not PICK, reason="demos/pick_cup is not present")
def test_kmp_row_on_the_pick_cup_approach(tmp_path):
    from typer.testing import CliRunner

    from sctlearn.cli import app

    segs_json = tmp_path / "segments.json"
    res = CliRunner().invoke(
        app, ["segment", *PICK, "--object", "red_mug$0", "--out", str(segs_json)]
    )
    assert res.exit_code == 0, res.stderr
    segs = load_segments(segs_json)[:1]
    rep = fit_segments(
        segs, models="Cone,KMP", restarts=2, kmp_stem="out", kmp_object_class="red_mug"
    )
    write_fits(rep, tmp_path / "out.json")
    s = read_fits(tmp_path / "out.json")["segments"][0]
    row = next(r for r in s["volumes"] if r["model"] == "KMP")
    assert row["params"] == {
        "file": "out.seg0.kmp.npz",
        "std_threshold": row["params"]["std_threshold"],
        "n_reference": 100,
        "frame": "red_mug$0",
        "object_class": "red_mug",
    }
    gc = _check_row(row, segs[0].poses, tmp_path)
    # six approaches to the mug: the tube holds most of their poses, and its cost is of the
    # order of the Cone's (both are eq. 6.3 at the inside projection)
    inside = gc.contains(segs[0].poses[:, :3, 3]).mean()
    assert inside > 0.8
    cone = next(r for r in s["volumes"] if r["model"] == "Cone")
    assert 0.2 < row["cost"] / cone["cost"] < 5.0
    assert s["suggested"]["volume"] == "Cone"


def test_kmp_needs_segmented_demonstrations(tmp_path):
    seg = make_segment("Line", n_demos=2, n_per_demo=40, random_state=1)
    demos_only = [segment_from_poses(d, i) for i, d in enumerate(seg.demos)]
    rep = fit_segments(demos_only, models="Line,KMP", restarts=1)
    for s in rep.document["segments"]:
        assert (
            s["skipped"] == [{"model": "KMP", "reason": s["skipped"][0]["reason"]}]
            and "segments.json" in s["skipped"][0]["reason"]
        )
    assert rep.kmp_models == {}
    with pytest.raises(FitError, match="every model was skipped: segment 0: KMP: needs"):
        fit_segments(demos_only, models="KMP", restarts=1)
    # one demonstration in a segments.json: fewer than the GMM components
    one = make_segment("Line", n_demos=1, n_per_demo=60, random_state=2)
    rep = fit_segments(load_segments(_segments_json(tmp_path, [one])), models="Line,KMP")
    (reason,) = [r["reason"] for r in rep.document["segments"][0]["skipped"]]
    assert reason.startswith("KMP: 1 demonstration for 2 GMM components")


def test_parse_models_kmp_any_case():
    assert parse_models("plane,kmp,KMP") == ("Plane", "KMP")


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"file": "/abs/x.kmp.npz"}, "params.file: expected a relative"),
        ({"file": "x.npz"}, "params.file"),
        ({"std_threshold": 0}, "params.std_threshold"),
        ({"n_reference": 1.5}, "params.n_reference"),
        ({"frame": None}, "params.frame"),
        ({"object_class": 3}, "params.object_class"),
    ],
)
def test_check_fits_document_checks_kmp_rows(change, fragment):
    params = {
        "file": "fits.seg0.kmp.npz",
        "std_threshold": 2.0,
        "n_reference": 100,
        "frame": "target",
        "object_class": None,
    }
    doc = {
        "segments": [
            {
                "index": 0,
                "n_poses": 10,
                "volumes": [{"model": "KMP", "cost": 0.01, "params": params}],
                "suggested": {"surface": None, "volume": None},
            }
        ]
    }
    check_fits_document(json.loads(json.dumps(doc)))  # the file need not exist
    doc["segments"][0]["volumes"][0]["params"] = {**params, **change}
    with pytest.raises(FitError, match=r"segments\[0\]\.volumes\[0\]\." + fragment.split(":")[0]):
        check_fits_document(doc, "fits.json")


def test_write_fits_is_all_or_nothing(tmp_path, monkeypatch):
    seg = make_segment("Line", n_demos=3, n_per_demo=50, random_state=0)
    rep = fit_segments(load_segments(_segments_json(tmp_path, [seg])), models="KMP")
    import sctlearn.kmp.io as kio

    def broken(path, model):
        with kio.atomic_path(path) as tmp:
            Path(tmp).write_bytes(b"partial")
            raise OSError("disk full")

    monkeypatch.setattr(kio, "save_model", broken)
    with pytest.raises(OSError, match="disk full"):
        write_fits(rep, tmp_path / "fits.json")
    assert not (tmp_path / "fits.json").exists()
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["demo0.csv", "demo1.csv", "demo2.csv", "segments.json"]


def test_fit_cli_kmp_writes_the_model_beside_fits(tmp_path):
    from cli_checks import one_error
    from typer.testing import CliRunner

    from sctlearn.cli import app

    runner = CliRunner()
    seg = make_segment("Line", n_demos=3, n_per_demo=50, random_state=0)
    path = _segments_json(tmp_path, [seg])
    out = tmp_path / "out" / "run.json"
    out.parent.mkdir()
    args = ["fit", str(path), "--models", "Line,KMP", "-M", "2", "--out", str(out)]
    res = runner.invoke(app, [*args, "--object-class", "drawer"])
    assert res.exit_code == 0, res.stderr
    model_file = out.parent / "run.seg0.kmp.npz"
    assert model_file.is_file() and str(model_file) in res.stdout
    assert "KMP" in res.stdout and "—" in res.stdout  # no BIC in the table
    row = next(r for r in read_fits(out)["segments"][0]["volumes"] if r["model"] == "KMP")
    assert row["params"]["file"] == "run.seg0.kmp.npz"
    assert row["params"]["object_class"] == "drawer"
    _check_row(row, load_segments(path)[0].poses, out.parent)
    one_error(
        runner.invoke(app, ["fit", str(path), "--models", "KMP", "--json"]),
        "--models KMP writes a .kmp.npz beside the fits: give --out FILE",
    )
