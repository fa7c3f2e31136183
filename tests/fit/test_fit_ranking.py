"""The suggestion rule: BIC within a class, and the nested-model step among the volumes (a
CurvedFunnel whose profile stays within the noise band of a Cone / Cylinder is that model)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import lfilter

from sctlearn import se3
from sctlearn.constraints import Cone, CurvedFunnel, Cylinder, Line
from sctlearn.errors import ArgumentError
from sctlearn.fit.pipeline import SegmentInput, fit_segments
from sctlearn.fit.ranking import (
    NESTED_SIGMAS,
    PATH_NOISE_FRACTION,
    information,
    nested_deviation,
    selection_noise,
    suggest,
    surface_area,
)
from sctlearn.fit.synthetic import make_approach


def _axis_poses(length: float = 0.3, n: int = 300) -> np.ndarray:
    """Poses spread along the x axis over [0, length] (heights of a funnel along x)."""
    p = np.zeros((n, 3))
    p[:, 0] = np.linspace(0.0, length, n)
    p[:, 1] = 0.01
    return se3.make_pose(np.eye(3), p)


def test_nested_deviation_of_funnels_that_are_a_cone_or_a_cylinder():
    H = _axis_poses()
    cone = CurvedFunnel([0, 0, 0], [1, 0, 0], 0.3, mouth_radius=0.1, neck_radius=0.0, exponent=1)
    d = nested_deviation(cone, H)
    assert d["Cone"] < 1e-9 and d["Cylinder"] > 0.04  # a straight profile, 0 → 10 cm
    cyl = CurvedFunnel([0, 0, 0], [1, 0, 0], 0.3, mouth_radius=0.05, neck_radius=0.05)
    d = nested_deviation(cyl, H)
    assert d["Cylinder"] < 1e-12 and d["Cone"] > 0.02  # the cone must reach r = 0
    curved = CurvedFunnel([0, 0, 0], [1, 0, 0], 0.3, mouth_radius=0.1, neck_radius=0.01)
    d = nested_deviation(curved, H)
    # x² vs its least-squares line over [a, b]: largest departure (b − a)²/6 at the ends;
    # the heights compared are the 2nd–98th percentile, x ∈ [0.02, 0.98]
    assert d["Cone"] == pytest.approx(0.09 * 0.96**2 / 6, rel=0.02) and d["Cylinder"] > 0.03
    assert nested_deviation(Line([0, 0, 0], [1, 0, 0]), H) == {}


def test_nested_step_of_the_suggestion():
    rows = [
        {"model": "CurvedFunnel", "cost": 0.001, "bic": -1000.0, "nested": {"Cone": 0.003}},
        {"model": "Cone", "cost": 0.002, "bic": -990.0},
        {"model": "Cylinder", "cost": 0.003, "bic": -500.0},
    ]
    sigma = 0.002
    assert suggest(rows) == "CurvedFunnel"  # no noise given: BIC only
    assert suggest(rows, sigma) == "Cone"  # 3 mm < 2σ = 4 mm: the funnel is a cone
    rows[0]["nested"] = {"Cone": NESTED_SIGMAS * sigma * 1.01}
    assert suggest(rows, sigma) == "CurvedFunnel"
    # only fitted models can take the suggestion; a KMP row (bic None) never does
    rows[0]["nested"] = {"Cylinder": 0.0}
    rows = [rows[0], rows[1], {"model": "KMP", "cost": 0.0, "bic": None}]
    assert suggest(rows, sigma) == "CurvedFunnel"


@pytest.mark.parametrize(("truth", "seed"), [("Cone", 31), ("Cylinder", 32), ("CurvedFunnel", 33)])
def test_suggested_volume_of_approach_recordings(truth, seed):
    """Approach strokes filling each solid (a seed outside the accuracy study): the true solid
    is suggested, and the funnel row shows the departures behind the step."""
    seg = make_approach(truth, random_state=seed)
    rep = fit_segments(
        [SegmentInput(0, seg.poses)], models="Cone,Cylinder,CurvedFunnel", restarts=2, seed=0
    )
    s = rep.segments[0]
    assert s["suggested"]["volume"] == truth
    funnel = next(r for r in s["volumes"] if r["model"] == "CurvedFunnel")
    band = NESTED_SIGMAS * s["noise"]["position_m"]
    within = {k for k, v in funnel["nested"].items() if v < band}
    if truth == "CurvedFunnel":
        assert within == set()
    else:  # (over a cylinder's heights a far-apex cone is within the band too; BIC decides)
        assert truth in within


def test_surface_area_of_the_solids():
    r, L = 0.4 * np.tan(0.3), 0.4
    cone = Cone([0, 0, 0], [1, 0, 0], 0.3, L)
    assert surface_area(cone) == pytest.approx(np.pi * r * np.hypot(r, L) + np.pi * r * r)
    cyl = Cylinder([0, 0, 0], [1, 0, 0], 0.05, 0.3)
    assert surface_area(cyl) == pytest.approx(2 * np.pi * 0.05 * 0.3 + 2 * np.pi * 0.05**2)


def test_volume_likelihood_is_normalised_with_the_outside_scale():
    """ln L = −N ln Z − Σd²/2σ_v², Z = V + A·σ_v·√(π/2), σ_v = max(σ, RMS outside)."""
    cyl = Cylinder([0, 0, 0], [1, 0, 0], 0.05, 0.3)
    V, A, sigma = cyl.volume(), surface_area(cyl), 0.001
    H = _axis_poses()  # all inside (r = 1 cm)
    n = len(H)
    info = information(cyl, H, sigma, 0.01)
    assert info["loglik"] == pytest.approx(-n * np.log(V + A * sigma * np.sqrt(np.pi / 2)))
    out = H[:1].copy()
    out[0, :3, 3] = [0.1, 0.07, 0.0]  # 2 cm outside the wall
    info = information(cyl, np.concatenate([H, out]), sigma, 0.01)
    z = V + A * 0.02 * np.sqrt(np.pi / 2)
    assert info["loglik"] == pytest.approx(-(n + 1) * np.log(z) - 0.5)
    assert info["bic"] == pytest.approx(-2 * info["loglik"] + 7 * np.log(n + 1))


# ------------------------------------------------------------------ the surfaces' noise scale
def test_selection_noise_is_the_jitter_or_the_path_term():
    rng = np.random.default_rng(0)
    p = np.zeros((400, 3))
    p[:, 0] = np.linspace(0.0, 0.45, 400)
    R = se3.so3_exp(np.outer(np.linspace(0.0, 0.5, 400), [0.0, 0.0, 1.0]))
    H = se3.make_pose(R, p + rng.normal(0.0, 1e-3, p.shape))
    sp, sr = selection_noise(H, 0.0005, 0.001)
    assert sp == pytest.approx(PATH_NOISE_FRACTION * 0.45, rel=0.02)  # 45 cm → 9 mm
    assert sr == pytest.approx(PATH_NOISE_FRACTION * 0.5, rel=0.02)  # 0.5 rad → 10 mrad
    assert selection_noise(H, 0.02, 0.3) == (0.02, 0.3)  # a jitter above the path term
    assert selection_noise(H, 0.0005, 0.001, has_orientation=False)[1] == 0.001
    assert selection_noise(H, 0.0005, 0.001, fraction=0.0) == (0.0005, 0.001)
    with pytest.raises(ArgumentError, match="path-noise fraction must be >= 0"):
        selection_noise(H, 0.0005, 0.001, fraction=-0.01)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), scale=st.floats(0.2, 5.0))
def test_selection_noise_is_invariant_to_the_frame_and_scales_with_the_motion(seed, scale):
    rng = np.random.default_rng(seed)
    p = rng.normal(0.0, 0.1, (60, 3)) * [3.0, 1.0, 0.3]
    H = se3.make_pose(se3.so3_exp(rng.normal(0.0, 0.3, (60, 3))), p)
    sp, sr = selection_noise(H, 1e-6, 1e-6)
    G = se3.make_pose(se3.so3_exp(rng.normal(0.0, 2.0, 3)), rng.normal(0.0, 1.0, 3))
    moved = G @ H  # the same motion seen from another world frame (rotation vectors about
    sp2, sr2 = selection_noise(moved, 1e-6, 1e-6)  # the mean turn with the frame)
    assert sp2 == pytest.approx(sp, rel=1e-9)
    assert sr2 == pytest.approx(sr, rel=1e-6)
    Hs = H.copy()
    Hs[:, :3, 3] *= scale
    assert selection_noise(Hs, 1e-6, 1e-6)[0] == pytest.approx(scale * sp, rel=1e-9)


def _wobbly_line(seed: int, n: int = 300, rho: float = 0.9) -> np.ndarray:
    """A 45 cm straight pull whose positions stray from the line with AR(1) noise (lag-1
    correlation ``rho``), 3 mm sideways and 1.2 mm vertically (stationary scales, as on the
    Sturm drawer tracks), plus 0.5 mm jitter."""
    rng = np.random.default_rng(seed)
    d, side, up = np.array([0.6, 0.8, 0.0]), np.array([-0.8, 0.6, 0.0]), np.array([0.0, 0.0, 1.0])
    step = rng.standard_normal((n, 2)) * np.sqrt(1 - rho**2)
    step[0] = rng.standard_normal(2)
    e = lfilter([1.0], [1.0, -rho], step, axis=0) * [0.003, 0.0012]
    p = np.outer(np.linspace(0.0, 0.45, n), d) + np.outer(e[:, 0], side) + np.outer(e[:, 1], up)
    return se3.make_pose(np.eye(3), p + rng.normal(0.0, 5e-4, (n, 3)))


@pytest.mark.parametrize("seed", [21, 22, 23])
def test_a_line_with_correlated_wobble_is_a_line(seed):
    """The correlated, mostly sideways wobble of real tracks: scored with the ~0.7 mm jitter
    — one σ for all models, or σ widened per model as before 2026-12-16 (measured: Plane on
    these three seeds) — a Plane explains it; with the path term the Line is suggested."""
    seg = SegmentInput(0, _wobbly_line(seed), has_orientation=False)
    rep = fit_segments([seg], models="Plane,Line,ArcCircle", restarts=2, seed=0)
    s = rep.segments[0]
    assert s["noise"]["position_m"] < 0.001
    assert s["noise"]["selection_position_m"] == pytest.approx(0.02 * 0.45, rel=0.05)
    assert s["suggested"]["surface"] == "Line", s["surfaces"]
