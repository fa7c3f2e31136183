"""Optional extras: tslearn (a reference DTW backend) is not needed to install or test."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from sctlearn.errors import SegmentationError

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    tomllib = pytest.importorskip("tomli")


def test_tslearn_is_an_optional_extra(repo_dir):
    meta = tomllib.loads((repo_dir / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert not any(d.startswith("tslearn") for d in meta["dependencies"])
    extras = meta["optional-dependencies"]
    assert any(d.startswith("tslearn") for d in extras["tslearn"])
    assert not any(d.startswith("tslearn") for d in extras["test"])


def test_tslearn_backend_without_tslearn_is_one_clear_error(monkeypatch, rng):
    from sctlearn.segment.align import dtw_numpy, dtw_tslearn

    monkeypatch.setitem(sys.modules, "tslearn", None)  # import of tslearn fails
    monkeypatch.setitem(sys.modules, "tslearn.metrics", None)
    a, b = rng.normal(size=(5, 3)), rng.normal(size=(6, 3))
    with pytest.raises(SegmentationError, match=r"pip install 'sctlearn\[tslearn\]'"):
        dtw_tslearn(a, b)
    path, cost = dtw_numpy(a, b)  # the default backend needs nothing more
    assert path.shape[1] == 2 and np.isfinite(cost)
