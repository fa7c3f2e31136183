"""CMA-ES adapter, costs, reproducibility and bad input of the fitter."""

from __future__ import annotations

import os

import numpy as np
import pytest

from sctlearn import se3
from sctlearn.constraints import FIT_SURFACES, FIT_VOLUMES, Line, Plane, Prismatic
from sctlearn.errors import ArgumentError, DataError, FitError, ModelError
from sctlearn.fit.cmaes import CMAResult, minimize
from sctlearn.fit.fitting import fit_model, model_cost, population_cost
from sctlearn.fit.pipeline import SegmentInput, fit_segments, parse_models
from sctlearn.fit.specs import FitData, get_spec
from sctlearn.fit.synthetic import make_segment


def test_cmaes_is_quiet_seeded_and_leaves_global_rng(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    state = np.random.get_state()[1].copy()  # noqa: NPY002 - checking it is untouched
    target = np.array([0.3, -1.0, 2.0])

    def f(X):
        assert X.ndim == 2  # the whole population in one call
        return np.sum((X - target) ** 2, axis=1)

    a = minimize(f, np.zeros(3), 0.5, random_state=7)
    b = minimize(f, np.zeros(3), 0.5, random_state=7)
    c = minimize(f, np.zeros(3), 0.5, random_state=8)
    assert isinstance(a, CMAResult)
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.x, c.x)
    np.testing.assert_allclose(a.x, target, atol=1e-3)
    with pytest.raises(AttributeError):
        a.fun = 0.0  # frozen
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""
    assert os.listdir(tmp_path) == []  # no outcmaes/ files
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002


def test_cmaes_treats_non_finite_values_as_failures():
    def f(X):
        v = np.sum(X**2, axis=1)
        return np.where(X[:, 0] > 0.5, np.nan, v)

    r = minimize(f, np.full(2, -1.0), 0.3, random_state=0)
    assert np.isfinite(r.fun) and r.fun < 1e-4


def test_population_cost_equals_model_cost_and_looped(rng):
    seg = make_segment("Prismatic", random_state=3)
    data = FitData.from_poses(seg.poses)
    spec = get_spec("Prismatic")
    x0, stds = spec.start(data, rng, 0)
    X = x0 + 0.05 * rng.standard_normal((6, len(x0))) * stds
    batch = population_cost(spec, X, data, alpha=0.2)
    looped = []
    for x in X:
        kw = spec.kwargs(x, data)
        m = Prismatic(kw["point"], kw["direction"], se3.quaternions_from_matrices(kw["R_ref"]))
        looped.append(model_cost(m, seg.poses, alpha=0.2))
    np.testing.assert_allclose(batch, looped, rtol=1e-10)
    # eq. 6.2 by hand for one candidate: mean Dist(H, project(H))
    m = Line([0, 0, 0], [1, 0, 0])
    P = seg.poses
    manual = np.mean(np.linalg.norm(P[:, 1:3, 3], axis=1))
    assert model_cost(m, P) == pytest.approx(manual)


def test_volume_cost_adds_beta_volume():
    seg = make_segment("Cone", random_state=1)
    f = fit_model("Cone", seg.poses, restarts=1, random_state=0)
    d = np.mean(f.model.distance(seg.poses))
    assert f.cost == pytest.approx(d + 0.4 * f.model.volume())
    assert model_cost(f.model, seg.poses, beta=0.0) == pytest.approx(d)


def test_fit_is_reproducible_and_jobs_independent():
    seg = make_segment("Line", random_state=2)
    a = fit_model("Line", seg.poses, restarts=2, random_state=5)
    b = fit_model("Line", seg.poses, restarts=2, random_state=5)
    assert a.model.get_params() == b.model.get_params()
    segs = [SegmentInput(0, seg.poses)]
    r1 = fit_segments(segs, models="Line,Cone", restarts=2, seed=3, jobs=1)
    r2 = fit_segments(segs, models="Line,Cone", restarts=2, seed=3, jobs=2)
    for k in ("surfaces", "volumes"):
        assert [r["params"] for r in r1.segments[0][k]] == [r["params"] for r in r2.segments[0][k]]


def test_fit_model_recovers_a_plane():
    seg = make_segment("Plane", random_state=4)
    fit = fit_model("Plane", seg.poses, restarts=2, random_state=0)
    assert fit.cost < 0.003
    assert abs(abs(fit.model.normal @ seg.truth.normal) - 1) < 1e-3


# ----------------------------------------------------------------------------- bad input
def _line_poses(n=20):
    p = np.outer(np.linspace(0, 0.3, n), [1.0, 0.5, 0.0])
    return se3.make_pose(None, p)


def test_too_few_points_skips_model_with_reason():
    H = _line_poses(2)
    rep = fit_segments([SegmentInput(0, H)], models="Line,Plane,Cone", restarts=1)
    seg = rep.segments[0]
    assert [r["model"] for r in seg["surfaces"]] == ["Line"]
    reasons = {s["model"]: s["reason"] for s in seg["skipped"]}
    assert reasons["Plane"] == "Plane: needs at least 3 poses, the segment has 2"
    assert "Cone: needs at least 3 poses" in reasons["Cone"]
    with pytest.raises(FitError, match="Plane: needs at least 3 poses, the segment has 2"):
        fit_model("Plane", H, restarts=1)


