"""``tightest_threshold``: the smallest std threshold that keeps every demonstration inside."""

from __future__ import annotations

import numpy as np
import pytest
from kmp_data import synthetic_demos

from sctlearn.errors import FitError
from sctlearn.kmp import KMP
from sctlearn.kmp.cylinder import GeneralizedCylinder
from sctlearn.kmp.pipeline import inside_fractions, tightest_threshold


@pytest.fixture(scope="module")
def fitted():
    phases, values = synthetic_demos(np.random.default_rng(4))
    return KMP().fit(phases, values), values


def _worst(kmp, values, c):
    return inside_fractions(GeneralizedCylinder(kmp, std_threshold=c), values).min()


@pytest.mark.parametrize(("inside", "step"), [(0.95, 0.5), (0.8, 1.0), (1.0, 0.25)])
def test_smallest_grid_threshold_holding_every_demo(fitted, inside, step):
    kmp, values = fitted
    c = tightest_threshold(kmp, values, inside=inside, step=step)
    assert c / step == pytest.approx(round(c / step), abs=1e-9)
    assert _worst(kmp, values, c) >= inside
    assert _worst(kmp, values, c - step) < inside


def test_a_looser_requirement_gives_a_tighter_cylinder(fitted):
    kmp, values = fitted
    assert tightest_threshold(kmp, values, inside=0.5) <= tightest_threshold(kmp, values)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"inside": 0.0}, "inside must be in (0, 1]"),
        ({"inside": 1.5}, "inside must be in (0, 1]"),
        ({"step": 0.0}, "step > 0"),
        ({"max_threshold": 0.5}, "no std threshold up to 0.5 keeps 95 % of every demonstration"),
    ],
)
def test_bad_requests_are_fit_errors(fitted, kwargs, fragment):
    kmp, values = fitted
    with pytest.raises(FitError) as exc:
        tightest_threshold(kmp, values, **kwargs)
    assert fragment in str(exc.value)
