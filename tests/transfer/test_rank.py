"""``sctlearn rank`` and :func:`rank_segments`: the Table 6.2 matrix, local and on a Dask
cluster, and its bad inputs (each one ``error:`` line)."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from cli_checks import one_error
from truth_checks import phase_time
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.sct import load_skill
from sctlearn.segment.document import read_segments
from sctlearn.transfer.rank import rank_segments, segments_from_document

REPO = Path(__file__).resolve().parents[2]
CABINET = REPO / "demos" / "open_cabinet" / "open_cabinet_00.mcap"
runner = CliRunner()
#: few displacements keep the default suite fast; the metric is the same
FAST = ["--max-displacements", "8"]


@pytest.fixture(scope="module")
def cabinet_segs(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rank") / "cabinet_segs.json"
    res = runner.invoke(
        app,
        [
            "segment",
            str(CABINET),
            "--object",
            "cabinet_door$0",
            "--force-on",
            "8",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.stderr
    return out


def segment_at(segs_path: Path, t: float) -> int:
    """1-based number of the segment that holds time ``t`` (s) of the first demo (robust to
    how many segments the segmenter finds)."""
    doc = json.loads(Path(segs_path).read_text())
    for s in doc["segments"]:
        a, b = s["times"][0]
        if a <= t <= b:
            return s["index"] + 1
    raise AssertionError(f"no segment holds t = {t}")


def test_rank_json_has_the_documented_keys(cabinet_segs, tmp_path):
    res = runner.invoke(
        app, ["rank", str(cabinet_segs), "--skill", "open_drawer", "--json", "--top", "2", *FAST]
    )
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["skill"] == "open_drawer"
    assert doc["states"] == [
        "open_drawer.approach",
        "open_drawer.push_forward",
        "open_drawer.push_down",
        "open_drawer.pull_open",
    ]
    S = len(doc["segments"])
    assert S >= 3
    assert np.asarray(doc["L_AC"]).shape == (S, 4) == np.asarray(doc["L_IM_AC"]).shape
    assert np.asarray(doc["baseline"]).shape == (S, 4) and len(doc["motion"]) == S
    assert len(doc["best"]) <= 2 * S
    assert set(doc["best"][0]) == {"segment", "state", "L_AC", "L_IM_AC", "relative", "restriction"}
    # push_down has no active constraints: L_AC 0 by definition, said, never ranked
    assert all(row[2] == 0.0 for row in doc["L_AC"])
    assert doc["unconstrained"] == ["open_drawer.push_down"]
    assert "L_AC is 0 by definition" in doc["notes"][0]
    assert all(b["state"] != "open_drawer.push_down" for b in doc["best"])
    # the push onto the handle (t = 7 s, truth: 6.07-8.63 s) is the hand-written push_forward
    k = segment_at(cabinet_segs, phase_time("open_cabinet", "grasp"))
    first = next(b for b in doc["best"] if b["segment"] == k)
    assert first["state"] == "open_drawer.push_forward"
    assert first["L_AC"] < 0.02
    # ... and the ranking says why: it removes most of free motion, the push costs little of it
    assert first["restriction"] > 0.6 and first["relative"] < 0.3
    assert all(row[2] == 0.0 for row in doc["baseline"])  # push_down: nothing to remove


def test_weakly_constraining_states_are_reported_not_ranked(cabinet_segs):
    from sctlearn.transfer.rank import MIN_RESTRICTION

    doc = read_segments(cabinet_segs)
    segs, frame = segments_from_document(doc)
    # the push onto the handle
    k = segment_at(cabinet_segs, phase_time("open_cabinet", "grasp")) - 1
    res = rank_segments([segs[k]], frame, [load_skill("pick")], max_displacements=8, top=4)
    # pick.approach / reposition fix only the grasp orientation: the push costs almost nothing
    # in them (L_AC ~ 2 mm), but they take away little of free motion either
    j = res.states.index("pick.approach")
    assert res.l_ac[0, j] < 0.005 and res.restriction[0, j] < MIN_RESTRICTION
    out = res.to_json()
    assert out["weak"] == [{"segment": k + 1, "states": ["pick.approach", "pick.reposition"]}]
    assert out["best"] == [] and f"segment {k + 1}: no state matches it" in out["notes"][-1]


def test_rank_text_says_l_ac_zero_by_definition_and_writes_plot(cabinet_segs, tmp_path):
    png, out = tmp_path / "heat.png", tmp_path / "rank.json"
    args = ["--skill", "open_drawer", "--plot", str(png), "--out", str(out), *FAST]
    res = runner.invoke(app, ["rank", str(cabinet_segs), *args])
    assert res.exit_code == 0, res.stderr
    assert "L_AC is 0 by definition" in res.stdout
    assert png.stat().st_size > 10_000
    assert json.loads(out.read_text())["skill"] == "open_drawer"


def test_same_matrix_for_any_jobs_and_on_a_dask_cluster(cabinet_segs):
    distributed = pytest.importorskip("dask.distributed")
    doc = read_segments(cabinet_segs)
    segs, frame = segments_from_document(doc)
    segs = segs[:2]
    sk = [load_skill("open_drawer")]
    local = rank_segments(segs, frame, sk, max_displacements=6, jobs=1)
    two = rank_segments(segs, frame, sk, max_displacements=6, jobs=2)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask = rank_segments(
            segs,
            frame,
            sk,
            max_displacements=6,
            backend="dask",
            scheduler=cluster.scheduler_address,
        )
    for other in (two, dask):
        np.testing.assert_allclose(other.l_ac, local.l_ac, rtol=0, atol=1e-12)
        np.testing.assert_allclose(other.l_im_ac, local.l_im_ac, rtol=0, atol=1e-12)
        assert other.best() == local.best()


def test_unreachable_scheduler_is_one_error_within_10_s(cabinet_segs, tmp_path):
    out, png = tmp_path / "r.json", tmp_path / "r.png"
    t0 = time.monotonic()
    res = runner.invoke(
        app,
        [
            "rank",
            str(cabinet_segs),
            "--skill",
            "open_drawer",
            "--backend",
            "dask",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--out",
            str(out),
            "--plot",
            str(png),
            *FAST,
        ],
    )
    assert time.monotonic() - t0 < 10.0
    one_error(res, "cannot reach the Dask scheduler")
    assert not out.exists() and not png.exists()


def test_library_with_an_invalid_skill_reports_it_and_ranks_the_rest(cabinet_segs, tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    shutil.copy(REPO / "library" / "skills" / "open_drawer.yaml", lib)
    (lib / "broken.yaml").write_text(
        "schema_version: 1\nname: broken\nstates: {a: {transitions: [{to: nowhere}]}}\n"
    )
    res = runner.invoke(app, ["rank", str(cabinet_segs), "--library", str(lib), "--json", *FAST])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["library"] == str(lib)
    assert [s["skill"] for s in doc["skipped"]] == ["broken.yaml"]
    assert all(s.startswith("open_drawer.") for s in doc["states"])


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        ([], "exactly one of --skill"),
        (["--skill", "open_drawer", "--library", "library/skills"], "exactly one of --skill"),
        (["--skill", "open_drawer", "--backend", "spark"], "--backend 'spark'"),
        (["--skill", "open_drawer", "--backend", "dask"], "--backend dask needs --scheduler"),
        (["--skill", "open_drawer", "--top", "0"], "--top: must be >= 1"),
        (["--skill", "open_drawer", "--jobs", "0"], "--jobs: must be >= 1"),
        (["--skill", "open_drawer", "--plot", "x.bmp"], "unknown image type"),
        (["--skill", "no_such_skill"], "no_such_skill"),
        (["--skill", "pour"], "not an object of skill 'pour'"),
        (["--skill", "open_drawer", "--object-class", "red_mug"], "(class red_mug)"),
    ],
)
def test_rank_bad_input(cabinet_segs, args, fragment):
    res = runner.invoke(app, ["rank", str(cabinet_segs), *args, *FAST])
    one_error(res, fragment)


def test_segments_not_in_an_object_frame(tmp_path):
    segs = tmp_path / "world_segs.json"
    res = runner.invoke(app, ["segment", str(CABINET), "--force-on", "8", "--out", str(segs)])
    assert res.exit_code == 0, res.stderr
    one_error(
        runner.invoke(app, ["rank", str(segs), "--skill", "open_drawer", *FAST]),
        "not in an object frame",
    )


def test_rank_json_keys_are_documented_in_cli_md(cabinet_segs):
    from test_docs_cli import undocumented

    res = runner.invoke(app, ["rank", str(cabinet_segs), "--skill", "open_drawer", "--json", *FAST])
    assert res.exit_code == 0, res.stderr
    assert undocumented(json.loads(res.stdout), "rank") == []
