"""The demo's work-unit scheduler: priority order, units added by callbacks, errors."""

from __future__ import annotations

import operator

import pytest

from sctlearn.demo.run import _Scheduler
from sctlearn.errors import ArgumentError


def _fail(message):
    raise ArgumentError(message)


def _plan(sched, log):
    """Three units; the first one's callback adds a fourth of the highest priority."""

    def done(name, then=None):
        def cb(res):
            value, wall, cpu = res
            log.append((name, value))
            assert wall >= 0 and cpu >= 0
            if then is not None:
                sched.add((0, 0), operator.mul, (6, 7), done("added"))

        return cb

    sched.add((2, 0), operator.add, (1, 2), done("low"))
    sched.add((0, 1), operator.add, (10, 20), done("first", then=True))
    sched.add((1, 0), operator.sub, (5, 1), done("middle"))


def test_one_job_runs_in_priority_order_here():
    log = []
    sched = _Scheduler(1)
    _plan(sched, log)
    sched.pump()  # without block nothing runs in this process
    assert log == []
    sched.pump(block=True)
    assert log == [("first", 30), ("added", 42), ("middle", 4), ("low", 3)]


def test_workers_run_every_unit_including_added_ones():
    log = []
    sched = _Scheduler(2)
    _plan(sched, log)
    sched.pump(block=True)
    assert sorted(log) == [("added", 42), ("first", 30), ("low", 3), ("middle", 4)]
    assert log[0][0] in ("first", "middle")  # the two most urgent start first


def test_an_error_in_a_worker_reaches_the_caller_typed():
    sched = _Scheduler(2)
    sched.add((0, 0), _fail, ("broken on purpose",), lambda res: None)
    with pytest.raises(ArgumentError, match="broken on purpose"):
        try:
            sched.pump(block=True)
        finally:
            sched.abort()
