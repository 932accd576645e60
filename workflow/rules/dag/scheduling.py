"""At most one pending re-evaluation of Snakemake's job selection (docs/architecture.md, "The Snakemake process").

Snakemake 9.27's JobScheduler runs its job selection again a timespan after every selection pass that leaves ready
jobs waiting (`_schedule_reevalutation`, kept for its job rate limit), and each job that finishes while others
wait starts one more such chain of timers. Every pass re-evaluates the params, resources and input sizes of every
waiting job, even with no core free. On 2 cores most of this DAG's jobs wait: 25 minutes into the default DAG 113
chains were alive and the Snakemake process used half of one core. One pending timer does what all of them did,
because every pass looks at every ready job; a timer that fires clears its mark first, so the pass it wakes can
arm the next one and the re-checks never stop while jobs wait. The timer is a daemon, so Snakemake's exit does not
wait for it.
"""

from __future__ import annotations

import threading
from typing import Any

__all__ = ["single_reevaluation"]
METHOD = "_schedule_reevalutation"  # Snakemake's spelling


def single_reevaluation(scheduler_class: Any) -> bool:
    """Make `scheduler_class` keep at most one re-evaluation timer pending per scheduler; idempotent. False (and
    nothing changed) when this Snakemake has no such method: tests/workflow/test_scheduling.py fails then."""
    original = getattr(scheduler_class, METHOD, None)
    if original is None:
        return False
    if getattr(original, "single_pending", False):
        return True
    lock = threading.Lock()

    def schedule_reevaluation(self: Any, delay: float) -> None:
        with lock:
            if getattr(self, "_reevaluation_pending", False):
                return
            self._reevaluation_pending = True

        def fire() -> None:
            with lock:
                self._reevaluation_pending = False
            self._open_jobs.release()

        timer = threading.Timer(delay, fire)
        timer.daemon = True
        timer.start()

    schedule_reevaluation.single_pending = True
    setattr(scheduler_class, METHOD, schedule_reevaluation)
    return True
