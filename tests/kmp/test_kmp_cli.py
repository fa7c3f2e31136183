"""``sctlearn kmp fit|adapt|show`` on the bundled pick_cup demos; --json shapes vs docs/cli.md;
bad input as one error line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_checks import one_error
from typer.testing import CliRunner

from sctlearn.cli import app
from sctlearn.kmp.io import load_model
from tests.test_docs_cli import undocumented

REPO = Path(__file__).resolve().parents[2]
PICK = sorted(str(p) for p in (REPO / "demos" / "pick_cup").glob("*.mcap"))
runner = CliRunner()


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    d = tmp_path_factory.mktemp("kmp_cli")
    seg = d / "segments.json"
    res = runner.invoke(app, ["segment", *PICK, "--object", "red_mug$0", "--out", str(seg)])
    assert res.exit_code == 0, res.stderr
    out = d / "approach.kmp.npz"
    args = [
        "kmp",
        "fit",
        str(seg),
        "--segment",
        "0",
        "--out",
        str(out),
        "--json",
        "--mesh",
        str(d / "gc.glb"),
        "--plot",
        str(d / "kmp.png"),
        "--object-class",
        "red_mug",
    ]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.stderr
    return d, seg, out, json.loads(res.stdout)


def test_fit(fitted):
    d, _, out, doc = fitted
    assert out.is_file() and (d / "gc.glb").is_file() and (d / "kmp.png").is_file()
    assert doc["n_demos"] == 6 and doc["segment"] == 0
    # every bundled demo lies inside its generalized cylinder at the default threshold
    assert min(doc["inside_fraction"]) >= 0.95
    s = doc["summary"]
    assert (s["n_inputs"], s["n_dims"], s["frame"], s["object_class"]) == (
        100,
        3,
        "red_mug$0",
        "red_mug",
    )
    assert s["std_threshold"] == 25.0 and s["settings"]["kernel"] == "matern52"
    assert undocumented(doc, "kmp fit", frozenset({"meta"})) == []


def test_show(fitted):
    _, _, out, _ = fitted
    res = runner.invoke(app, ["kmp", "show", str(out), "--json"])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert {"settings", "n_inputs", "n_dims", "frame", "extent", "std_threshold"} <= set(doc)
    assert undocumented(doc, "kmp show", frozenset({"meta"})) == []
    res = runner.invoke(app, ["kmp", "show", str(out)])
    assert res.exit_code == 0 and "N=100 D=3" in res.stdout


def test_adapt(fitted, tmp_path):
    _, _, out, _ = fitted
    new = tmp_path / "adapted.kmp.npz"
    before = out.read_bytes()
    res = runner.invoke(
        app,
        [
            "kmp",
            "adapt",
            str(out),
            "--at",
            "0.6",
            "--delta",
            "0,0,0.03",
            "--pattern",
            "smooth",
            "--out",
            str(new),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["n_actions"] == 9 and doc["applied"] is True
    np.testing.assert_allclose(doc["displacement"], [0, 0, 0.03], atol=1e-6)
    assert undocumented(doc, "kmp adapt") == []
    assert out.read_bytes() == before  # the original is never modified
    m0, m1 = load_model(out), load_model(new)
    q = np.linspace(0, 1, 101)
    np.testing.assert_allclose(m1.kmp.predict_cov(q), m0.kmp.predict_cov(q), atol=1e-15)
    shift = m1.kmp.predict_mean(q) - m0.kmp.predict_mean(q)
    assert np.abs(shift[:, :2]).max() < 1e-9  # decorrelated: x, y untouched
    assert m1.meta["adapted_from"] == out.name


def test_adapt_nan_is_ignored_with_warning(fitted, tmp_path):
    _, _, out, _ = fitted
    new = tmp_path / "same.kmp.npz"
    res = runner.invoke(
        app, ["kmp", "adapt", str(out), "--at", "0.5", "--delta", "nan,0,1", "--out", str(new)]
    )
    assert res.exit_code == 0
    assert "warning: adaptation: delta with NaN or inf ignored" in res.stderr
    q = np.linspace(0, 1, 11)
    np.testing.assert_allclose(
        load_model(new).kmp.predict_mean(q), load_model(out).kmp.predict_mean(q), atol=1e-12
    )


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--at", "1.5", "--delta", "0,0,1"], "phase outside [0, 1]"),
        (["--at", "0.5", "--delta", "a,b,c"], "expected numbers DX,DY,DZ"),
        (["--at", "0.5", "--delta", "0,1"], "delta has 2 components, the model has 3"),
        (["--at", "0.5", "--delta", "0,0,1", "--pattern", "zigzag"], "unknown deformation"),
    ],
)
def test_adapt_bad_input(fitted, tmp_path, args, fragment):
    _, _, out, _ = fitted
    res = runner.invoke(
        app, ["kmp", "adapt", str(out), *args, "--out", str(tmp_path / "x.kmp.npz")]
    )
    one_error(res, fragment)


def test_adapt_never_overwrites(fitted):
    _, _, out, _ = fitted
    res = runner.invoke(
        app, ["kmp", "adapt", str(out), "--at", "0.5", "--delta", "0,0,1", "--out", str(out)]
    )
    one_error(res, "--out must differ from the input model")


def test_fit_bad_input(fitted, tmp_path):
    _, seg, _, _ = fitted
    res = runner.invoke(
        app, ["kmp", "fit", str(seg), "--segment", "9", "--out", str(tmp_path / "m.kmp.npz")]
    )
    one_error(res, "segment 9 does not exist")
    res = runner.invoke(
        app, ["kmp", "fit", str(seg), "--segment", "0", "--out", str(tmp_path / "m.npz")]
    )
    one_error(res, "must end in .kmp.npz")
    res = runner.invoke(
        app,
        [
            "kmp",
            "fit",
            str(seg),
            "--segment",
            "0",
            "--components",
            "7",
            "--out",
            str(tmp_path / "m.kmp.npz"),
        ],
    )
    one_error(res, "6 demonstrations for 7 GMM components")


def test_show_bad_files(fitted, tmp_path):
    _, _, out, _ = fitted
    cut = tmp_path / "cut.kmp.npz"
    cut.write_bytes(out.read_bytes()[:300])
    one_error(runner.invoke(app, ["kmp", "show", str(cut)]), "truncated or corrupted")
    one_error(runner.invoke(app, ["kmp", "show", str(tmp_path / "none.kmp.npz")]), "no such file")
