"""Fixtures of the KMP tests."""

from __future__ import annotations

import pytest
from kmp_data import correlated_reference, synthetic_demos


@pytest.fixture
def demos(rng):
    return synthetic_demos(rng)


@pytest.fixture
def corr_ref(rng):
    return correlated_reference(rng)
