"""Killing a writing command at random moments leaves the old set of output files or the new
one, never a mix and never a stray temporary (after the next write into the folder)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
DEMOS = sorted((REPO / "demos" / "open_drawer").glob("*.mcap"))


def _segment(out: Path, demos: list[Path]) -> list[str]:
    return [
        sys.executable,
        "-m",
        "sctlearn",
        "segment",
        *map(str, demos),
        "--object",
        "drawer_handle$0",
        "--out",
        str(out / "segs.json"),
        "--plot",
        str(out / "segs.png"),
    ]


def _snapshot(out: Path) -> tuple[bytes, bytes]:
    return (out / "segs.json").read_bytes(), (out / "segs.png").read_bytes()


@pytest.mark.slow
def test_killed_segment_keeps_old_or_new_outputs(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    runs = {"A": DEMOS[:2], "B": DEMOS[2:5]}
    ref = {}
    for name, demos in runs.items():  # the two complete outputs, made on this machine
        subprocess.run(_segment(out, demos), check=True, capture_output=True)
        ref[name] = _snapshot(out)
    start = time.monotonic()
    subprocess.run(_segment(out, runs["A"]), check=True, capture_output=True)
    t_full = time.monotonic() - start
    rng = np.random.default_rng(3)
    seen = set()
    for k in range(8):
        name = "B" if k % 2 == 0 else "A"
        proc = subprocess.Popen(_segment(out, runs[name]), stderr=subprocess.DEVNULL)
        time.sleep(float(rng.uniform(0.3, 1.1)) * t_full)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        # the next write into the folder finishes or removes what the killed run left
        subprocess.run(
            [sys.executable, "-m", "sctlearn", "schema", "--output", str(out / "x.json")],
            check=True,
            capture_output=True,
        )
        snap = _snapshot(out)
        assert snap in ref.values(), f"kill {k}: a mix of two runs' files"
        seen.add(snap == ref[name])  # True: the killed run had finished
        left = [f.name for f in out.iterdir() if f.name.startswith(".")]
        assert not left, f"kill {k}: temporaries left: {left}"