def test_identical_points_give_fit_error():
    H = se3.make_pose(None, np.tile([0.1, 0.2, 0.3], (30, 1)))
    for name in ("Line", "Plane", "Cone", "AxialRotation"):
        with pytest.raises(FitError, match=f"{name}: all 30 poses are at the same position"):
            fit_model(name, H, restarts=1)


def test_collinear_points_give_fit_error_for_a_plane():
    H = _line_poses()
    for name in ("Plane", "Planar", "ArcCircle"):
        with pytest.raises(FitError, match=f"{name}: the 20 positions are collinear"):
            fit_model(name, H, restarts=1)
    # a line through collinear points is fine
    assert fit_model("Line", H, restarts=1).cost < 1e-6


def test_nan_gives_data_error():
    H = _line_poses()
    H[3, 0, 3] = np.nan
    with pytest.raises(DataError, match="poses: 1 of 20 poses contain NaN or inf"):
        fit_model("Line", H, restarts=1)
    with pytest.raises(DataError, match="NaN"):
        fit_segments([SegmentInput(0, H)], models="Line", restarts=1)


def test_unknown_model_lists_valid_names():
    with pytest.raises(ModelError, match=r"unknown constraint model 'Cube' \(valid: ArcCircle,"):
        parse_models("Plane,Cube")
    with pytest.raises(ModelError, match="unknown constraint model 'Torus'"):
        fit_model("Torus", _line_poses())
    with pytest.raises(FitError, match=r"Sphere cannot be fitted \(fittable: Plane,"):
        parse_models("sphere")
    assert parse_models("prismatic, axial_rotation") == ("Prismatic", "AxialRotation")


def test_position_only_data_skips_orientation_models():
    seg = make_segment("Line", random_state=1)
    H = se3.make_pose(None, seg.poses[:, :3, 3])
    surfaces = ",".join(FIT_SURFACES)  # (the volumes have nothing to skip here)
    rep = fit_segments([SegmentInput(0, H, has_orientation=False)], models=surfaces, restarts=1)
    s = rep.segments[0]
    assert s["position_only"] is True
    skipped = {x["model"] for x in s["skipped"]}
    assert skipped == {"Planar", "Prismatic", "AxialRotation"}
    assert all("position-only" in x["reason"] for x in s["skipped"])
    assert s["suggested"]["surface"] == "Line"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"restarts": 0}, "restarts must be >= 1"),
        ({"alpha": -1.0}, "alpha must be finite and >= 0"),
        ({"beta": float("nan")}, "beta must be finite and >= 0"),
        ({"projection": "around"}, "fit: projection must be one of"),
    ],
)
def test_bad_options(kwargs, message):
    with pytest.raises((ArgumentError, ModelError), match=message):
        fit_model("Line", _line_poses(), **kwargs)


@pytest.mark.parametrize("name", FIT_SURFACES + FIT_VOLUMES)
@pytest.mark.parametrize("projection", ["inside", "surface"])
def test_population_cost_matches_the_built_model(name, projection, rng):
    """The fitter's batched cost of a candidate equals eq. 6.2/6.3 of the model it becomes."""
    from sctlearn.fit.fitting import build_model

    seg = make_segment("AxialRotation" if name != "Cone" else "Cone", random_state=2)
    data = FitData.from_poses(seg.poses)
    spec = get_spec(name)
    x0, stds = spec.start(data, rng, 1)
    X = x0 + 0.1 * rng.standard_normal((5, len(x0))) * stds
    batch = population_cost(spec, X, data, alpha=0.2, beta=0.4, projection=projection)
    for x, c in zip(X, batch, strict=True):
        m = build_model(name, spec.finalize(spec.kwargs(x, data), data), projection)
        assert model_cost(m, seg.poses, alpha=0.2, beta=0.4) == pytest.approx(c, rel=1e-9)


def test_every_model_skipped_is_a_fit_error_with_the_reasons():
    with pytest.raises(
        FitError,
        match=r"every model was skipped: segment 0: Line: needs at "
        r"least 2 poses, the segment has 0; segment 0: Cone: needs at least 3",
    ):
        fit_segments([SegmentInput(0, np.zeros((0, 4, 4)))], models="Line,Cone", restarts=1)
    # one fittable segment is enough: the other keeps its reasons
    seg = make_segment("Line", random_state=0)
    rep = fit_segments(
        [SegmentInput(0, np.zeros((0, 4, 4))), SegmentInput(1, seg.poses)],
        models="Line",
        restarts=1,
    )
    assert rep.segments[0]["surfaces"] == [] and rep.segments[0]["suggested"]["surface"] is None
    assert rep.segments[1]["suggested"]["surface"] == "Line"


