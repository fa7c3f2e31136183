"""The bundled sample regenerates to the same decoded content (never compared by bytes).

Floats written by the generator may differ in the last bit between CPUs and library builds
(an AMD EPYC gave 40 of 1705 messages one ulp apart), so the check decodes both files and
compares numbers with the tolerances of ``conftest.py`` (poses 1e-9 m, wrench 1e-6 N).
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from demo_checks import POSE_ATOL, WRENCH_ATOL, assert_demos_close

from sctlearn.io import load_demonstration
from sctlearn.io.inspect import inspect_recording


def _make_sample_module(repo_dir):
    spec = importlib.util.spec_from_file_location(
        "make_sample", repo_dir / "demos" / "samples" / "make_sample.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_io_bundled_sample_is_reproducible(repo_dir, tmp_path):
    out = _make_sample_module(repo_dir).main(str(tmp_path / "again.mcap"))
    bundled = repo_dir / "demos" / "samples" / "drawer_demo.mcap"
    # same topics, schemas and message counts
    topics = [(t["name"], t["schema"], t["count"]) for t in inspect_recording(out)["topics"]]
    assert topics == [
        (t["name"], t["schema"], t["count"]) for t in inspect_recording(bundled)["topics"]
    ]
    assert_demos_close(load_demonstration(out), load_demonstration(bundled))


def test_io_demo_comparison_tolerates_last_bit_but_not_more(repo_dir):
    """The comparison accepts a one-ulp change (another CPU) and rejects a real change."""
    from dataclasses import replace

    d = load_demonstration(repo_dir / "demos" / "samples" / "drawer_demo.mcap")
    ulp = replace(
        d,
        poses=np.nextafter(d.poses, np.inf) * (d.poses != 0) + d.poses * (d.poses == 0),
        wrench=np.nextafter(d.wrench, np.inf),
    )
    assert d.poses.tobytes() != ulp.poses.tobytes()  # really different bytes
    assert_demos_close(d, ulp)
    moved = d.poses.copy()
    moved[10, 0, 3] += 10 * POSE_ATOL
    with pytest.raises(AssertionError):
        assert_demos_close(d, replace(d, poses=moved))
    pushed = d.wrench.copy()
    pushed[3, 2] += 10 * WRENCH_ATOL
    with pytest.raises(AssertionError):
        assert_demos_close(d, replace(d, wrench=pushed))


#: A recording integrates ~15 s of simulated dynamics: last-bit differences between CPUs
#: may grow along the way, so the recorded demos are compared more loosely than a file that
#: is written directly (still far below the 0.3 mm tracking noise of the demos).
RECORD_POSE_ATOL = 1e-6  # m
RECORD_WRENCH_ATOL = 1e-3  # N


@pytest.mark.slow
@pytest.mark.parametrize("task", ["open_drawer", "open_cabinet", "pick_cup", "pour"])
def test_io_record_reproduces_the_bundled_demos(repo_dir, tmp_path, task):
    """``sctlearn record --task T --demos 6 --seed 0`` gives the bundled ``demos/T`` back,
    by decoded values (poses 1e-6 m, wrench 1e-3 N), never by bytes."""
    from sctlearn.sim.demonstrator import record_demonstrations

    record_demonstrations(task, 6, 0, tmp_path)
    for k in range(6):
        name = f"{task}_{k:02d}.mcap"
        a = load_demonstration(tmp_path / name)
        b = load_demonstration(repo_dir / "demos" / task / name)
        assert a.n == b.n, name
        np.testing.assert_allclose(a.t, b.t, rtol=0, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(a.poses, b.poses, rtol=0, atol=RECORD_POSE_ATOL, err_msg=name)
        np.testing.assert_allclose(
            a.wrench, b.wrench, rtol=0, atol=RECORD_WRENCH_ATOL, err_msg=name
        )
        assert sorted(a.objects) == sorted(b.objects)
        for obj in a.objects:
            np.testing.assert_allclose(
                a.objects[obj], b.objects[obj], rtol=0, atol=RECORD_POSE_ATOL, err_msg=name
            )
