"""Watching a device server meet a fault: its states as they arrive (loop time), and the
replies to one request counted (exactly one, whatever the line does)."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgspec
import zenoh

from armhand.runtime import Node
from armhand.schemas import decode_plain, encode

# issue 9: every fault is seen in the state within this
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
class Replies:
    oks: list[dict]
    refusals: list[dict]  # {code, message}

    @property
    def count(self) -> int:
        return len(self.oks) + len(self.refusals)

    @property
    def codes(self) -> list[str]:
        return ["ok"] * len(self.oks) + [r.get("code", "?") for r in self.refusals]


async def ask_counting(node: Node, key: str, body: dict[str, Any], timeout: float = 15.0) -> Replies:
    """One query; every reply it got, once Zenoh says the query is finished."""
    loop = asyncio.get_running_loop()
    oks: list[dict] = []
    refusals: list[dict] = []
    finished = loop.create_future()

    def on_reply(reply: zenoh.Reply) -> None:  # Zenoh thread
        if reply.ok is not None:
            loop.call_soon_threadsafe(oks.append, decode_plain(reply.ok.payload.to_bytes()))
        else:
            raw = reply.err.payload.to_bytes()
            try:
                refusal = msgspec.msgpack.decode(raw)
            except msgspec.DecodeError:
                refusal = {"code": "zenoh", "message": raw.decode(errors="replace")}
            loop.call_soon_threadsafe(refusals.append, refusal)

    def on_done() -> None:  # Zenoh thread
        loop.call_soon_threadsafe(lambda: finished.done() or finished.set_result(None))

    node.session.get(key, zenoh.handlers.Callback(on_reply, on_done), payload=encode(body), timeout=timeout,
                     consolidation=zenoh.ConsolidationMode.NONE)
    async with asyncio.timeout(timeout + 2.0):
        await finished
    await asyncio.sleep(0.05)  # a reply handed over by another Zenoh thread just before the end lands too
    return Replies(oks, refusals)


@dataclass(frozen=True)
class LineFault:
    value: float | None  # the slowdown for 'slow'
    says: str  # words the state's fault must contain ('' for drop: connected is false)
    codes: set[str]  # what the request pending when it struck may get


async def cycle_faults(sim, watch: StateWatch, node: Node, key: str, faults: dict[str, LineFault],
                       pending_request: Callable[[int], dict], works_again: Callable[[], Any]) -> dict[str, tuple[float, float]]:
    """Each fault in turn on `sim`: inject it with a request pending, see it in the state,
    count the request's replies, clear it, wait for a healthy state and `works_again()`.
    Returns fault -> (seconds to detection, seconds to recovery); asserts the budget."""
    loop = asyncio.get_running_loop()
    await watch.first(loop.time(), healthy)
    report = {}
    for i, (name, fault) in enumerate(faults.items()):
        injected = loop.time()
        await sim.inject(name, fault.value)
        pending = asyncio.create_task(ask_counting(node, key, pending_request(i)))
        detected = await watch.first(injected, faulty)
        state = next(s for at, s in watch.states if at >= injected and faulty(s))
        replies = await pending
        assert replies.count == 1, f"{name}: {replies.codes}"
        assert set(replies.codes) <= fault.codes, f"{name}: the pending request got {replies.refusals or replies.oks}"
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
