"""Safe parsing of the linear command expressions of input mappings (thesis §4.2.1).

A mapping entry is a linear expression of the command axes ``tx, ty, tz`` (u1, u2, u3 of
eq. 4.1), e.g. ``tx``, ``.5tx``, ``-0.2*ty``, ``0.5tx + 0.5ty`` or ``0``. The expression is
tokenised with a regular expression and never evaluated as code.
"""

from __future__ import annotations

import math
import re

import numpy as np
from numpy.typing import NDArray

__all__ = ["SYMBOLS", "ExpressionError", "parse_linear", "parse_mapping_row"]

#: Command symbols and their index in ``u``; ``u1..u3`` are accepted as aliases.
SYMBOLS: dict[str, int] = {"tx": 0, "ty": 1, "tz": 2, "u1": 0, "u2": 1, "u3": 2}

_TERM = re.compile(
    r"\s*([+-]?)\s*"  # sign
    r"((?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)?"  # optional coefficient
    r"\s*(\*)?\s*"  # optional '*'
    r"([A-Za-z_][A-Za-z_0-9]*)?\s*"  # optional symbol
)


class ExpressionError(ValueError):
    """A mapping entry that is not a linear expression of ``tx, ty, tz``."""


def parse_linear(expr: object) -> NDArray[np.float64]:
    """Coefficients ``(3,)`` of a linear expression in ``tx, ty, tz``.

    Parameters
    ----------
    expr
        A number (a constant; only ``0`` is allowed, since a constant term would move the
        robot without a command) or a string such as ``".5tx - 0.2*ty"``.

    Returns
    -------
    ndarray, shape (3,)
        ``c`` such that the entry's value is ``c @ u``.

    Raises
    ------
    ExpressionError
        On an unknown symbol, a syntax error, or a non-zero constant term.
    """
    if isinstance(expr, bool):
        raise ExpressionError(f"expected an expression of tx, ty, tz, got {expr!r}")
    if isinstance(expr, (int, float)):
        if not math.isfinite(float(expr)) or float(expr) != 0.0:
            raise ExpressionError(
                f"constant term {expr!r} would move the robot without a command (use 0)"
            )
        return np.zeros(3)
    if not isinstance(expr, str) or not expr.strip():
        raise ExpressionError(f"expected an expression of tx, ty, tz, got {expr!r}")
    text = expr.strip()
    coeffs = np.zeros(3)
    constant = 0.0
    pos = 0
    first = True
    while pos < len(text):
        m = _TERM.match(text, pos)
        if m is None or m.end() == pos:
            raise ExpressionError(f"cannot parse {expr!r} at {text[pos:]!r}")
        sign, num, star, sym = m.groups()
        if not first and not sign:
            raise ExpressionError(
                f"cannot parse {expr!r}: missing '+' or '-' before {text[pos:]!r}"
            )
        if num is None and sym is None:
            raise ExpressionError(f"cannot parse {expr!r} at {text[pos:]!r}")
        if star and (num is None or sym is None):
            raise ExpressionError(f"cannot parse {expr!r}: misplaced '*'")
        value = float(num) if num is not None else 1.0
        if sign == "-":
            value = -value
        if sym is None:
            constant += value
        else:
            if sym not in SYMBOLS:
                raise ExpressionError(f"unknown symbol {sym!r} in {expr!r} (valid: tx, ty, tz)")
            coeffs[SYMBOLS[sym]] += value
        pos = m.end()
        first = False
    if constant != 0.0:
        raise ExpressionError(f"constant term in {expr!r} would move the robot without a command")
    if not np.all(np.isfinite(coeffs)):
        raise ExpressionError(f"non-finite coefficient in {expr!r}")
    return coeffs


def parse_mapping_row(entries: object, n: int = 6) -> NDArray[np.float64]:
    """Matrix ``(n, 3)`` of a mapping list ``[x, y, z, rx, ry, rz]`` of linear expressions.

    Raises
    ------
    ExpressionError
        When ``entries`` is not a list of ``n`` expressions (the message names the entry).
    """
    if not isinstance(entries, (list, tuple)):
        raise ExpressionError(f"expected a list of {n} expressions, got {type(entries).__name__}")
    if len(entries) != n:
        raise ExpressionError(f"expected {n} entries [x, y, z, rx, ry, rz], got {len(entries)}")
    M = np.zeros((n, 3))
    for i, e in enumerate(entries):
        try:
            M[i] = parse_linear(e)
        except ExpressionError as exc:
            raise ExpressionError(f"entry {i}: {exc}") from None
    return M
