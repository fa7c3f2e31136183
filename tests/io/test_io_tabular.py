"""Tabular import: column specs on synthetic tables, and every real dataset of
../shared/datasets through its documented preset (docs/io.md)."""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.errors import ArgumentError
from sctlearn.io import load_demonstration, load_demonstrations
from sctlearn.io.tabular import load_table, load_tables


def test_io_table_csv_with_header_and_quaternions(tmp_path, rng):
    n = 20
    t = 0.5 + np.arange(n) * 0.02
    p = rng.normal(size=(n, 3))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    rows = np.c_[t, p, q]
    f = tmp_path / "d.csv"
    f.write_text(
        "t,x,y,z,qx,qy,qz,qw\n" + "\n".join(",".join(f"{v:.17g}" for v in r) for r in rows)
    )
    d = load_demonstration(f)
    np.testing.assert_allclose(d.t, t)
    np.testing.assert_allclose(d.poses, se3.poses_from_pq(p, q), atol=1e-12)
    assert d.has_orientation and d.source.time_base == "file"


def test_io_table_whitespace_positions_only_with_rate(tmp_path, rng):
    p = rng.normal(size=(10, 3))
    f = tmp_path / "track.log"
    f.write_text("\n".join(" ".join(map(str, r)) for r in p))
    d = load_table(f, rate=20.0)
    assert not d.has_orientation
    np.testing.assert_allclose(d.t, np.arange(10) / 20.0)
    np.testing.assert_allclose(d.positions, p)
    np.testing.assert_allclose(d.poses[:, :3, :3], np.broadcast_to(np.eye(3), (10, 3, 3)))


def test_io_table_selectable_columns_npz(tmp_path, rng):
    n = 12
    data = np.c_[
        rng.normal(size=(n, 1)),
        rng.normal(size=(n, 3)),
        np.arange(n) * 1e8,
        rng.normal(size=(n, 3)),
    ]
    f = tmp_path / "x.npz"
    np.savez(f, table=data, other=np.zeros(3))
    d = load_table(f, columns="_ x y z t_ns fx fy fz")
    np.testing.assert_allclose(d.t, np.arange(n) * 0.1)
    np.testing.assert_allclose(d.positions, data[:, 1:4])
    np.testing.assert_allclose(d.wrench[:, :3], data[:, 5:8])
    np.testing.assert_allclose(d.wrench[:, 3:], 0.0)


def test_io_table_resample_with_timestamps(tmp_path):
    t = np.array([0.0, 0.1, 0.3, 0.4])
    f = tmp_path / "r.txt"
    f.write_text("\n".join(f"{ti} {ti} 0 0" for ti in t))
    d = load_table(f, rate=20.0)  # 't x y z' by column count, resampled to 20 Hz
    np.testing.assert_allclose(d.t, np.arange(9) * 0.05)
    np.testing.assert_allclose(d.positions[:, 0], d.t, atol=1e-12)


def test_io_table_euler_columns(tmp_path):
    rpy = np.array([[0.1, 0.2, 0.3], [0.2, -0.1, 1.0], [0.0, 0.0, 0.0]])
    f = tmp_path / "e.npy"
    np.save(f, np.c_[rpy, np.zeros((3, 3))])
    d = load_table(f, columns="roll pitch yaw x y z", rate=1)
    np.testing.assert_allclose(d.poses[:, :3, :3], se3.matrices_from_euler_xyz(rpy), atol=1e-12)


def test_io_table_multi_demo_needs_index(datasets_dir):
    with pytest.raises(ArgumentError, match="holds 4 demonstrations"):
        load_table(datasets_dir / "andps_pouring" / "pour_demos.npy", format="andps")
    d = load_table(datasets_dir / "andps_pouring" / "pour_demos.npy", format="andps", index=1)
    assert d.n == 2581 - 930


# ---------------------------------------------------------------------- real datasets
@pytest.mark.shared
@pytest.mark.parametrize(
    ("pattern", "kw", "n_demos", "orientation", "wrench"),
    [
        ("sturm_articulation/drawer_one", {"format": "sturm"}, 10, False, False),
        ("sturm_articulation/cabinet_one", {"format": "sturm"}, 10, False, False),
        ("sturm_articulation/kitchen", {"format": "sturm"}, 23, True, False),
        ("sturm_articulation/mechanisms_iros_2010/drawer", {"format": "sturm"}, 8, False, False),
        ("sturm_articulation/second_set/sliding_cabinet", {"format": "sturm"}, 8, None, False),
        ("hrl_pr2_cabinet_door", {}, 3, False, True),
        ("ccl_trakstar_surfaces", {"format": "ccl"}, 2, True, False),
        ("lasa_kinesthetic_3d", {}, 65, False, False),
        ("figueroa_wiping", {}, 7, True, True),
        ("andps_pouring/pour_demos.npy", {"format": "andps"}, 4, True, False),
        ("niekum_changepoint_artic/artic_data.npz", {}, 1, True, False),
    ],
)
def test_io_real_datasets_import(datasets_dir, pattern, kw, n_demos, orientation, wrench):
    demos = load_demonstrations(datasets_dir / pattern, **kw)
    assert len(demos) == n_demos
    for d in demos:
        assert d.n >= 2 and np.all(np.diff(d.t) > 0)
        if orientation is not None:
            assert d.has_orientation is orientation
        assert d.has_wrench is wrench


@pytest.mark.shared
def test_io_real_sturm_layouts(datasets_dir):
    base = datasets_dir / "sturm_articulation"
    d3 = load_table(base / "drawer_one" / "001.log", format="sturm")
    assert d3.n == 77 and not d3.has_orientation
    np.testing.assert_allclose(d3.positions[0], [0.474542627554, -0.245749542388, -0.268488546579])
    d9 = load_table(base / "models_data" / "door.txt", format="sturm")  # + width height
    np.testing.assert_allclose(d9.positions[0], [-0.243697, 0.170726, 1.951928])
    assert d9.has_orientation


@pytest.mark.shared
def test_io_real_ccl_timestamps_ns(datasets_dir):
    d = load_table(datasets_dir / "ccl_trakstar_surfaces" / "curve_circle.csv", format="ccl")
    assert np.median(np.diff(d.t)) == pytest.approx(0.02, abs=1e-3)  # 50 Hz
    assert 55 < d.duration < 65


@pytest.mark.shared
def test_io_real_figueroa_quaternion_order_matches_H(datasets_dir):
    """The .mat quaternion is stored w first; the loader must agree with proc_data.H."""
    import scipy.io

    path = datasets_dir / "figueroa_wiping" / "circular_wiping_dataset.mat"
    demos = load_tables(path)
    s = scipy.io.loadmat(path)["proc_data"][0, 0]
    H = np.moveaxis(np.asarray(s["H"]).item() if s["H"].dtype == object else s["H"], 2, 0)
    np.testing.assert_allclose(demos[0].poses[:, :3, :], H[:, :3, :], atol=1e-9)
    assert demos[0].duration == pytest.approx((H.shape[0] - 1) * 0.01018143, rel=1e-4)


@pytest.mark.shared
def test_io_real_andps_split_and_rate(datasets_dir):
    demos = load_tables(datasets_dir / "andps_pouring" / "pour_demos.npy", format="andps")
    assert [d.n for d in demos] == [930, 2581 - 930, 3629 - 2581, 4987 - 3629]
    assert all(np.allclose(np.diff(d.t), 0.01) for d in demos)