def test_lockstep_stops_duplicate_restarts_and_matches_single_runs():
    """M runs in lockstep: the same optimum as one run each, and runs that converge to an
    optimum another run found stop early (fewer evaluations than the budget)."""
    from sctlearn.fit.cmaes import minimize_lockstep

    target = np.array([0.3, -1.0, 2.0, 0.5])

    def f(X):
        assert X.ndim == 2
        return np.sum(((X - target) * [1, 2, 3, 4]) ** 2, axis=1)

    x0 = np.random.default_rng(0).standard_normal((6, 4))
    rngs = [np.random.default_rng(k) for k in range(6)]
    r = minimize_lockstep(f, x0, 1.0, rngs=rngs, maxfevals=5000, tolfun=1e-12, tolx=1e-8)
    np.testing.assert_allclose(r.x, np.broadcast_to(target, r.x.shape), atol=1e-4)
    one = minimize_lockstep(
        f, x0[2:3], 1.0, rngs=[np.random.default_rng(2)], maxfevals=5000, tolfun=1e-12, tolx=1e-8
    )
    np.testing.assert_array_equal(one.x[0], r.x[2])  # a run does not depend on the others
    rngs = [np.random.default_rng(k) for k in range(6)]
    d = minimize_lockstep(
        f,
        x0,
        1.0,
        rngs=rngs,
        maxfevals=5000,
        tolfun=1e-12,
        tolx=1e-8,
        same=lambda a, b: np.linalg.norm(a - b, axis=1) < 1e-2,
        dup_step=0.1,
    )
    assert "duplicate" in d.stop and d.nfev.sum() < r.nfev.sum()
    assert d.fun.min() < 1e-10
    # anchors: a zero step keeps a coordinate fixed
    a = minimize_lockstep(
        f,
        np.array([[0.0, 0.0, 0.0, 7.0]]),
        1.0,
        stds=[1, 1, 1, 0],
        rngs=[np.random.default_rng(0)],
        maxfevals=3000,
    )
    assert a.x[0, 3] == 7.0


def test_noise_estimate_recovers_the_generator_noise():
    from sctlearn.fit.specs import noise_estimate

    seg = make_segment("Plane", noise_pos=0.003, noise_rot_deg=2.0, random_state=1)
    sp, sr = noise_estimate(seg.poses[:, :3, 3], seg.poses[:, :3, :3])
    assert sp == pytest.approx(0.003, rel=0.15)
    assert np.rad2deg(sr) == pytest.approx(2.0, rel=0.15)
    clean = np.concatenate(seg.clean)
    sp0, sr0 = noise_estimate(clean[:, :3, 3], clean[:, :3, :3])
    assert sp0 < 5e-4 and np.rad2deg(sr0) < 0.3


def test_models_describe_geometry_and_fit_model_fits_them():
    """No constraints -> fit import, no fit() overwriting a model's state;
    the models do not claim the scikit-learn estimator contract."""
    import subprocess
    import sys

    import sctlearn.constraints.base as base

    assert not hasattr(Plane(), "fit")
    assert "not scikit-learn estimators" in " ".join(base.__doc__.split())
    code = (
        "import sys, sctlearn.constraints; "
        "print(any(m.startswith('sctlearn.fit') for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    seg = make_segment("Line", random_state=3)
    fit = fit_model("Line", seg.poses, restarts=2, random_state=0)
    assert isinstance(fit.model, Line) and fit.cost > 0


MATRIX_CASES = [(m, "inside") for m in ("Plane", "Line", "Planar", "Prismatic", "ArcCircle")]
MATRIX_CASES += [(m, p) for m in FIT_VOLUMES for p in ("inside", "surface", "outside")]


@pytest.mark.parametrize(("name", "projection"), MATRIX_CASES)
@pytest.mark.parametrize("spread", [0.5, 3.0])
def test_matrix_distances_equal_the_kernel_cost(name, projection, spread):
    """Every model but AxialRotation scores populations from matrix products (volumes and
    circles in their axial half-planes); the cost is the kernel's eq. 6.2 / 6.3 (projection,
    then eq. 6.1 with α, plus β·V) to rounding, also far from the start (spread 3:
    orientations, directions and axes far off)."""
    from sctlearn.constraints import get_model_class

    cls = get_model_class(name)
    seg = make_segment(name, random_state=11)
    data = FitData.from_poses(seg.poses)
    spec = get_spec(name)
    rng = np.random.default_rng(0)
    x0, st = spec.start(data, rng, 0)
    X = x0 + spread * rng.standard_normal((25, len(x0))) * np.maximum(st, 0.3 * (st > 0))
    arrays = spec.decode(X, data)
    mode = {"mode": projection} if cls.kind == "volume" else {}
    p2, R2 = cls._kernel(data.p_fit, data.R_fit, **arrays, **mode)
    ref = np.linalg.norm(p2 - data.p_fit, axis=-1)
    if R2 is not None:
        ref = ref + 0.2 * se3.relative_angle(R2, data.R_fit)
    ref = ref.mean(axis=-1)
    if cls.kind == "volume":
        ref = ref + 0.4 * spec.volume(arrays)
    cost = population_cost(spec, X, data, alpha=0.2, beta=0.4, projection=projection)
    np.testing.assert_allclose(cost, ref, rtol=0, atol=1e-10)
    assert get_spec("AxialRotation").distances({}, data.p, data.R, 0.2) is None
