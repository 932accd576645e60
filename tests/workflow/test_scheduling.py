"""One pending re-evaluation of Snakemake's job selection (workflow/rules/dag/scheduling.py; docs/architecture.md,
"The Snakemake process"): the pinned Snakemake still has the method it replaces, many requests arm one timer, the
pass a timer wakes can arm the next (the re-checks go on while jobs wait), and Snakemake's exit never waits for it."""

from __future__ import annotations

import threading
import time

from snakemake.scheduling.job_scheduler import JobScheduler

from tests.conftest import workflow_dag

scheduling = workflow_dag().scheduling


class FakeScheduler:
    """The two things the timer touches: the scheduler's semaphore and the method it replaces."""

    def __init__(self) -> None:
        self._open_jobs = threading.Semaphore(0)

    def _schedule_reevalutation(self, delay: float) -> None:  # Snakemake's: one new timer per call
        threading.Timer(delay, self._open_jobs.release).start()


def releases(sem: threading.Semaphore) -> int:
    n = 0
    while sem.acquire(blocking=False):
        n += 1
    return n


def patched() -> type:
    cls = type("Scheduler", (FakeScheduler,), {})
    assert scheduling.single_reevaluation(cls)
    return cls


def test_the_pinned_snakemake_has_the_method_it_replaces():
    cls = type("Scheduler", (JobScheduler,), {})  # a subclass: Snakemake's own class stays as it is here
    assert scheduling.single_reevaluation(cls)
    assert getattr(cls, scheduling.METHOD).single_pending
    assert not getattr(getattr(JobScheduler, scheduling.METHOD), "single_pending", False)


def test_many_requests_arm_one_timer():
    s = patched()()
    for _ in range(100):  # 100 finished jobs while others wait: Snakemake's own code starts 100 chains
        s._schedule_reevalutation(0.05)
    time.sleep(0.3)
    assert releases(s._open_jobs) == 1


def test_each_scheduler_has_its_own_timer():
    cls = patched()
    a, b = cls(), cls()
    a._schedule_reevalutation(0.05)
    b._schedule_reevalutation(0.05)
    time.sleep(0.3)
    assert releases(a._open_jobs) == 1 and releases(b._open_jobs) == 1


def test_the_pass_a_timer_wakes_arms_the_next():
    s = patched()()
    s._schedule_reevalutation(0.02)
    passes = 0
    deadline = time.monotonic() + 0.5
    while time.monotonic() < deadline:  # the scheduler's loop: wait, select, ask to be woken again
        if s._open_jobs.acquire(timeout=0.2):
            passes += 1
            s._schedule_reevalutation(0.02)
    assert passes >= 5


def test_the_timer_does_not_hold_up_the_exit():
    s = patched()()
    before = set(threading.enumerate())
    s._schedule_reevalutation(30)
    new = [t for t in threading.enumerate() if t not in before]
    assert new and all(t.daemon for t in new)


def test_patching_twice_changes_nothing():
    cls = patched()
    method = getattr(cls, scheduling.METHOD)
    assert scheduling.single_reevaluation(cls)
    assert getattr(cls, scheduling.METHOD) is method
    assert not scheduling.single_reevaluation(type("Other", (), {}))
