"""Contact segmentation of the labelled rim-wiping demonstrations (N. Figueroa, ../shared).

Goal: the wipe-phase boundaries (reach -> wipe, wipe -> retract) must be found within
+-3 % of each demo's duration.
"""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn.io import load_demonstrations
from sctlearn.segment.datasets import figueroa_labels
from sctlearn.segment.pipeline import segment_demonstrations

pytestmark = pytest.mark.shared


@pytest.fixture(scope="module")
def wiping(datasets_dir):
    path = datasets_dir / "figueroa_wiping" / "circular_wiping_dataset.mat"
    if not path.is_file():
        pytest.skip("figueroa_wiping dataset not present")
    return load_demonstrations([path]), figueroa_labels(path)


def test_wipe_phase_boundaries_within_3_percent(wiping):
    demos, labels = wiping
    doc = segment_demonstrations(demos, method="contact")
    assert [s.event for s in doc.segments] == ["start", "contact_on", "contact_off"]
    errors = []
    for i, (d, lab) in enumerate(zip(demos, labels, strict=True)):
        true_on = int(np.flatnonzero(lab == 2)[0])
        true_off = int(np.flatnonzero(lab == 3)[0])
        for b, true in zip(doc.boundaries, (true_on, true_off), strict=True):
            errors.append(abs(d.t[b.indices[i]] - d.t[true]) / d.duration)
    # figure reported in docs/segment.md: max 2.5 %, mean about 1.5 %
    assert max(errors) <= 0.03, np.round(np.array(errors) * 100, 2)


def test_wiping_reload_from_document(wiping, tmp_path, datasets_dir):
    from sctlearn.segment.document import read_segments, write_segments

    demos, _ = wiping
    path = datasets_dir / "figueroa_wiping" / "circular_wiping_dataset.mat"
    recs = [{"path": str(path), "item": i} for i in range(len(demos))]
    doc = segment_demonstrations(demos, method="contact", records=recs)
    write_segments(doc, tmp_path / "s.json")
    back = read_segments(tmp_path / "s.json")
    assert back.demo_records[2]["loader"] == "sctlearn.io"
    assert back.demos[2].source.path == f"{path}[2]"
    for a, b in zip(back.segment_poses(1), doc.segment_poses(1), strict=True):
        np.testing.assert_array_equal(a, b)


def test_wiping_cli(datasets_dir, tmp_path):
    import json

    from typer.testing import CliRunner

    from sctlearn.cli import app

    path = datasets_dir / "figueroa_wiping" / "circular_wiping_dataset.mat"
    if not path.is_file():
        pytest.skip("figueroa_wiping dataset not present")
    res = CliRunner().invoke(app, ["segment", str(path), "--method", "contact", "--json"])
    assert res.exit_code == 0, res.stderr
    data = json.loads(res.stdout)
    assert [r["item"] for r in data["demos"]] == [0, 1, 2, 3]
    labels = figueroa_labels(path)
    for b, label in zip(data["boundaries"], (2, 3), strict=True):
        for i, lab in enumerate(labels):
            true = int(np.flatnonzero(lab == label)[0])
            n = data["demos"][i]["n_poses"]
            assert abs(b["indices"][i] - true) <= 0.03 * n


@pytest.fixture(scope="module")
def lasa(datasets_dir):
    d = datasets_dir / "lasa_kinesthetic_3d"
    if not (d / "3D_Cshape_top.mat").is_file():
        pytest.skip("lasa_kinesthetic_3d dataset not present")
    return {n: load_demonstrations([d / f"{n}.mat"]) for n in ("3D_Cshape_top", "3D-cube-pick")}


def test_real_unrelated_demo_is_named(lasa):
    import warnings

    from sctlearn.errors import DataWarning
    from sctlearn.segment.align import align

    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)  # one task: no outlier
        assert align(lasa["3D_Cshape_top"][:10]).outliers == []
    demos = lasa["3D_Cshape_top"][:6] + lasa["3D-cube-pick"][:1]
    with pytest.warns(DataWarning, match=r"demo 6 \(.*3D-cube-pick\.mat\[0\]\) looks unrelated"):
        assert align(demos).outliers == [6]
