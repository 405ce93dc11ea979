"""Waiting on an event, not on wall time: the one polling helper of the tests.

A test that sleeps and then expects that "enough" happened (steps recorded, files written) fails
on a loaded machine, where the code under test (and franky-sim's robot clock with it) runs at a
fraction of real time. Wait for the condition itself instead, with a generous timeout: a fast
machine goes on at once, a slow one gets the time it needs, a hung one fails with a message that
names what never happened.
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable
from typing import TypeVar

import pytest

T = TypeVar("T")

# Long enough for a 2-core machine running beside other jobs; only a hang ever waits this long.
WAIT_S = 120.0


def wait_until(predicate: Callable[[], T], timeout_s: float = WAIT_S, what: str = "",
               *, interval_s: float = 0.02, process: subprocess.Popen | None = None,
               details: Callable[[], str] | None = None) -> T:
    """Poll ``predicate()`` every ``interval_s`` until it returns something truthy; returns it.

    Fails the test, naming ``what`` (the condition, e.g. "60 recorded steps"), once
    ``timeout_s`` have passed, or as soon as ``process`` (a Popen the condition depends on) has
    exited without the condition having come true. ``details()``: text added to the failure
    message (say, the process's stderr). ``predicate`` may itself raise (an ``assert``) to fail
    at once on a state that must never occur while waiting.
    """
    start = time.monotonic()
    while True:
        ended = process is not None and process.poll() is not None
        value = predicate()  # after the poll: a condition met just before the exit still counts
        if value:
            return value
        waited = time.monotonic() - start
        if ended or waited > timeout_s:
            why = (f"the process ended (rc {process.returncode}) first" if ended
                   else f"not within {timeout_s:g} s")
            extra = details() if details is not None else ""
            pytest.fail(f"waiting for {what or predicate}: {why} (waited {waited:.1f} s)"
                        + (f"\n{extra}" if extra else ""))
        time.sleep(interval_s)
