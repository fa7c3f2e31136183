"""Reusing known SCT states for new demonstrations (thesis §6.3.5, §6.4.2).

* :func:`~sctlearn.transfer.metrics.l_ac` (eq. 6.4) and
  :func:`~sctlearn.transfer.metrics.l_im_ac` (eq. 6.5, with the evolution strategy of
  Algorithm 3 in :mod:`~sctlearn.transfer.es`) compare a demonstrated segment with a state;
* :func:`~sctlearn.transfer.rank.rank_segments` builds the Table 6.2 matrix over a skill or a
  library (``sctlearn rank``);
* :func:`~sctlearn.transfer.build.build_skill` turns segments and fits into a skill file
  (``sctlearn build``).

See ``docs/transfer.md``.
"""

from sctlearn.transfer.es import ESConfig, ESResult, closest_command
from sctlearn.transfer.metrics import SegmentData, StateScore, l_ac, l_im_ac, score_state
from sctlearn.transfer.probe import Binding, SegmentFrame, StateProbe, bind_skill

__all__ = [
    "Binding",
    "ESConfig",
    "ESResult",
    "SegmentData",
    "SegmentFrame",
    "StateProbe",
    "StateScore",
    "bind_skill",
    "closest_command",
    "l_ac",
    "l_im_ac",
    "score_state",
]
