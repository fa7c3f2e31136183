"""The KMP at the ends of the phase (s = 0 and s = 1): what the thesis' settings give.

With demonstrations linear in the phase the mean meets their ends and the tube is as wide
there as in the middle — no phase-normalisation, extrapolation or regularisation effect. With
a hold followed by a minimum-jerk move (what a demonstration that waits, then reaches and
slows down looks like against its DTW phase), the 2-component GMM of §7.4.1 puts one linear
component on the whole move: its GMR mean runs past the demonstrations' slow end and the
mixture widens the covariance at both ends; the KMP follows that reference. More components
remove it. (docs/kmp.md, "At the ends of the phase".)
"""

from __future__ import annotations

import numpy as np
import pytest

from sctlearn.kmp import KMP
from sctlearn.kmp.reference import gmm_reference


def _min_jerk(u):
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def _demos(kind: str, n_demos: int = 6, seed: int = 0):
    rng = np.random.default_rng(seed)
    phases, values = [], []
    for h in range(n_demos):
        s = np.linspace(0.0, 1.0, 200 + 10 * h)
        u = s if kind == "line" else _min_jerk(np.clip((s - 0.25) / 0.75, 0.0, 1.0))
        x = np.c_[-0.45 + 0.3 * u, -0.15 + 0.15 * u, 0.05 + 0.0 * s]
        phases.append(s)
        values.append(x + rng.normal(0, 0.002, 3) + rng.normal(0, 0.001, x.shape))
    return phases, values


def _fit(kind: str, n_components: int):
    phases, values = _demos(kind)
    ref = gmm_reference(phases, values, n_components=n_components)
    kmp = KMP().fit_reference(ref.s, ref.mu, ref.sigma)
    mean, cov = kmp.predict(np.array([0.0, 0.5, 1.0]))
    std = np.sqrt([np.linalg.eigvalsh(c).max() for c in cov])
    ends = np.mean([v[0] for v in values], axis=0), np.mean([v[-1] for v in values], axis=0)
    return ref, mean, std, ends


def test_linear_demonstrations_end_where_they_end_with_an_even_tube():
    _, mean, std, (start, end) = _fit("line", 2)
    assert np.linalg.norm(mean[0] - start) < 0.002
    assert np.linalg.norm(mean[2] - end) < 0.002
    assert max(std[0], std[2]) < 1.3 * std[1]


def test_two_components_overshoot_a_slow_end_and_widen_the_ends():
    ref, mean, std, (start, end) = _fit("hold", 2)
    over = np.linalg.norm(mean[2] - end)
    assert over > 0.03  # the linear component runs past the slow end (5.6 cm here)
    np.testing.assert_allclose(mean[2], ref.mu[-1], atol=1e-3)  # the KMP follows the GMR
    assert np.linalg.norm(mean[0] - start) < 0.005  # the hold has its own component
    assert std[0] > 1.2 * std[1] and std[2] > 1.2 * std[1]


@pytest.mark.parametrize("n_components", [3, 4])
def test_more_components_follow_the_slow_end(n_components):
    _, mean, _, (_, end) = _fit("hold", n_components)
    assert np.linalg.norm(mean[2] - end) < 0.012
