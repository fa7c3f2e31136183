"""Every bad input of segmentation through ``sctlearn segment``: one ``error:`` line (exit 2, no
traceback) or a ``warning:`` line naming the demo. Library-level tests of the same inputs are
in ``test_segment_inputs.py``."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from cli_checks import one_error
from segment_generator import drawer_task, make_demos, random_task
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.io.mcap_write import write_demonstration

runner = CliRunner()


def warning_lines(res) -> list[str]:
    assert res.exit_code == 0, res.stderr
    assert "error:" not in res.stderr and "Traceback" not in res.output
    return [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Four drawer demos (poses in 'world'), one unrelated demo, one with its poses in
    'base', one without wrench and one too short, as MCAP files."""
    d = tmp_path_factory.mktemp("bad_segment")
    drawer = make_demos(drawer_task(), 4, np.random.default_rng(7))
    other = make_demos(random_task(np.random.default_rng(3)), 1, np.random.default_rng(4))
    out = {
        "good": [
            write_demonstration(x, d / f"drawer_{i}.mcap") for i, x in enumerate(drawer.demos)
        ],
        "unrelated": write_demonstration(
            replace(other.demos[0], frame="drawer"), d / "unrelated.mcap"
        ),
        "base": write_demonstration(drawer.demos[0], d / "base.mcap", world_frame="base"),
        "bare": write_demonstration(replace(drawer.demos[1], wrench=None), d / "bare.mcap"),
        "short": write_demonstration(drawer.demos[2].slice(0, 80), d / "short.mcap"),
    }
    return out


def test_segment_cli_bad_contact_without_wrench(files):
    line = one_error(
        runner.invoke(
            app,
            ["segment", *map(str, files["good"][:2]), str(files["bare"]), "--method", "contact"],
        ),
        "--method: contact needs a wrench (force/torque) in every demonstration; none in: demo 2",
    )
    assert "bare.mcap" in line and "drawer_0" not in line


def test_segment_cli_auto_without_some_wrench_warns(files):
    res = runner.invoke(app, ["segment", *map(str, files["good"][:2]), str(files["bare"])])
    assert any(
        "contact candidates skipped: no wrench in demo 2" in w and "bare.mcap" in w
        for w in warning_lines(res)
    )


def test_segment_cli_unrelated_demo_warns_and_names_it(files):
    res = runner.invoke(
        app, ["segment", *map(str, files["good"]), str(files["unrelated"]), "--json"]
    )
    ws = warning_lines(res)
    assert any("demo 4" in w and "unrelated.mcap" in w and "looks unrelated" in w for w in ws), ws
    assert json.loads(res.stdout)["alignment"]["outliers"] == [4]


def test_segment_cli_single_demo_warns(files):
    res = runner.invoke(app, ["segment", str(files["good"][0]), "--json"])
    assert any("only one demonstration: consensus is off" in w for w in warning_lines(res))
    assert len(json.loads(res.stdout)["demos"]) == 1


def test_segment_cli_bad_too_short(files):
    line = one_error(
        runner.invoke(app, ["segment", *map(str, files["good"][:2]), str(files["short"])]),
        "demonstrations shorter than two minimum segment lengths (2 x 0.5 s)",
    )
    assert "short.mcap" in line and "drawer_0" not in line


def test_segment_cli_bad_different_frames(files):
    line = one_error(
        runner.invoke(app, ["segment", *map(str, files["good"][:2]), str(files["base"])]),
        "demonstrations are in different frames",
    )
    assert "base.mcap) in 'base'" in line and "--object" in line


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--min-length", "0"], "min_length must be positive"),
        (["--window", "-1"], "window must be positive"),
        (["--method", "magic"], "--method must be one of"),
        (["--min-turn", "-5"], "min_turn_deg (--min-turn) must be in (0, 180) degrees, got -5"),
        (["--force-on", "5", "--force-off", "10"], "off (10.0) must not exceed on (5.0)"),
    ],
)
def test_segment_cli_bad_options(files, args, fragment):
    one_error(runner.invoke(app, ["segment", *map(str, files["good"][:2]), *args]), fragment)


def test_segment_cli_bad_plot_format_fails_before_the_work(files, tmp_path):
    out = tmp_path / "s.json"
    line = one_error(
        runner.invoke(
            app,
            ["segment", *map(str, files["good"][:2]), "--plot", "seg.xyz", "--out", str(out)],
        ),
        "seg.xyz: unsupported image format '.xyz' (use one of ",
    )
    assert ".png" in line and ".svg" in line
    assert not out.exists()


def test_segment_cli_document_elsewhere_reloads_from_any_directory(files, tmp_path, monkeypatch):
    """Relative demo paths are written relative to the document, so ``fit`` (or any reader)
    finds the demos whether it runs in the segmenting directory or next to the document."""
    from sctlearn.segment.document import read_segments

    work = files["good"][0].parent
    monkeypatch.chdir(work)
    out = tmp_path / "deep" / "segments.json"
    names = [p.name for p in files["good"][:2]]
    res = runner.invoke(app, ["segment", *names, "--out", str(out), "--json"])
    assert res.exit_code == 0, res.stderr
    rec_paths = [d["path"] for d in json.loads(out.read_text())["demos"]]
    assert [d["path"] for d in json.loads(res.stdout)["demos"]] == rec_paths  # same document
    assert all(
        not p.startswith("/") and p.endswith(n) for p, n in zip(rec_paths, names, strict=True)
    )
    for cwd in (work, out.parent, tmp_path):
        monkeypatch.chdir(cwd)
        assert [d.n for d in read_segments(out).demos] == [
            d["n_poses"] for d in json.loads(out.read_text())["demos"]
        ]


def test_segment_cli_same_demo_twice_warns_and_flags_no_outlier(files):
    """Two identical demos made the typical DTW cost 0, so the third (related) demo was
    reported as unrelated with a ratio of ~1e11; now the duplicate is named instead."""
    g = [str(p) for p in files["good"]]
    res = runner.invoke(app, ["segment", g[0], g[0], g[1], "--json"])
    ws = warning_lines(res)
    assert any("demo 1" in w and "aligns exactly onto demo 0" in w for w in ws), ws
    assert not any("looks unrelated" in w for w in ws), ws
    assert json.loads(res.stdout)["alignment"]["outliers"] == []
    # a genuinely unrelated demo is still named beside a duplicate pair
    res = runner.invoke(app, ["segment", g[0], g[0], g[1], g[2], str(files["unrelated"])])
    assert any("unrelated.mcap" in w and "looks unrelated" in w for w in warning_lines(res))
