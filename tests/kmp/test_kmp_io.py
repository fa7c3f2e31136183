"""``*.kmp.npz`` model files: round trip by behaviour, and every bad file a typed error."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from sctlearn.errors import InputFileError, UnsupportedSchemaError
from sctlearn.kmp import KMP
from sctlearn.kmp.io import KMPModel, load_model, save_model


@pytest.fixture
def model(corr_ref):
    kmp = KMP(kernel="rbf", length_scale=0.15).fit_reference(*corr_ref)
    kmp.add_actions([0.3, 0.6], [[1.0, 2.0, 0.0], [0.0, -1.0, 3.0]], decorrelate=[True, False])
    return KMPModel(
        kmp, frame="red_mug$0", object_class="red_mug", std_threshold=7.5, meta={"segment": 0}
    )


def test_round_trip_predicts_the_same(model, tmp_path):
    path = tmp_path / "m.kmp.npz"
    save_model(path, model)
    back = load_model(path)
    q = np.linspace(0, 1, 57)
    m0, c0 = model.kmp.predict(q)
    m1, c1 = back.kmp.predict(q)
    # same reference refactorised: identical up to round-off
    np.testing.assert_allclose(m1, m0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c1, c0, rtol=0, atol=1e-12)
    assert back.kmp.get_params() == model.kmp.get_params()
    assert (back.frame, back.object_class, back.std_threshold) == ("red_mug$0", "red_mug", 7.5)
    assert back.meta == {"segment": 0}
    assert back.kmp.action_s_.size == 2
    s = back.summary()
    assert s["n_inputs"] == 40 and s["n_dims"] == 3 and s["n_actions"] == 2


def _rewrite(src, dst, **changes):
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(changes)
    with open(dst, "wb") as fh:
        np.savez(fh, **arrays)


def test_other_version_is_an_error(model, tmp_path):
    path = tmp_path / "m.kmp.npz"
    save_model(path, model)
    _rewrite(path, tmp_path / "v2.kmp.npz", schema_version=np.array(2))
    with pytest.raises(UnsupportedSchemaError, match="schema_version 2, this sctlearn reads 1"):
        load_model(tmp_path / "v2.kmp.npz")
    _rewrite(path, tmp_path / "other.kmp.npz", format=np.array("other"))
    with pytest.raises(UnsupportedSchemaError, match="format 'other'"):
        load_model(tmp_path / "other.kmp.npz")


def test_truncated_file_is_an_error(model, tmp_path):
    path = tmp_path / "m.kmp.npz"
    save_model(path, model)
    data = path.read_bytes()
    bad = tmp_path / "cut.kmp.npz"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputFileError, match="truncated or corrupted"):
        load_model(bad)
    junk = tmp_path / "junk.kmp.npz"
    junk.write_bytes(b"not a zip at all")
    with pytest.raises(InputFileError, match="truncated or corrupted"):
        load_model(junk)


def test_pickle_inside_is_refused(model, tmp_path):
    path = tmp_path / "m.kmp.npz"
    save_model(path, model)
    evil = np.empty(1, dtype=object)
    evil[0] = {"payload": 1}
    _rewrite(path, tmp_path / "p.kmp.npz", meta=evil)
    with pytest.raises(InputFileError, match="pickled objects"):
        load_model(tmp_path / "p.kmp.npz")


def test_missing_keys_and_file(model, tmp_path):
    with pytest.raises(InputFileError, match="no such file"):
        load_model(tmp_path / "absent.kmp.npz")
    path = tmp_path / "m.kmp.npz"
    save_model(path, model)
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "sigma"}
    with open(tmp_path / "s.kmp.npz", "wb") as fh:
        np.savez(fh, **arrays)
    with pytest.raises(InputFileError, match="lacks sigma"):
        load_model(tmp_path / "s.kmp.npz")
    with zipfile.ZipFile(tmp_path / "e.kmp.npz", "w"):
        pass
    with pytest.raises(InputFileError, match="not a sctlearn KMP model"):
        load_model(tmp_path / "e.kmp.npz")
