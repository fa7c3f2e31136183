"""Property tests: vectorised helpers against plain loops; invariants of candidates."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sctlearn.segment.align import dtw_numpy
from sctlearn.segment.candidates import Candidate, _hysteresis, enforce_min_length


def _hysteresis_loop(x, on, off):
    state, out = False, []
    for v in x:
        if v > on:
            state = True
        elif v < off:
            state = False
        out.append(state)
    return np.array(out, dtype=bool)


@settings(max_examples=200, deadline=None)
@given(
    arrays(np.float64, st.integers(1, 60), elements=st.floats(0, 10)),
    st.floats(0, 10),
    st.floats(0, 10),
)
def test_hysteresis_matches_loop(x, a, b):
    on, off = max(a, b), min(a, b)
    np.testing.assert_array_equal(_hysteresis(x, on, off), _hysteresis_loop(x, on, off))


def _dtw_loop(a, b):
    n, m = len(a), len(b)
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            c = float(np.sum((a[i - 1] - b[j - 1]) ** 2))
            D[i, j] = c + min(D[i - 1, j - 1], D[i - 1, j], D[i, j - 1])
    return np.sqrt(D[n, m])


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 12), st.integers(1, 12), st.integers(0, 2**31 - 1))
def test_dtw_numpy_cost_matches_loop(n, m, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(n, 2)), rng.normal(size=(m, 2))
    path, cost = dtw_numpy(a, b)
    assert abs(cost - _dtw_loop(a, b)) < 1e-12
    # the path is a monotone, connected walk from (0, 0) to (n-1, m-1) with that cost
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (n - 1, m - 1)
    steps = np.diff(path, axis=0)
    assert np.all((steps >= 0) & (steps <= 1)) and np.all(steps.sum(axis=1) >= 1)
    along = np.sqrt(np.sum((a[path[:, 0]] - b[path[:, 1]]) ** 2))
    assert abs(along - cost) < 1e-9


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0, 20), st.sampled_from(["curvature", "contact_on"]), st.floats(0, 3)),
        max_size=30,
    ),
    st.floats(0.1, 3),
)
def test_min_length_spacing(cands, min_length):
    t = np.linspace(0, 20, 2001)
    cs = [
        Candidate(0, int(round(x * 100)), float(t[int(round(x * 100))]), s, w) for x, s, w in cands
    ]
    kept = enforce_min_length(cs, t, min_length)
    times = np.array([c.time for c in kept])
    assert np.all(np.diff(times) >= min_length - 1e-9)
    assert np.all(times >= min_length - 1e-9) and np.all(20 - times >= min_length - 1e-9)
    # every dropped candidate conflicts with an end or with a kept one of higher priority
    for c in cs:
        if c in kept:
            continue
        near_end = c.time < min_length or 20 - c.time < min_length
        assert near_end or any(abs(c.time - k.time) < min_length for k in kept)
