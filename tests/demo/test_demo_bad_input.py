"""Bad input of ``sctlearn demo``: one ``error:`` line, nothing touched."""

from __future__ import annotations

import json

import pytest
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.demo import DEMO_TASKS, MARKER, parse_tasks, run_demo
from sctlearn.demo import stages as demo_stages
from sctlearn.errors import ArgumentError, InputFileError

runner = CliRunner()


def _tree(folder):
    return sorted(
        (str(p.relative_to(folder)), p.read_bytes() if p.is_file() else b"")
        for p in folder.rglob("*")
    )


def test_unknown_task_lists_the_valid_ones(tmp_path):
    res = runner.invoke(app, ["demo", "open-fridge", "--out", str(tmp_path / "r")])
    line = one_error(res, "unknown task 'open-fridge'")
    for name in DEMO_TASKS:
        assert name in line
    assert not (tmp_path / "r").exists()


def test_task_names_accept_underscores_and_all():
    assert [t.name for t in parse_tasks(["open_drawer", "pour", "pour"])] == [
        "open-drawer",
        "pour",
    ]
    assert [t.name for t in parse_tasks("all")] == list(DEMO_TASKS)
    with pytest.raises(ArgumentError, match="valid: open-drawer, open-cabinet, pick-cup, pour"):
        parse_tasks([])


def test_out_non_empty_foreign_folder_is_refused_untouched(tmp_path):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("precious")
    (out / "figs").mkdir()
    (out / "figs" / "a.png").write_bytes(b"\x89PNG")
    before = _tree(out)
    res = runner.invoke(app, ["demo", "open-drawer", "--out", str(out)])
    line = one_error(res, "is not a previous 'sctlearn demo' report")
    assert "refusing to touch it" in line
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["thesis"]  # no temp folder left


def test_out_is_a_file_is_refused(tmp_path):
    out = tmp_path / "report"
    out.write_text("not a folder")
    res = runner.invoke(app, ["demo", "pour", "--out", str(out)])
    one_error(res, "exists and is not a folder")
    assert out.read_text() == "not a folder"


@pytest.mark.parametrize(
    ("args", "fragment"),
    [(["--trials", "0"], "--trials: need at least 1 trial"), (["--jobs", "0"], "--jobs: must be")],
)
def test_bad_counts(tmp_path, args, fragment):
    res = runner.invoke(app, ["demo", "pour", "--out", str(tmp_path / "r"), *args])
    one_error(res, fragment)
    assert not (tmp_path / "r").exists()


def test_missing_recordings_folder(tmp_path):
    own = demo_stages.DemoTask("mine", tmp_path / "nothing", "thing$0", "pick")
    with pytest.raises(InputFileError, match="demonstrations folder of task 'mine' missing"):
        run_demo([own], out=tmp_path / "r")
    assert not (tmp_path / "r").exists()


def _previous_report(out):
    out.mkdir()
    (out / MARKER).write_text(json.dumps({"tool": "sctlearn demo"}))
    (out / "index.html").write_text("<html>previous</html>")
    return _tree(out)


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def test_ctrl_c_exits_130_and_keeps_the_previous_report(tmp_path, monkeypatch):
    out = tmp_path / "report"
    before = _previous_report(out)
    monkeypatch.setattr(demo_stages, "segment", _interrupt)  # Ctrl-C during the second stage
    res = runner.invoke(app, ["demo", "open-drawer", "--out", str(out)])
    assert res.exit_code == 130
    assert "Traceback" not in res.stderr
    assert [ln for ln in res.stderr.splitlines() if ln.startswith("error:")] == [
        "error: interrupted"
    ]
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]  # partial report removed


def test_ctrl_c_on_a_first_run_leaves_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(demo_stages, "ingest", _interrupt)
    with pytest.raises(KeyboardInterrupt):
        run_demo("pour", out=tmp_path / "report")
    assert list(tmp_path.iterdir()) == []


def test_an_error_mid_run_keeps_the_previous_report(tmp_path, monkeypatch):
    out = tmp_path / "report"
    before = _previous_report(out)

    def broken(*args, **kwargs):
        raise ArgumentError("segmentation failed on purpose")

    monkeypatch.setattr(demo_stages, "segment", broken)
    res = runner.invoke(app, ["demo", "pour", "--out", str(out)])
    one_error(res, "segmentation failed on purpose")
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_sigint_while_workers_fit_exits_130_and_stops_them(tmp_path):
    """A real SIGINT to the command while the worker processes run the fit: exit 130, the
    workers are gone, no report and no temporary folder left."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import psutil

    out = tmp_path / "report"
    cmd = [sys.executable, "-c", "from sctlearn.cli import main; main()"]
    cmd += ["demo", "open-drawer", "--out", str(out), "--jobs", "2"]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        # a shell's background job ignores SIGINT, and a child would inherit that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )

    def workers():
        kids = psutil.Process(proc.pid).children(recursive=True)
        return [p for p in kids if any("popen_loky" in a for a in p.cmdline())]

    try:
        for line in proc.stderr:  # the fit is queued on the workers right after segmenting
            if line.startswith("open-drawer") and " segment " in line:
                break
        deadline = time.monotonic() + 120
        while len(workers()) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        busy = workers()
        assert len(busy) == 2, "the two worker processes did not start"
        os.kill(proc.pid, signal.SIGINT)
        rest = proc.stderr.read()
        assert proc.wait(timeout=120) == 130, rest
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "error: interrupted" in rest and "Traceback" not in rest
    gone, alive = psutil.wait_procs(busy, timeout=30)
    assert alive == []
    assert list(tmp_path.iterdir()) == []
