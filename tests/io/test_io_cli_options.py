"""The shared input options of sctlearn/cli/_io_options.py work in any typer command."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from typer.testing import CliRunner

from sctlearn.cli import _io_options as io_opt
from sctlearn.io import load_demonstrations


def _app() -> typer.Typer:
    app = typer.Typer()

    @app.command()
    def show(
        files: Annotated[list[Path], typer.Argument()],
        pose_topic: io_opt.PoseTopic = None,
        wrench_topic: io_opt.WrenchTopic = None,
        trigger_topic: io_opt.TriggerTopic = None,
        gripper_topic: io_opt.GripperTopic = None,
        frame: io_opt.Frame = None,
        objects: io_opt.Objects = None,
        time_base: io_opt.TimeBase = "header",
        rate: io_opt.Rate = None,
        columns: io_opt.Columns = None,
        format: io_opt.Format = None,  # noqa: A002
        allow_truncated: io_opt.AllowTruncated = False,
    ) -> None:
        kw = io_opt.load_kwargs(
            pose_topic=pose_topic,
            wrench_topic=wrench_topic,
            trigger_topic=trigger_topic,
            gripper_topic=gripper_topic,
            frame=frame,
            objects=objects,
            time_base=time_base,
            rate=rate,
            columns=columns,
            format=format,
            allow_truncated=allow_truncated,
        )
        demos = load_demonstrations(files, **kw)
        typer.echo(
            json.dumps(
                {"kw": kw, "n": [d.n for d in demos], "objects": [sorted(d.objects) for d in demos]}
            )
        )

    @app.command()
    def other() -> None:  # a second command so typer keeps sub-command names
        pass

    return app


def test_io_options_reusable(repo_dir, tmp_path):
    sample = repo_dir / "demos" / "samples" / "drawer_demo.mcap"
    res = CliRunner().invoke(
        _app(),
        [
            "show",
            str(sample),
            "--pose-topic",
            "/ee_pose",
            "--object",
            "drawer_handle",
            "--time-base",
            "log",
            "--rate",
            "25",
        ],
    )
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["kw"]["objects"] == ["drawer_handle"] and out["kw"]["time_base"] == "log"
    assert out["n"] == [213] and out["objects"] == [["drawer_handle"]]  # 0..8.48 s at 25 Hz
    table = tmp_path / "t.txt"
    table.write_text("0 0 0\n1 0 0\n2 0 0\n")
    res = CliRunner().invoke(_app(), ["show", str(table), "--columns", "x y z", "--rate", "2"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["n"] == [3]


def test_io_key_option_chooses_the_npz_array(tmp_path):
    """A .npz with two 2-D float arrays needs the array's name: --key on the command line,
    ``key=`` in the library; without it the error names the flag and the candidates."""
    import numpy as np
    from cli_checks import one_error

    from sctlearn.cli import app
    from sctlearn.io import load_demonstration

    f = tmp_path / "two.npz"
    np.savez(f, a=np.c_[np.arange(4.0), np.zeros((4, 2))], b=np.zeros((6, 3)))
    res = CliRunner().invoke(app, ["info", "--json", "--columns", "x y z", "--rate", "10", str(f)])
    one_error(res, "choose the array with --key NAME (key=...); 2-D float arrays: a, b")
    for key, n in (("a", 4), ("b", 6)):
        res = CliRunner().invoke(
            app, ["info", "--json", "--columns", "x y z", "--rate", "10", "--key", key, str(f)]
        )
        assert res.exit_code == 0, res.output
        assert json.loads(res.stdout)["files"][0]["n_poses"] == n
        assert load_demonstration(f, columns="x y z", rate=10, key=key).n == n
    assert io_opt.load_kwargs(key="a")["key"] == "a" and io_opt.load_kwargs()["key"] is None
    # the options' full set goes to load_demonstrations for any input (key ignored for MCAP)
    kw = io_opt.load_kwargs(key="a")
    assert len(load_demonstrations([f], **{**kw, "columns": "x y z", "rate": 10.0})) == 1


def test_inputs_decorator_gives_the_same_options_and_values(repo_dir):
    """``@io_opt.inputs(...)`` puts the named options where ``inputs`` stands and hands the
    command their values as one ``load_kwargs`` dict — the same as declaring them one by one."""
    import pytest

    app = typer.Typer()
    seen: dict = {}

    @app.command()
    @io_opt.inputs("pose_topic", "objects", "time_base", "rate")
    def show(
        files: Annotated[list[Path], typer.Argument()],
        inputs: io_opt.Inputs = None,
        flag: Annotated[bool, typer.Option("--flag")] = False,
    ) -> None:
        seen.update(inputs=inputs, flag=flag, n=[d.n for d in load_demonstrations(files, **inputs)])

    @app.command()
    def other() -> None:
        pass

    cmd = typer.main.get_command(app).commands["show"]  # type: ignore[attr-defined]
    assert [p.name for p in cmd.params] == [
        "files", "pose_topic", "objects", "time_base", "rate", "flag"
    ]  # fmt: skip
    sample = repo_dir / "demos" / "samples" / "drawer_demo.mcap"
    args = [str(sample), "--pose-topic", "/ee_pose", "--object", "drawer_handle", "--rate", "25"]
    res = CliRunner().invoke(app, ["show", *args, "--flag"])
    assert res.exit_code == 0, res.output
    expected = io_opt.load_kwargs(
        pose_topic="/ee_pose", objects=["drawer_handle"], time_base="header", rate=25.0
    )
    assert seen == {"inputs": expected, "flag": True, "n": [213]}
    res = CliRunner().invoke(app, ["show", str(sample), "--wrench-topic", "/w"])  # not taken
    assert res.exit_code == 2 and "--wrench-topic" in res.output
    with pytest.raises(ValueError, match="unknown input option"):
        io_opt.inputs("pose_topik")
    with pytest.raises(ValueError, match="no 'inputs' parameter"):
        io_opt.inputs("rate")(lambda files: None)
