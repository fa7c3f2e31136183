"""Small helpers for user-facing text: counted nouns (``1 segment``, ``3 segments``)."""

from __future__ import annotations

__all__ = ["plural"]


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 segment"`` / ``"0 segments"`` / ``"3 segments"``.

    Parameters
    ----------
    n
        The count.
    word
        The singular noun.
    many
        The plural when it is not ``word + "s"`` (e.g. ``"indices"``).
    """
    return f"{n} {word if n == 1 else (many or word + 's')}"
