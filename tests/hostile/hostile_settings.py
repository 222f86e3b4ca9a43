"""Shared knobs of the hostile-input suite (tests/hostile).

By default every property runs a modest number of examples so the whole directory stays
well under a minute. Set ARMHAND_HOSTILE_EXAMPLES to scale every property up, e.g.

    ARMHAND_HOSTILE_EXAMPLES=10000 uv run pytest tests/hostile

runs at least 10,000 generated inputs per parser, per op and per kinematics query.
"""

from __future__ import annotations

import contextlib
import os
import time
from contextlib import contextmanager

from hypothesis import HealthCheck, event, settings
from hypothesis.errors import InvalidArgument

SCALED = int(os.environ.get("ARMHAND_HOSTILE_EXAMPLES", "0") or 0)
# pytest-timeout for each test here: the suite's default, or 0.2 s per scaled example (a 10,000
# example property over Zenoh took 565 s: 56 ms each) when ARMHAND_HOSTILE_EXAMPLES is set.
TIMEOUT_S = max(300.0, 0.2 * SCALED)


def examples(default: int) -> int:
    """`default` normally; ARMHAND_HOSTILE_EXAMPLES (at least) when that is set."""
    return max(default, SCALED) if SCALED else default


def hostile(default: int):
    """Hypothesis settings for one property: no deadline (noisy 2-core machine), no
    database writes into the tree, health checks that flag slow generation relaxed."""
    return settings(
        max_examples=examples(default),
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
                               HealthCheck.function_scoped_fixture],
    )


def note(value: str) -> None:
    """hypothesis.event inside a property; a no-op in a plain test."""
    with contextlib.suppress(InvalidArgument):
        event(value)


@contextmanager
def bounded(seconds: float, what: object = ""):
    """Fail if the block takes longer than `seconds` (a hang or quadratic blow-up)."""
    start = time.perf_counter()
    yield
    took = time.perf_counter() - start
    assert took < seconds, f"took {took:.3f} s (> {seconds} s) on {what!r:.200}"
