"""Every bad input of the fitter through ``sctlearn fit``: skipped models with their reason in
the text and JSON output, or one ``error:`` line (exit 2, no traceback). Library-level tests
of the same inputs are in ``test_fit_core.py``."""

from __future__ import annotations

import json

import pytest
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn.cli import app

runner = CliRunner()


def _table(tmp_path, name, rows):
    f = tmp_path / name
    f.write_text("t x y z\n" + "".join(f"{0.1 * i:g} {x} {y} {z}\n" for i, (x, y, z) in rows))
    return f


def _fit(path, tmp_path, *args):
    return runner.invoke(
        app, ["fit", str(path), "--restarts", "1", "--out", str(tmp_path / "f.json"), *args]
    )


def _skipped(tmp_path) -> dict[str, str]:
    doc = json.loads((tmp_path / "f.json").read_text())
    return {s["model"]: s["reason"] for s in doc["segments"][0]["skipped"]}


def test_fit_cli_too_few_points_skips_with_reason(tmp_path):
    f = _table(tmp_path, "two.txt", enumerate([(0, 0, 0), (0.1, 0, 0)]))
    res = _fit(f, tmp_path)
    assert res.exit_code == 0, res.stderr
    assert "skipped Plane: needs at least 3 poses, the segment has 2" in res.stdout
    assert "skipped Cone: needs at least 3 poses, the segment has 2" in res.stdout
    assert _skipped(tmp_path)["Plane"] == "Plane: needs at least 3 poses, the segment has 2"


def test_fit_cli_every_model_skipped_is_an_error_with_the_reasons(tmp_path):
    f = _table(tmp_path, "same.txt", enumerate([(0.1, 0.2, 0.3)] * 8))
    res = _fit(f, tmp_path, "--models", "Line,Plane,Cone")
    line = one_error(res, "every model was skipped")
    assert "LinAlgError" not in res.output and "Traceback" not in res.output
    for name in ("Line", "Plane", "Cone"):
        assert f"{name}: all 8 poses are at the same position" in line
    assert not (tmp_path / "f.json").exists()


def test_fit_cli_json_without_out_prints_the_document(tmp_path):
    f = _table(
        tmp_path, "line.txt", enumerate([(0.05 * i, 0.001 * (i % 2), 0.0) for i in range(8)])
    )
    res = runner.invoke(app, ["fit", str(f), "--restarts", "1", "--models", "Line", "--json"])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["segments"][0]["suggested"]["surface"] == "Line"
    assert doc["settings"]["suggestion"] == "bic+nested"
    one_error(runner.invoke(app, ["fit", str(f), "--restarts", "1"]), "give --out FILE")


def test_fit_cli_progress_lines_outside_a_terminal_and_files_named(tmp_path):
    f = _table(
        tmp_path, "line.txt", enumerate([(0.05 * i, 0.001 * (i % 2), 0.0) for i in range(8)])
    )
    res = _fit(f, tmp_path, "--models", "Line,Plane")
    assert res.exit_code == 0, res.stderr
    assert "fitting 2 models to 1 segment" in res.stderr
    assert "fitted 2/2: segment 0 Plane" in res.stderr  # the last line is always shown
    assert f"wrote {tmp_path / 'f.json'}" in res.stdout
    quiet = _fit(f, tmp_path, "--models", "Line", "--quiet")
    assert quiet.exit_code == 0 and "fitted" not in quiet.stderr


def test_fit_cli_model_typo_did_you_mean(tmp_path):
    f = _table(tmp_path, "line.txt", enumerate([(0.05 * i, 0.0, 0.0) for i in range(8)]))
    one_error(_fit(f, tmp_path, "--models", "Prismatc"), "did you mean 'Prismatic'?")


def test_fit_cli_collinear_points_plane_skipped(tmp_path):
    f = _table(tmp_path, "col.txt", enumerate([(0.05 * i, 0.0, 0.0) for i in range(8)]))
    res = _fit(f, tmp_path, "--models", "Line,Plane,ArcCircle")
    assert res.exit_code == 0, res.stderr
    assert "skipped Plane: the 8 positions are collinear; a Plane through them" in res.stdout
    assert "an ArcCircle through them" in res.stdout
    doc = json.loads((tmp_path / "f.json").read_text())
    assert [s["model"] for s in doc["segments"][0]["surfaces"]] == ["Line"]


def test_fit_cli_nan_in_input(tmp_path):
    f = tmp_path / "nan.txt"
    f.write_text("t x y z\n0 0 0 0\n0.1 nan 0 0\n0.2 0.2 0 0\n")
    one_error(_fit(f, tmp_path), "nan.txt: NaN or inf in pose at t=0.1")
    assert not (tmp_path / "f.json").exists()


def test_fit_cli_unknown_model_lists_valid(tmp_path):
    f = _table(tmp_path, "a.txt", enumerate([(0.05 * i, 0.01 * i * i, 0.0) for i in range(8)]))
    line = one_error(_fit(f, tmp_path, "--models", "Plane,Cube"), "unknown constraint model 'Cube'")
    assert "valid: ArcCircle," in line and "Prismatic" in line
    one_error(_fit(f, tmp_path, "--models", "Sphere"), "Sphere cannot be fitted (fittable: Plane,")


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("{not json", "segs.json"),
        ('{"segments": []}', "segs.json"),
    ],
)
def test_fit_cli_bad_segments_file(tmp_path, content, fragment):
    f = tmp_path / "segs.json"
    f.write_text(content)
    one_error(_fit(f, tmp_path), fragment)


def test_fit_cli_bad_resampling_rate(repo_dir, tmp_path):
    """``--rate 0`` used to be dropped silently (0 compared equal to False)."""
    mcap = repo_dir / "demos" / "open_drawer" / "open_drawer_00.mcap"
    one_error(_fit(mcap, tmp_path, "--rate", "0"), "resample: rate must be positive, got 0")


def test_fit_cli_object_frame_for_a_recording_and_not_for_segments_json(tmp_path):
    from pathlib import Path

    demo = Path(__file__).resolve().parents[2] / "demos" / "open_drawer" / "open_drawer_00.mcap"
    args = ["fit", str(demo), "--restarts", "1", "--models", "Line", "--json"]
    world = json.loads(runner.invoke(app, args).stdout)
    res = runner.invoke(app, [*args, "--object", "drawer_handle$0"])
    assert res.exit_code == 0, res.stderr
    obj = json.loads(res.stdout)
    p_w = world["segments"][0]["surfaces"][0]["params"]["point"]
    p_o = obj["segments"][0]["surfaces"][0]["params"]["point"]
    assert obj["segments"][0]["n_poses"] == world["segments"][0]["n_poses"]
    assert max(abs(a - b) for a, b in zip(p_w, p_o, strict=True)) > 0.05  # another frame
    seg = tmp_path / "segments.json"
    seg.write_text("{}")
    one_error(
        runner.invoke(app, ["fit", str(seg), "--json", "--object", "drawer_handle$0"]),
        "a segments file carries its own frame",
    )
