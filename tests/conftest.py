"""Shared pytest fixtures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests never use the global NumPy RNG."""
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def repo_dir() -> Path:
    return REPO


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """``../shared`` beside the checkout; tests using it skip cleanly when it is absent."""
    if not SHARED.is_dir():
        pytest.skip("../shared is not present")
    return SHARED


@pytest.fixture(scope="session")
def samples_mcap(shared_dir: Path) -> Path:
    d = shared_dir / "samples" / "mcap"
    if not d.is_dir():
        pytest.skip("../shared/samples/mcap is not present")
    return d


@pytest.fixture(scope="session")
def datasets_dir(shared_dir: Path) -> Path:
    d = shared_dir / "datasets"
    if not d.is_dir():
        pytest.skip("../shared/datasets is not present")
    return d
