"""Real kinesthetic demonstrations (../shared/datasets, skipped when absent): every demo lies
inside its generalized cylinder at the default std threshold for ≥ 95 % of its samples, and a
left-out demo for ≥ 90 %."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from kmp_data import andps_demos, demonstrations, lasa_demos

from sctlearn.kmp.cylinder import (
    DEFAULT_STD_THRESHOLD,
    GeneralizedCylinder,
    gmr_equivalent_threshold,
)
from sctlearn.kmp.pipeline import fit_demonstrations, inside_fractions

pytestmark = pytest.mark.shared

LASA = [
    "3D-pick-box",
    "3D-cube-pick",
    "3D_Cshape_bottom",
    "3D_Cshape_top",
    "3D_sink",
    "3D_viapoint_3",
]
FAST = {"andps_pouring", "3D-pick-box"}  # 4 demos each: in the default suite


def _positions(datasets_dir, name):
    if name == "andps_pouring":
        f = datasets_dir / "andps_pouring" / "pour_demos.npy"
        if not f.is_file():
            pytest.skip(f"{f} is not present")
        return [p for p, _ in andps_demos(f)]
    f = datasets_dir / "lasa_kinesthetic_3d" / f"{name}.mat"
    if not f.is_file():
        pytest.skip(f"{f} is not present")
    return lasa_demos(f)


def _fit(positions):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # DTW outlier notes on some LASA sets
        return fit_demonstrations(demonstrations(positions))


def _cases():
    for name in ["andps_pouring", *LASA]:
        marks = () if name in FAST else (pytest.mark.slow,)
        yield pytest.param(name, marks=marks, id=name)


@pytest.mark.parametrize("name", list(_cases()))
def test_demos_inside_their_cylinder(datasets_dir, name):
    pos = _positions(datasets_dir, name)
    fk = _fit(pos)
    gc = GeneralizedCylinder(fk.kmp, std_threshold=DEFAULT_STD_THRESHOLD)
    inside = inside_fractions(gc, fk.positions)
    assert inside.min() >= 0.95, inside


@pytest.mark.parametrize("name", list(_cases()))
def test_left_out_demo_inside(datasets_dir, name):
    pos = _positions(datasets_dir, name)
    held = [len(pos) - 1] if name in FAST else range(len(pos))
    for h in held:
        fk = _fit([p for i, p in enumerate(pos) if i != h])
        gc = GeneralizedCylinder(fk.kmp, std_threshold=DEFAULT_STD_THRESHOLD)
        frac = float(np.mean(gc.contains(pos[h])))
        assert frac >= 0.90, (h, frac)


@pytest.mark.parametrize("name", list(_cases()))
def test_thesis_threshold_on_the_gmr_covariance(datasets_dir, name):
    """c = 5 standard deviations of the GMR reference Σ_n (the thesis' value, if its ellipsoids
    are those of Σ_n) is c = 20–27 on the eq. 7.2 covariance at the thesis settings; the default
    25 lies in that band, and at the equivalent threshold every demo is ≥ 90 % inside."""
    fk = _fit(_positions(datasets_dir, name))
    c = gmr_equivalent_threshold(fk.kmp, 5.0)
    assert 15.0 <= c <= 30.0, c
    gc = GeneralizedCylinder(fk.kmp, std_threshold=c)
    assert inside_fractions(gc, fk.positions).min() >= 0.90
