"""Kernelized Movement Primitives for SCT constraints (thesis Chapter 7).

- :mod:`~sctlearn.kmp.reference`: GMM/GMR reference distribution from aligned demos.
- :mod:`~sctlearn.kmp.kernels`: RBF and Matérn 5/2 kernels.
- :mod:`~sctlearn.kmp.kmp`: :class:`KMP` (eq. 7.1–7.2), via-points (§7.2.2).
- :mod:`~sctlearn.kmp.nullspace`: null-space actions (eq. 7.3, 7.6–7.8), patterns,
  modulation from user commands (eq. 7.4–7.5), :class:`Adaptation`.
- :mod:`~sctlearn.kmp.cylinder`: generalized cylinder active constraint and the λ_IM input
  scaling (§7.3.1, eq. 7.9), meshes.
- :mod:`~sctlearn.kmp.orientation`: position → orientation map through a k-d tree (§7.4.5).
- :mod:`~sctlearn.kmp.io`: ``*.kmp.npz`` model files.
"""

from __future__ import annotations

from sctlearn.kmp.kmp import KMP, check_phase
from sctlearn.kmp.nullspace import PATTERNS, Adaptation, pattern_actions
from sctlearn.kmp.orientation import OrientationMap
from sctlearn.kmp.reference import Reference, gmm_reference

__all__ = [
    "KMP",
    "check_phase",
    "Reference",
    "gmm_reference",
    "PATTERNS",
    "Adaptation",
    "pattern_actions",
    "OrientationMap",
]
