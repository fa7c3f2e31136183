"""Counted nouns in user-facing text."""

from __future__ import annotations

import pytest

from sctlearn._wording import plural


@pytest.mark.parametrize(
    ("n", "word", "many", "text"),
    [
        (1, "segment", None, "1 segment"),
        (0, "segment", None, "0 segments"),
        (2, "demonstration", None, "2 demonstrations"),
        (1, "index", "indices", "1 index"),
        (3, "index", "indices", "3 indices"),
    ],
)
def test_plural(n, word, many, text):
    assert plural(n, word, many) == text
