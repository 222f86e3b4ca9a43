"""A Zenoh request that counts its replies, for the load test's "every request is
answered exactly once".

`Node.request` settles on the first reply and ignores any later one; here every reply up
to the query's end (`on_done`) is counted. The latency is the first reply's arrival on
the event loop, which is what an asyncio client sees."""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass

import msgspec
import zenoh

from armhand.schemas.common import Refusal

_REFUSAL = msgspec.msgpack.Decoder(Refusal)


@dataclass(frozen=True)
class Answer:
    outcome: str  # "ok", a refusal code, "timeout" (Zenoh's own) or "unanswered" (the query ended with no reply)
    seconds: float  # request -> first reply on the event loop (-> the end when there was none)
    replies: int  # replies from the service (a Zenoh timeout is not one)


async def counted_request(session: zenoh.Session, key: str, payload: bytes, timeout: float) -> Answer:
    loop = asyncio.get_running_loop()
    first: asyncio.Future = loop.create_future()
    finished: asyncio.Future = loop.create_future()
    replies = 0

    def on_loop(outcome: str, is_reply: bool, at: float) -> None:
        nonlocal replies
        replies += is_reply
        if not first.done():
            first.set_result((outcome, at))

    def on_reply(reply: zenoh.Reply) -> None:  # Zenoh thread: classify, then hand over
        if reply.ok is not None:
            outcome, is_reply = "ok", True
        else:
            try:
                outcome, is_reply = _REFUSAL.decode(reply.err.payload.to_bytes()).code, True
            except (msgspec.DecodeError, msgspec.ValidationError, ValueError):
                outcome, is_reply = "timeout", False  # Zenoh's timeout: a plain-text reply error
        loop.call_soon_threadsafe(lambda: on_loop(outcome, is_reply, time.perf_counter()))

    def on_done() -> None:  # Zenoh thread
        loop.call_soon_threadsafe(lambda: finished.done() or finished.set_result(time.perf_counter()))

    started = time.perf_counter()
    session.get(key, zenoh.handlers.Callback(on_reply, on_done), payload=payload, timeout=timeout,
                consolidation=zenoh.ConsolidationMode.NONE)  # fmt: skip
    async with asyncio.timeout(timeout + 5.0):
        ended = await finished
    # on_done's callback is queued after every on_reply's, so `first` is settled by now if
    # any reply came.
    outcome, at = first.result() if first.done() else ("unanswered", ended)
    return Answer(outcome, at - started, replies)
