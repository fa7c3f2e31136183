"""``fit`` on a Dask cluster (``--backend dask --scheduler``): the same document as a local run,
and an unreachable scheduler is one error line within 10 s with nothing written."""

from __future__ import annotations

import time

import numpy as np
import pytest
from cli_checks import one_error
from test_fit_cli import _segments_json
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.errors import ArgumentError
from sctlearn.fit.pipeline import fit_segments, segment_from_poses
from sctlearn.fit.synthetic import make_segment

runner = CliRunner()
MODELS = ["Plane", "Line", "Prismatic", "Cylinder"]


def _segments():
    return [
        segment_from_poses(
            np.concatenate(make_segment(m, n_demos=2, n_per_demo=60, random_state=k).demos), k
        )
        for k, m in enumerate(["Prismatic", "Cylinder"])
    ]


def _same_document(a: dict, b: dict) -> None:
    for sa, sb in zip(a["segments"], b["segments"], strict=True):
        assert sa["suggested"] == sb["suggested"]
        for table in ("surfaces", "volumes"):
            assert [r["model"] for r in sa[table]] == [r["model"] for r in sb[table]]
            for ra, rb in zip(sa[table], sb[table], strict=True):
                assert abs(ra["cost"] - rb["cost"]) <= 1e-9
                assert ra["best_restart"] == rb["best_restart"]
                for k, v in ra["params"].items():
                    np.testing.assert_allclose(rb["params"][k], v, rtol=0, atol=1e-9)


def test_dask_cluster_gives_the_local_document():
    distributed = pytest.importorskip("dask.distributed")
    segs = _segments()
    kw = {"models": MODELS, "restarts": 3, "seed": 5}
    local = fit_segments(segs, **kw).document
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        done: list[int] = []
        dask = fit_segments(
            segs,
            backend="dask",
            scheduler=cluster.scheduler_address,
            on_progress=lambda i, n: done.append(i),
            **kw,
        ).document
    _same_document(local, dask)
    assert dask["settings"]["backend"] == "dask" and local["settings"]["backend"] == "loky"
    assert done == list(range(1, 2 * len(MODELS) + 1))


@pytest.mark.parametrize(
    ("kw", "fragment"),
    [
        ({"backend": "spark"}, "backend: 'spark'"),
        ({"backend": "dask"}, "dask needs a scheduler address"),
        ({"scheduler": "tcp://127.0.0.1:9"}, "only used with the dask backend"),
    ],
)
def test_backend_options_are_checked_before_fitting(kw, fragment):
    with pytest.raises(ArgumentError, match=fragment.replace("'", ".")):
        fit_segments(_segments(), models=["Plane"], restarts=1, **kw)


def test_unreachable_scheduler_is_one_error_within_10_s(tmp_path):
    segs = make_segment("Line", n_demos=2, n_per_demo=40, random_state=0)
    path = _segments_json(tmp_path, [segs])
    out, png = tmp_path / "fits.json", tmp_path / "fits.png"
    t0 = time.monotonic()
    res = runner.invoke(
        app,
        [
            "fit", str(path), "--models", "Line", "-M", "2", "--backend", "dask",
            "--scheduler", "tcp://127.0.0.1:9", "--out", str(out), "--plot", str(png),
        ],
    )  # fmt: skip
    assert time.monotonic() - t0 < 10.0
    one_error(res, "cannot reach the Dask scheduler")
    assert not out.exists() and not png.exists()
