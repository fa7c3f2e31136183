"""The single-pose fast path of the rotation maps, for the inner loops of the SCT runtime and
the simulator.

:mod:`sctlearn.se3` holds the one set of rotation maps (``so3_exp``, ``so3_log``, Euler
angles, ``inv``) in plain numpy, with scalar paths for one rotation (no masks, no
broadcasting, the same numbers as the batched maps), so a loop that converts one rotation at
a time does not pay numpy's per-call cost. This module names them as the simulator and the
runtime import them: :func:`rot_log1` is the one-matrix logarithm; ``rot_exp`` (which takes
the scalar path for one vector itself) and ``rot_log`` are the batched maps.
``tests/test_se3.py`` checks the scalar and batched paths against each other near 0 and π.
"""

from __future__ import annotations

from sctlearn.se3 import _so3_log1 as rot_log1
from sctlearn.se3 import so3_exp as rot_exp
from sctlearn.se3 import so3_log as rot_log

__all__ = ["rot_log1", "rot_log", "rot_exp"]
