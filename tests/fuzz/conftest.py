"""Fuzz tests: seeded mutations of the bundled inputs must give typed errors only.

``SCTLEARN_FUZZ_CASES`` sets the cases per input kind (the default suite runs a small seeded
budget; the ``slow`` run uses 10 000).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

REPO = Path(__file__).resolve().parents[2]


def cases(default: int) -> int:
    return int(os.environ.get("SCTLEARN_FUZZ_CASES", default))


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO
