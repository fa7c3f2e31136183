"""Orientation map (§7.4.5): recovers a known position → orientation field."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sctlearn.errors import DataError, FitError, ModelError
from sctlearn.kmp.orientation import OrientationMap


def _demos(rng, h=4, n=120):
    out = []
    for _ in range(h):
        s = np.linspace(0, 1, n)
        p = np.column_stack(
            [0.2 * s, 0.05 * np.sin(3 * s) + rng.normal(0, 0.01), 0.03 * s + rng.normal(0, 0.01)]
        )
        # known field: pitch grows with the phase, yaw with x
        rot = Rotation.from_euler("xyz", np.column_stack([0 * s, 0.3 * s, 2 * p[:, 0]]))
        poses = np.tile(np.eye(4), (n, 1, 1))
        poses[:, :3, :3] = rot.as_matrix()
        poses[:, :3, 3] = p
        out.append(poses)
    return out


@pytest.fixture(scope="module")
def fitted():
    demos = _demos(np.random.default_rng(3))
    return OrientationMap(step=0.01).fit(demos), demos


def test_recovers_the_field(fitted):
    om, demos = fitted
    allp = np.concatenate(demos)
    got = om.query(allp[:, :3, 3])
    err = Rotation.from_matrix(np.swapaxes(got, 1, 2) @ allp[:, :3, :3]).magnitude()
    # grid spacing 1 cm against a field of ~2 rad/m, plus smoothing: a few degrees at most
    assert np.degrees(err).mean() < 1.0 and np.degrees(err).max() < 4.0
    np.testing.assert_allclose(
        got @ np.swapaxes(got, 1, 2), np.tile(np.eye(3), (len(got), 1, 1)), atol=1e-12
    )


def test_grid_covers_the_bounding_box_every_step(fitted):
    om, demos = fitted
    allp = np.concatenate(demos)[:, :3, 3]
    np.testing.assert_allclose(om.lower_, allp.min(0))
    assert np.all(om.grid_.max(0) >= allp.max(0) - 1e-12)
    d = np.diff(np.unique(np.round(om.grid_[:, 0], 9)))
    np.testing.assert_allclose(d, 0.01, atol=1e-9)


def test_query_is_nearest_grid_sample(fitted):
    om, _ = fitted
    g = om.grid_[[5, 50, 500]]
    expect = om.mean_rotation_ @ Rotation.from_rotvec(om.rotvecs_[[5, 50, 500]]).as_matrix()
    np.testing.assert_allclose(om.query(g + 0.001), expect, atol=1e-12)
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, :3, 3] = g
    out = om.apply(poses)
    np.testing.assert_allclose(out[:, :3, :3], expect, atol=1e-12)
    np.testing.assert_array_equal(out[:, :3, 3], g)


def test_bad_input(fitted):
    om, demos = fitted
    with pytest.raises(DataError, match="NaN"):
        om.query([[np.nan, 0, 0]])
    with pytest.raises(ModelError, match="not fitted"):
        OrientationMap().query([[0, 0, 0]])
    with pytest.raises(FitError, match="too few"):
        OrientationMap().fit([demos[0][:5]])
    with pytest.raises(ModelError, match="exceeds max_grid"):
        OrientationMap(step=0.001, max_grid=1000).fit(demos)
