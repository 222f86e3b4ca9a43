"""Watching a device server meet a fault: its states as they arrive (loop time), and the
replies to one request counted (exactly one, whatever the line does) with the load test's
counted_request."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from armhand.runtime import Node
from armhand.schemas import encode
from armhand.tools.load.counted_request import counted_request

# The budget for a line fault: every fault is seen in the state within this
DETECTION_BUDGET_S = 1.5


@dataclass
class StateWatch:
    """Every state a device publishes, stamped with the loop time it arrived."""

    loop: asyncio.AbstractEventLoop
    states: list[tuple[float, dict]] = field(default_factory=list)

    def __call__(self, state: dict) -> None:
        self.states.append((self.loop.time(), state))

    async def first(self, since: float, predicate: Callable[[dict], bool], timeout: float = 10.0) -> float:
        """Seconds from `since` to the first state after it that satisfies `predicate`."""
        async with asyncio.timeout(timeout):
            while True:
                for at, state in self.states:
                    if at >= since and predicate(state):
                        return at - since
                await asyncio.sleep(0.01)

    def latest(self) -> dict:
        return self.states[-1][1]


def faulty(state: dict) -> bool:
    return not state.get("connected") or state.get("fault") is not None


def healthy(state: dict) -> bool:
    return bool(state.get("connected")) and state.get("fault") is None


@dataclass(frozen=True)
class LineFault:
    value: float | None  # the slowdown for 'slow'
    says: str  # words the state's fault must contain ('' for drop: connected is false)
    codes: set[str]  # what the request pending when it struck may get


async def cycle_faults(
    sim,
    watch: StateWatch,
    node: Node,
    key: str,
    faults: dict[str, LineFault],
    pending_request: Callable[[int], dict],
    works_again: Callable[[], Any],
) -> dict[str, tuple[float, float]]:
    """Each fault in turn on `sim`: inject it with a request pending, see it in the state,
    count the request's replies, clear it, wait for a healthy state and `works_again()`.
    Returns fault -> (seconds to detection, seconds to recovery); asserts the budget."""
    loop = asyncio.get_running_loop()
    await watch.first(loop.time(), healthy)
    report = {}
    for i, (name, fault) in enumerate(faults.items()):
        injected = loop.time()
        await sim.inject(name, fault.value)
        pending = asyncio.create_task(counted_request(node.session, key, encode(pending_request(i)), 15.0))
        detected = await watch.first(injected, faulty)
        state = next(s for at, s in watch.states if at >= injected and faulty(s))
        answer = await pending
        assert answer.replies == 1, f"{name}: {answer.replies} replies ({answer.outcome})"
        assert answer.outcome in fault.codes, f"{name}: the pending request got {answer.outcome}"
        if name == "drop":
            assert state["connected"] is False, state
        else:
            assert fault.says in (state["fault"] or ""), f"{name}: the state says {state['fault']!r}"
        cleared = loop.time()
        await sim.clear(name)
        recovered = await watch.first(cleared, healthy, timeout=15.0)
        await works_again()
        report[name] = (round(detected, 2), round(recovered, 2))
    late = {f: d for f, (d, _) in report.items() if d > DETECTION_BUDGET_S}
    assert not late, f"detected later than {DETECTION_BUDGET_S} s: {late} (all: {report})"
    print("faults (detected s, recovered s):", report)
    return report
