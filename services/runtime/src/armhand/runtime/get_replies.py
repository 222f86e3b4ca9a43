"""Every reply of one Zenoh get (a query or a liveliness query), gathered on the event loop:
Zenoh's callbacks only hand each reply over, and the caller awaits the query's end."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh


@dataclass(frozen=True, slots=True)
class GetReply:
    ok: bool
    key: str  # the answering key; "" for an error reply (it names none)
    payload: bytes


async def all_replies(send: Callable[[Any], None], timeout: float) -> list[GetReply]:
    """The replies, in arrival order, of the get that `send(handler)` starts (e.g.
    `lambda h: session.get(selector, h, timeout=timeout)`). Returns when Zenoh says the query is
    done, or `timeout` + 1 s later with what came."""
    loop = asyncio.get_running_loop()
    replies: list[GetReply] = []
    done = asyncio.Event()

    def on_reply(reply: zenoh.Reply) -> None:  # Zenoh thread
        if reply.ok is not None:
            item = GetReply(True, str(reply.ok.key_expr), reply.ok.payload.to_bytes())
        elif reply.err is not None:
            item = GetReply(False, "", reply.err.payload.to_bytes())
        else:
            return
        with contextlib.suppress(RuntimeError):  # the loop closed while a late reply came
            loop.call_soon_threadsafe(replies.append, item)

    def on_done() -> None:  # Zenoh thread: no more replies
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(done.set)

    send(zenoh.handlers.Callback(on_reply, on_done))
    with contextlib.suppress(TimeoutError):
        async with asyncio.timeout(timeout + 1.0):
            await done.wait()
    return replies
