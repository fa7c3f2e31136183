"""Compare decoded demonstrations with tolerances (never float bytes).

Importable from every test module (like ``cli_checks``).
"""

from __future__ import annotations

import numpy as np

#: Regression tolerances for decoded recordings. Floats may differ in the last bit between
#: CPUs (Intel vs AMD, AVX2 vs AVX-512) and library builds, so files are compared by decoded
#: content, never by bytes: poses to 1e-9 m (and 1e-9 in the rotation entries), wrench to
#: 1e-6 N (N·m), timestamps to 1 ns.
POSE_ATOL = 1e-9
WRENCH_ATOL = 1e-6
TIME_ATOL = 1e-9


def assert_demos_close(a, b) -> None:
    """Assert two :class:`~sctlearn.io.Demonstration` objects agree within the tolerances."""
    assert a.n == b.n, f"{a.n} vs {b.n} samples"
    assert a.frame == b.frame and a.has_orientation == b.has_orientation
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=TIME_ATOL)
    np.testing.assert_allclose(a.poses, b.poses, rtol=0, atol=POSE_ATOL)
    assert (a.wrench is None) == (b.wrench is None)
    if a.wrench is not None:
        np.testing.assert_allclose(a.wrench, b.wrench, rtol=0, atol=WRENCH_ATOL)
    assert (a.gripper is None) == (b.gripper is None)
    if a.gripper is not None:
        np.testing.assert_allclose(a.gripper, b.gripper, rtol=0, atol=POSE_ATOL)
    np.testing.assert_allclose(a.triggers, b.triggers, rtol=0, atol=TIME_ATOL)
    assert sorted(a.objects) == sorted(b.objects)
    for name in a.objects:
        np.testing.assert_allclose(a.objects[name], b.objects[name], rtol=0, atol=POSE_ATOL)
