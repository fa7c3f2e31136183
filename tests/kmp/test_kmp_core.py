"""KMP numerical core: parity with a dense implementation, limits, via-points, null space."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from kmp_dense import DenseKMP

from sctlearn.errors import DataError, DataWarning, FitError, ModelError
from sctlearn.kmp import KMP, PATTERNS, Adaptation, gmm_reference, pattern_actions
from sctlearn.kmp.nullspace import accumulate_commands, displacement_action, split_command

# parity with the dense implementation: exact maths, differences are round-off of solving
# K + λΣ (condition number ~1e6 here) -> 1e-8 relative to the scale of the values
TOL = 1e-8


def _scale(x):
    return max(float(np.abs(x).max()), 1e-300)


@pytest.mark.parametrize("kernel", ["matern52", "rbf"])
@pytest.mark.parametrize(
    "params", [{}, {"length_scale": 0.1, "h": 2.0, "lambda1": 0.1, "lambda2": 1.0, "alpha": 0.5}]
)
def test_mean_and_cov_equal_dense(corr_ref, kernel, params):
    s, mu, sigma = corr_ref
    kmp = KMP(kernel=kernel, **params).fit_reference(s, mu, sigma)
    p = {"length_scale": 0.2, "h": 1.0, "lambda1": 0.25, "lambda2": 0.25, "alpha": 0.75}
    p.update(params)
    dense = DenseKMP(
        s, mu, sigma, kernel, p["length_scale"], p["h"], p["lambda1"], p["lambda2"], p["alpha"]
    )
    q = np.linspace(0, 1, 37)
    mean, cov = kmp.predict(q)
    dmean = np.array([dense.mean(x) for x in q])
    dcov = np.array([dense.cov(x) for x in q])
    assert mean.shape == (37, 3) and cov.shape == (37, 3, 3)
    assert np.abs(mean - dmean).max() <= TOL * _scale(dmean)
    # eq. 7.2 subtracts two terms of size α h² to get values ~1e-4 smaller: the round-off of
    # either implementation is relative to α h², not to the result
    assert np.abs(cov - dcov).max() <= TOL * p["alpha"] * p["h"] ** 2


@pytest.mark.parametrize("decorrelate", [True, False])
def test_null_space_actions_equal_dense(corr_ref, decorrelate):
    """eq. 7.3 / 7.6 / 7.7 / 7.8 against the literal formulas with selection matrices S̄_j."""
    s, mu, sigma = corr_ref
    kmp = KMP().fit_reference(s, mu, sigma)
    dense = DenseKMP(s, mu, sigma)
    sh, xi = pattern_actions(0.4, [0.3, -0.2, 0.1], "smooth")
    kmp.add_actions(sh, xi, decorrelate=decorrelate)
    dense.actions = [(a, b, decorrelate) for a, b in zip(sh, xi, strict=True)]
    q = np.linspace(0, 1, 23)
    dmean = np.array([dense.mean(x) for x in q])
    assert np.abs(kmp.predict_mean(q) - dmean).max() <= TOL * _scale(dmean)


def test_batched_equals_looped(corr_ref):
    s, mu, sigma = corr_ref
    kmp = KMP().fit_reference(s, mu, sigma)
    q = np.array([0.0, 0.013, 0.5, 0.999, 1.0])
    mean, cov = kmp.predict(q)
    for i, x in enumerate(q):
        m1, c1 = kmp.predict([x])
        np.testing.assert_allclose(m1[0], mean[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(c1[0], cov[i], rtol=0, atol=1e-12)


def test_lambda1_to_zero_approaches_gmr_means(demos):
    phases, values = demos
    ref = gmm_reference(phases, values)
    errs = []
    for lam in (1e-1, 1e-3, 1e-5):
        kmp = KMP(lambda1=lam).fit_reference(ref.s, ref.mu, ref.sigma)
        errs.append(float(np.abs(kmp.predict_mean(ref.s) - ref.mu).max()))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-6  # metres; exact interpolation in the limit


def test_fit_through_gmm_recovers_generator(demos):
    phases, values = demos
    kmp = KMP().fit(phases, values, n_components=5)
    assert kmp.n_inputs_ == 100 and kmp.n_dims_ == 3 and kmp.reference_.n_components == 5
    s = np.linspace(0, 1, 50)
    truth = np.column_stack([0.3 * s, 0.1 * np.sin(3 * s), 0.05 * s**2])
    offset = np.mean([v.mean(0) for v in values], 0) - truth.mean(0)
    # five components on a curve of 0.3 m, 5 demos with 5 mm offsets (their mean is known to
    # ~2 mm) and 1 mm noise, smoothing at the ends of [0, 1]: within 8 mm
    assert np.abs(kmp.predict_mean(s) - truth - offset).max() < 0.008


@pytest.mark.parametrize("mode", ["extend", "replace"])
def test_via_point_is_passed_within_1mm(corr_ref, mode):
    s, mu, sigma = corr_ref
    kmp = KMP().fit_reference(s, mu, sigma)
    sb = np.array([0.37, 0.8])
    target = kmp.predict_mean(sb) + np.array([[0.05, -0.03, 0.02], [-0.02, 0.04, 0.0]])
    new = kmp.with_via_points(sb, target, mode=mode)
    assert np.linalg.norm(new.predict_mean(sb) - target, axis=1).max() < 1e-3
    # the original is untouched
    assert np.linalg.norm(kmp.predict_mean(sb) - target, axis=1).min() > 0.01
    # a via-point narrows the covariance there (§7.2.2)
    c0 = np.trace(kmp.predict_cov(sb), axis1=1, axis2=2)
    c1 = np.trace(new.predict_cov(sb), axis1=1, axis2=2)
    assert np.all(c1 < 0.5 * c0)


def test_via_point_bad_mode(corr_ref):
    kmp = KMP().fit_reference(*corr_ref)
    with pytest.raises(ModelError, match="via-point mode"):
        kmp.with_via_points([0.5], [[0, 0, 0]], mode="insert")


def test_decorrelated_action_moves_only_its_dof(corr_ref):
    """Fig. 7.10: decorrelated (eq. 7.6) vs the original NS-KMP (eq. 7.3)."""
    s, mu, sigma = corr_ref
    base = KMP().fit_reference(s, mu, sigma)
    q = np.linspace(0, 1, 200)
    m0 = base.predict_mean(q)
    xi = np.array([[100.0, 0.0, 0.0]])  # the soft projector scales ξ̂ by the variance (~1e-4)
    dec = base.copy().add_actions([0.5], xi, decorrelate=True)
    orig = base.copy().add_actions([0.5], xi, decorrelate=False)
    d_dec = dec.predict_mean(q) - m0
    d_orig = orig.predict_mean(q) - m0
    assert np.abs(d_dec[:, 1:]).max() < 1e-9
    assert np.abs(d_dec[:, 0]).max() > 1e-3  # it does move x by millimetres
    assert np.abs(d_orig[:, 1:]).max() > 1e-4  # correlations leak into y, z
    # same effect on the acted DoF up to the correlation terms; covariance untouched
    np.testing.assert_allclose(dec.predict_cov(q), base.predict_cov(q), rtol=0, atol=1e-15)


def test_action_is_local_and_scaled_by_variance(rng):
    """The soft projector moves the mean near ŝ, more where the variance is higher."""
    s = np.linspace(0, 1, 60)
    mu = np.zeros((60, 1))
    var = np.where(s < 0.5, 1e-4, 1e-2)
    sigma = var[:, None, None] * np.ones((60, 1, 1))
    kmp = KMP().fit_reference(s, mu, sigma)
    low = kmp.copy().add_actions([0.25], [[1.0]]).predict_mean([0.25, 0.9])
    high = kmp.copy().add_actions([0.75], [[1.0]]).predict_mean([0.75, 0.1])
    assert high[0, 0] > 5 * low[0, 0] > 0
    assert abs(low[1, 0]) < 0.1 * low[0, 0] and abs(high[1, 0]) < 0.1 * high[0, 0]


def test_patterns_are_data():
    assert {n: p.size for n, p in PATTERNS.items()} == {
        "single": 1,
        "smooth": 9,
        "wide": 11,
        "spaced": 7,
    }
    sh, xi = pattern_actions(0.5, [1.0, 0, 0], "smooth")
    assert sh.shape == (9,) and np.isclose(xi[:, 0].max(), 1.0)
    np.testing.assert_allclose(sorted(sh), [0.42, 0.44, 0.46, 0.48, 0.5, 0.52, 0.54, 0.56, 0.58])
    sh, _ = pattern_actions(0.01, [1.0, 0, 0], "smooth")
    assert sh.min() >= 0 and sh.shape == (5,)  # actions outside [0, 1] dropped
    with pytest.raises(ModelError, match="unknown deformation pattern"):
        pattern_actions(0.5, [1, 0, 0], "zigzag")


def test_split_command_rule():
    t = np.array([1.0, 0, 0])
    par, perp = split_command([1.0, 0.5, 0], t)
    np.testing.assert_allclose(par, [1, 0, 0])
    np.testing.assert_allclose(perp, [0, 0, 0])  # ‖u∥‖ > ‖u⊥‖: u⊥ nullified
    par, perp = split_command([0.2, 0.5, 0.1], t)
    np.testing.assert_allclose(perp, [0, 0.5, 0.1])


def test_eq_7_4_and_7_5():
    xi = accumulate_commands([[1.0, 0, 0], [1.0, 2.0, 0]], 0.5)
    np.testing.assert_allclose(xi, [1.0, 1.0, 0])
    with pytest.warns(DataWarning, match="NaN or inf ignored"):
        xi = accumulate_commands([[1.0, 0, 0], [np.nan, 0, 0], [np.inf, 1, 1]], 0.1)
    np.testing.assert_allclose(xi, [0.1, 0, 0])
    np.testing.assert_allclose(displacement_action([1, 2, 3], [1, 1, 1]), [0, 1, 2])


def test_adaptation_session(corr_ref):
    s, mu, sigma = corr_ref
    kmp = KMP().fit_reference(s, mu, sigma)
    ad = Adaptation(kmp, s_hat=0.2, pattern="smooth")
    t = ad.tangent(0.2)
    # along the directrix: ŝ moves, no modulation
    assert not ad.step(0.1 * t / np.linalg.norm(t), 0.1)
    assert ad.s_hat > 0.2 and ad.model.action_s_.size == 0
    # across it: a pattern of 9 actions around ŝ
    n = np.cross(t, [0, 0, 1.0])
    assert ad.step(0.1 * n / np.linalg.norm(n), 0.1)
    assert ad.model.action_s_.size == 9
    # NaN / inf: ignored with a warning, the model unchanged
    before = ad.model.predict_mean(s)
    with pytest.warns(DataWarning, match="NaN or inf was ignored"):
        assert not ad.step([np.nan, 0, 0], 0.1)
    with pytest.warns(DataWarning):
        assert not ad.step([np.inf, 1, 0], 0.1)
    np.testing.assert_array_equal(ad.model.predict_mean(s), before)
    # the original model is never modified
    assert kmp.action_s_.size == 0


def test_query_outside_unit_interval_is_an_error(corr_ref):
    kmp = KMP().fit_reference(*corr_ref)
    with pytest.raises(DataError, match=r"phase outside \[0, 1\]"):
        kmp.predict([0.5, 1.2])
    with pytest.raises(DataError, match=r"phase outside"):
        kmp.predict_mean([-0.01])
    with pytest.raises(DataError, match="NaN"):
        kmp.predict([np.nan])
    # round-off is clamped
    m, _ = kmp.predict([1.0 + 1e-12, -1e-12])
    np.testing.assert_allclose(m, kmp.predict_mean([1.0, 0.0]), atol=1e-12)


def test_fewer_demos_than_components(demos):
    phases, values = demos
    with pytest.raises(FitError) as exc:
        KMP().fit(phases[:2], values[:2], n_components=3)
    assert str(exc.value) == (
        "2 demonstrations for 3 GMM components: need at least as many demonstrations as components"
    )


def test_non_pd_covariances_are_regularised(corr_ref):
    s, mu, sigma = corr_ref
    bad = sigma.copy()
    bad[5] = np.diag([1e-4, 0.0, -1e-6])  # singular and indefinite
    with pytest.warns(DataWarning, match="not positive definite"):
        kmp = KMP().fit_reference(s, mu, bad)
    assert np.all(np.linalg.eigvalsh(kmp.sigma_[5]) > 0)
    mean, cov = kmp.predict(np.linspace(0, 1, 11))
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))
    # already positive definite covariances are kept as they are, silently
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        kmp = KMP().fit_reference(s, mu, sigma)
    np.testing.assert_allclose(kmp.sigma_, sigma, atol=1e-18)


def test_mixed_task_demo_warns(demos, rng):
    phases, values = demos
    s = np.linspace(0, 1, 100)
    other = np.column_stack([-0.2 * s, 0.3 * np.cos(4 * s), 0.2 + 0 * s])
    with pytest.warns(DataWarning, match="another task mixed in"):
        gmm_reference([*phases, s], [*values, other])


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"kernel": "cubic"}, "unknown KMP kernel"),
        ({"lambda1": 0}, "lambda1 must be positive"),
        ({"length_scale": -1}, "length_scale must be positive"),
        ({"alpha": "x"}, "alpha must be"),
    ],
)
def test_bad_parameters(corr_ref, kwargs, fragment):
    with pytest.raises(ModelError, match=fragment):
        KMP(**kwargs).fit_reference(*corr_ref)


def test_bad_shapes(corr_ref):
    s, mu, sigma = corr_ref
    with pytest.raises(DataError, match="sigma: expected shape"):
        KMP().fit_reference(s, mu, sigma[:, :2, :2])
    with pytest.raises(DataError, match="xi_hat: NaN"):
        KMP().fit_reference(s, mu, sigma).add_actions([0.5], [[np.nan, 0, 0]])
    with pytest.raises(ModelError, match="not fitted"):
        KMP().predict([0.5])


def test_repeated_actions_merge(corr_ref):
    """Linearity: two actions at one phase equal one with the summed modulation."""
    kmp = KMP().fit_reference(*corr_ref)
    q = np.linspace(0, 1, 31)
    twice = kmp.copy().add_actions([0.4], [[1.0, 2.0, 3.0]]).add_actions([0.4], [[2.0, 0, -1]])
    once = kmp.copy().add_actions([0.4], [[3.0, 2.0, 2.0]])
    assert twice.action_s_.size == 1
    np.testing.assert_allclose(twice.predict_mean(q), once.predict_mean(q), rtol=0, atol=1e-14)


def test_tight_demos_with_one_other_start_do_not_warn(rng):
    """One task demonstrated to the millimetre, one demonstration starting 4 cm aside: 5x
    farther from the mean than the others, but not far on the scale of the 0.3 m motion."""
    s = np.linspace(0, 1, 120)
    line = np.column_stack([0.3 * s, 0.1 * s, 0 * s])
    values = [line + 0.0005 * rng.normal(size=line.shape) for _ in range(8)]
    values[3] = values[3] + np.outer(np.clip(1 - 1.5 * s, 0, 1), [0.0, 0.0, 0.04])
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        gmm_reference([s] * 8, values)
