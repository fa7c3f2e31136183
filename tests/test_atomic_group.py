"""All-or-nothing output of several files (io.atomic.output_group), including after a kill."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from sctlearn.io import atomic
from sctlearn.io.atomic import output_group, recover_outputs, write_text


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_group_replaces_all_files_together(tmp_path):
    a, b = tmp_path / "x.json", tmp_path / "sub" / "x.png"
    write_text(a, "old a")
    with output_group():
        write_text(a, "new a")
        write_text(b, "new b")
        assert a.read_text() == "old a" and not b.exists()  # nothing replaced before the end
    assert a.read_text() == "new a" and b.read_text() == "new b"
    assert not [f for f in tmp_path.rglob(".*") if f.is_file()]


def test_group_error_keeps_the_old_set(tmp_path):
    a, b = tmp_path / "x.json", tmp_path / "x.png"
    write_text(a, "old a")
    write_text(b, "old b")
    with pytest.raises(RuntimeError), output_group():
        write_text(a, "new a")
        raise RuntimeError("the plot failed")
    assert a.read_text() == "old a" and b.read_text() == "old b"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["x.json", "x.png"]


def test_recover_rolls_an_interrupted_commit_forward(tmp_path):
    """A journal left by a dead process means its renames had begun: finish them."""
    pid = _dead_pid()
    a, b = tmp_path / "x.json", tmp_path / "x.png"
    write_text(a, "new a")  # already renamed before the kill
    write_text(b, "old b")
    tb = tmp_path / f".x.png.{pid}.abcdefgh.tmp"
    tb.write_text("new b")
    (tmp_path / f".sctlearn-commit.{pid}.json").write_text(
        json.dumps([[str(tmp_path / f".x.json.{pid}.zzzzzzzz.tmp"), str(a)], [str(tb), str(b)]])
    )
    recover_outputs(tmp_path)
    assert a.read_text() == "new a" and b.read_text() == "new b"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["x.json", "x.png"]


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    pid = _dead_pid()
    stale = tmp_path / f".x.png.{pid}.k3j4h5g6.tmp"
    stale.write_text("half")
    live = tmp_path / f".y.png.{os.getpid()}.k3j4h5g6.tmp"
    live.write_text("being written")
    write_text(tmp_path / "z.txt", "z")
    assert not stale.exists() and live.exists()


_WRITER = textwrap.dedent(
    """
    import importlib.util, sys, time
    # load the module alone (stdlib only), so the writer starts fast
    spec = importlib.util.spec_from_file_location("atomic", sys.argv[3])
    atomic = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(atomic)
    output_group, write_text = atomic.output_group, atomic.write_text
    folder, tag = sys.argv[1], sys.argv[2]
    print("ready", flush=True)
    with output_group():
        for name in ("a.json", "b.png", "c.glb"):
            write_text(f"{folder}/{name}", tag * 200000)
            time.sleep(0.02)
    """
)


def test_kill_at_random_moments_leaves_old_or_new_set(tmp_path):
    """SIGKILL a writer of three files at random moments: afterwards (and after the next
    write into the folder) the folder holds all-old or all-new content, never a mix."""
    rng = np.random.default_rng(7)
    script = tmp_path / "writer.py"
    script.write_text(_WRITER)
    out = tmp_path / "out"
    out.mkdir()
    for name in ("a.json", "b.png", "c.glb"):
        (out / name).write_text("0" * 200000)
    outcomes = {"old": 0, "new": 0}
    for k in range(60):
        if k >= 10 and outcomes["old"] and outcomes["new"]:
            break
        tag = str(k % 9 + 1)
        proc = subprocess.Popen(
            [sys.executable, str(script), str(out), tag, atomic.__file__],
            stdout=subprocess.PIPE,
            text=True,
        )
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(float(rng.uniform(0.0, 0.15)))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        recover_outputs(out)
        contents = {(out / n).read_text()[:1] for n in ("a.json", "b.png", "c.glb")}
        assert len(contents) == 1, f"run {k}: a mix of old and new files"
        outcomes["new" if contents == {tag} else "old"] += 1
        (out / "a.json").read_text()  # every file whole
        assert all(len((out / n).read_text()) == 200000 for n in ("a.json", "b.png", "c.glb"))
        assert not [f for f in out.iterdir() if f.name.startswith(".")], "temporaries left"
    assert outcomes["old"] and outcomes["new"], outcomes  # the kills landed on both sides
