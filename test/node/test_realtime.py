"""``realtime_priority`` (node/common.py ``set_realtime``): 0 leaves the
scheduler alone; 1-99 puts the calling thread on SCHED_FIFO; a refusal is a
warning and the node runs on; the parameter's range is 0-99."""

import os
import threading

import pytest

from strainbeam_ros.node.common import set_realtime
from strainbeam_ros.node.params import TABLE


class Log:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(("warning", text))

    def info(self, text):
        self.lines.append(("info", text))


def in_thread(fn):
    """fn() in a new thread (the test process's own threads keep their policy)."""
    out = []
    t = threading.Thread(target=lambda: out.append(fn()))
    t.start()
    t.join(30)
    return out[0]


def test_zero_leaves_the_scheduler_alone():
    log = Log()
    assert in_thread(lambda: (set_realtime(0, log), os.sched_getscheduler(0))) == (
        False, os.SCHED_OTHER)
    assert not log.lines


def test_a_refusal_is_a_warning(monkeypatch):
    def refuse(*a):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    log = Log()
    assert set_realtime(20, log) is False
    assert log.lines and log.lines[0][0] == "warning" and "refused" in log.lines[0][1]


def test_fifo_on_the_calling_thread_when_permitted():
    log = Log()

    def go():
        ok = set_realtime(5, log)
        policy = os.sched_getscheduler(0)
        prio = os.sched_getparam(0).sched_priority
        if ok:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        return ok, policy, prio
    ok, policy, prio = in_thread(go)
    if not ok:
        # only a process with CAP_SYS_NICE or an rtprio limit may take
        # SCHED_FIFO (root here and in CI; not every developer's shell); the
        # refused path is test_a_refusal_is_a_warning's, with a faked refusal
        pytest.skip("SCHED_FIFO needs CAP_SYS_NICE or an rtprio limit, refused here: "
                    + log.lines[0][1])
    assert policy == os.SCHED_FIFO and prio == 5 and log.lines[0][0] == "info"
    assert os.sched_getscheduler(0) == os.SCHED_OTHER      # this thread untouched


def test_range():
    prm = next(p for p in TABLE if p.name == "realtime_priority")
    assert prm.default == 0 and not prm.runtime
    assert prm.problem(99) is None and prm.problem(0) is None
    assert prm.problem(100) and prm.problem(-1)
