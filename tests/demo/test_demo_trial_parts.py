"""A batch of trials run in parts gives the same trials and figures as one run."""

from __future__ import annotations

import pytest

from sctlearn.demo import stages
from sctlearn.demo.run import _join_parts, _trial_parts
from sctlearn.errors import ArgumentError
from sctlearn.sim.runner import run_trials


def test_trial_parts_cover_the_batch_in_order():
    job = stages.TrialJob("open-drawer", "library", "open_drawer", "emg", 10, seed=3)
    parts = _trial_parts(job, 3)
    assert [(p.first, p.trials) for p in parts] == [(0, 3), (3, 3), (6, 3), (9, 1)]
    assert all(p.seed == 3 and p.key == "library/emg" for p in parts)


def test_parts_joined_equal_one_run():
    job = stages.TrialJob("open-drawer", "library", "open_drawer", "spacemouse", 3, max_time=8.0)
    whole = stages.run_trial_job(job)
    parts = [stages.run_trial_job(p) for p in _trial_parts(job, 2)]
    joined = _join_parts(parts[::-1])  # in any order of completion
    assert list(joined) == ["library/spacemouse"]
    assert joined["library/spacemouse"] == whole
    assert [t["trial"] for t in whole["trials"]] == [0, 1, 2]


def test_run_trials_rejects_a_negative_first_trial():
    with pytest.raises(ArgumentError, match="first"):
        run_trials("open_drawer", trials=1, first=-1)
