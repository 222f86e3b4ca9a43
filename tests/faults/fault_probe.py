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
