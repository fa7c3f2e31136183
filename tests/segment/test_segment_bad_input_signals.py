"""Bad signal inputs: a constant or zero wrench (warning naming the demo; its contact signals
off, the other demos keep theirs), demos of different tasks mixed (the outlier warning names
them), and a ``--method`` whose signal the demos lack (a named one-line error)."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from cli_checks import one_error
from segment_generator import drawer_task, make_demos, random_task
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.errors import DataWarning, SegmentationError, UninformativeWrenchWarning
from sctlearn.io.demonstration import Provenance
from sctlearn.io.mcap_write import write_demonstration
from sctlearn.segment.pipeline import segment_demonstrations

runner = CliRunner()


def _named(demos):
    return [
        replace(d, source=Provenance(path=f"demo{i}.mcap", time_base="file"))
        for i, d in enumerate(demos)
    ]


@pytest.fixture(scope="module")
def drawer():
    return make_demos(drawer_task(), 5, np.random.default_rng(7))


@pytest.mark.parametrize(
    ("kind", "wrench", "reason"),
    [
        ("zero", lambda w: np.zeros_like(w), "all zero"),
        ("constant", lambda w: np.tile(w[:1], (w.shape[0], 1)), "constant"),
    ],
)
def test_uninformative_wrench_warns_and_turns_contact_off(drawer, kind, wrench, reason):
    demos = _named(drawer.demos)
    demos[2] = replace(demos[2], wrench=wrench(demos[2].wrench))
    with pytest.warns(UninformativeWrenchWarning) as rec:
        doc = segment_demonstrations(demos, method="auto", explain=True)
    msgs = [str(w.message) for w in rec if issubclass(w.category, UninformativeWrenchWarning)]
    assert any(
        "demo 2 (demo2.mcap)" in m and reason in m and "contact signals are off" in m for m in msgs
    ), msgs
    assert "demo1.mcap" not in " ".join(msgs)
    ex = doc.explanation["demos"][2]
    assert "contact" not in ex["signals"] and ex["signals_off"] == reason
    assert all(c["signal"] not in ("contact_on", "contact_off") for c in ex["candidates"])
    # the other four demos still give the contact edge; demo 2's sample comes from the
    # alignment, close to its true push-down start
    on = [b for b in doc.boundaries if b.signal == "contact_on"]
    assert len(on) == 1 and len(on[0].members) == 4
    assert {m["demo"] for m in on[0].members} == {0, 1, 3, 4}
    t_true = drawer.boundaries[2][1]
    assert abs(on[0].times[2] - t_true) <= 0.05 * demos[2].duration


def test_contact_method_on_constant_wrench_everywhere_is_named(drawer):
    demos = [replace(d, wrench=np.zeros_like(d.wrench)) for d in _named(drawer.demos)]
    with pytest.raises(SegmentationError, match="wrench is zero or constant in every"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataWarning)
            segment_demonstrations(demos, method="contact")
    with pytest.raises(SegmentationError, match="contact_change finds nothing: the wrench is zero"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataWarning)
            segment_demonstrations(demos, method="contact_change")


def test_orientation_method_without_orientations_is_named(drawer):
    demos = [replace(d, has_orientation=False) for d in _named(drawer.demos)]
    with pytest.raises(SegmentationError, match="method: orientation needs orientations"):
        segment_demonstrations(demos, method="orientation")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad_signals")
    drawer = make_demos(drawer_task(), 4, np.random.default_rng(7))
    other = make_demos(random_task(np.random.default_rng(3)), 1, np.random.default_rng(4))
    return {
        "good": [
            write_demonstration(x, d / f"drawer_{i}.mcap") for i, x in enumerate(drawer.demos)
        ],
        "zero": write_demonstration(
            replace(drawer.demos[1], wrench=np.zeros_like(drawer.demos[1].wrench)),
            d / "zero_wrench.mcap",
        ),
        "other": write_demonstration(other.demos[0], d / "other_task.mcap"),
    }


def test_cli_events_method_without_gripper_is_named(files):
    line = one_error(
        runner.invoke(app, ["segment", *map(str, files["good"]), "--method", "events"]),
        "method: events needs a gripper that opens or closes, or trigger presses",
    )
    assert "drawer_0.mcap" in line


def test_cli_zero_wrench_warns_naming_the_demo(files):
    res = runner.invoke(app, ["segment", *map(str, files["good"][:3]), str(files["zero"])])
    assert res.exit_code == 0, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert any("zero_wrench.mcap" in ln and "contact signals are off" in ln for ln in lines)
    assert not res.stderr.startswith("\n")


def test_cli_mixed_tasks_outlier_named(files):
    res = runner.invoke(app, ["segment", *map(str, files["good"]), str(files["other"])])
    assert res.exit_code == 0, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert any("other_task.mcap" in ln and "looks unrelated" in ln for ln in lines), lines
    assert not any("drawer_" in ln and "looks unrelated" in ln for ln in lines)


def test_cli_error_has_no_blank_line_before_it(files):
    res = runner.invoke(
        app, ["segment", str(files["good"][0]), str(files["good"][1]), "--method", "nope"]
    )
    assert res.exit_code == 2
    assert res.stderr.splitlines()[0].startswith("error:"), repr(res.stderr)
