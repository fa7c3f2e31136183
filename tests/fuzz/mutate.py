"""Seeded mutations of documents (parsed JSON/YAML trees) and of raw bytes, for fuzz tests.

Every mutator takes a ``numpy.random.Generator`` so a failing case is reproduced from its seed.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def cases(default: int) -> int:
    """Cases per input kind: ``SCTLEARN_FUZZ_CASES`` if set (the slow run uses 10 000)."""
    return int(os.environ.get("SCTLEARN_FUZZ_CASES", default))


#: Values swapped in for a node: wrong types, non-finite and absurd numbers, odd strings.
ODD_VALUES: tuple[Any, ...] = (
    None,
    True,
    0,
    -1,
    1e308,
    -1e308,
    1e30,
    float("nan"),
    float("inf"),
    float("-inf"),
    "",
    "x",
    ".inf",
    "1e6",
    [],
    [1, 2],
    [[1]],
    {},
    {"a": 1},
    "\udcff",  # a lone surrogate: not encodable as UTF-8
    2**70,
)


def _paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys / indices) to a node of ``tree``, the root included."""
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out += _paths(v, prefix + (i,))
    return out


def _get(tree: Any, path: tuple) -> Any:
    for k in path:
        tree = tree[k]
    return tree


def mutate_tree(tree: Any, rng: np.random.Generator, n: int = 1) -> Any:
    """A deep copy of ``tree`` with ``n`` random edits: a node replaced by an odd value, a
    number scaled or negated, a key deleted, a list emptied or duplicated, a node nested."""
    tree = copy.deepcopy(tree)
    for _ in range(n):
        paths = _paths(tree)
        path = paths[int(rng.integers(len(paths)))]
        if not path:
            if rng.random() < 0.5:
                tree = ODD_VALUES[int(rng.integers(len(ODD_VALUES)))]
            continue
        parent = _get(tree, path[:-1])
        key = path[-1]
        node = parent[key]
        op = int(rng.integers(7))
        if op == 0:
            parent[key] = copy.deepcopy(ODD_VALUES[int(rng.integers(len(ODD_VALUES)))])
        elif op == 1 and isinstance(node, (int, float)) and not isinstance(node, bool):
            parent[key] = node * float(rng.choice([-1.0, 0.0, 1e6, 1e-9, 1e300]))
        elif op == 2:
            del parent[key]
        elif op == 3 and isinstance(node, list):
            parent[key] = [] if rng.random() < 0.5 else node + copy.deepcopy(node)
        elif op == 4:
            parent[key] = [node] if rng.random() < 0.5 else {"x": node}
        elif op == 5 and isinstance(node, str):
            cut = node[: int(rng.integers(len(node) + 1))]
            parent[key] = cut + str(rng.choice(["$", ".", "[", "é"]))
        elif op == 6 and isinstance(parent, dict):
            parent[str(rng.choice(["bogus", "1", ""]))] = node
        else:
            parent[key] = copy.deepcopy(ODD_VALUES[int(rng.integers(len(ODD_VALUES)))])
    return tree


def mutations_of(tree: Any, most: int = 2) -> Callable[[np.random.Generator], Any]:
    """A case maker for :func:`run_cases`: ``tree`` with 1 to ``most`` random edits."""
    return lambda rng: mutate_tree(tree, rng, int(rng.integers(1, most + 1)))


def mutate_bytes(data: bytes, rng: np.random.Generator) -> bytes:
    """``data`` with one damage: bit flips, a truncation, a cut-out run, inserted non-UTF-8
    bytes, or a duplicated run."""
    b = bytearray(data)
    op = int(rng.integers(5))
    if not b:
        return bytes(rng.integers(0, 256, 8, dtype=np.uint8))
    if op == 0:
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(len(b)))
            b[i] ^= 1 << int(rng.integers(8))
    elif op == 1:
        b = b[: int(rng.integers(len(b)))]
    elif op == 2:
        i = int(rng.integers(len(b)))
        del b[i : i + int(rng.integers(1, 64))]
    elif op == 3:
        i = int(rng.integers(len(b) + 1))
        b[i:i] = bytes([0xFF, 0xFE, 0xC3])[: int(rng.integers(1, 4))]
    else:
        i = int(rng.integers(len(b)))
        b[i:i] = b[i : i + int(rng.integers(1, 64))]
    return bytes(b)


def run_cases(
    n: int,
    seed: int,
    make: Callable[[np.random.Generator], Any],
    call: Callable[[Any], Any],
    typed: tuple[type[BaseException], ...],
) -> list[tuple[int, str]]:
    """Run ``n`` cases; return ``(case, 'ExcType: message')`` for every exception not in
    ``typed`` (the non-typed failures the fuzz tests count)."""
    bad: list[tuple[int, str]] = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        case = make(rng)
        try:
            call(case)
        except typed:
            pass
        except Exception as exc:  # noqa: BLE001 - counting what escapes is the point
            bad.append((i, f"{type(exc).__name__}: {exc}"[:300]))
    return bad
