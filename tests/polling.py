"""Waiting on a condition that another process brings about (no event to wait on)."""

from __future__ import annotations

import time


def wait_until(predicate, timeout: float, what: str = "condition", interval: float = 0.05):
    """predicate()'s first truthy value, polled every `interval` s; TimeoutError after `timeout`."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"{what} not reached within {timeout:g} s")
        time.sleep(interval)
