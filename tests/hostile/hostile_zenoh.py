"""What the hostile suites over Zenoh share: services on an event loop in a background
thread (so hypothesis drives plain synchronous functions), and the one-reply check."""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time

import msgspec
import zenoh

from armhand.schemas import ERROR_CODES
from tests.fixtures.zenoh_helpers import connect_config
from tests.hostile.hostile_settings import note

QUERY_TIMEOUT_S = 10.0


class Refusal(msgspec.Struct):
    ok: bool
    code: str
    message: str


class LoopThread:
    """An asyncio loop in a daemon thread, running `setup` (an async context manager
    factory) until `close()`."""

    def __init__(self, setup) -> None:
        self.loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._stop: asyncio.Event | None = None
        self.value = None
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self.loop.run_until_complete, args=(self._main(setup),), daemon=True)
        self._thread.start()
        if not self._ready.wait(60):
            raise TimeoutError("service setup did not finish")
        if self.error:
            raise self.error

    async def _main(self, setup) -> None:
        self._stop = asyncio.Event()
        try:
            async with setup() as value:
                self.value = value
                self._ready.set()
                await self._stop.wait()
        except BaseException as error:  # reported to the test thread
            self.error = error
            self._ready.set()

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(30)


def ask(session: zenoh.Session, key: str, payload: bytes) -> list[zenoh.Reply]:
    """Every reply the query gets (the channel ends when the query is finalised)."""
    return list(session.get(key, payload=payload, timeout=QUERY_TIMEOUT_S,
                            consolidation=zenoh.ConsolidationMode.NONE))


def check_one_reply(replies: list[zenoh.Reply], payload: bytes) -> Refusal | None:
    """Exactly one reply; ok (a map with ok: true) or a known, non-internal refusal."""
    assert len(replies) == 1, f"{len(replies)} replies to {payload!r:.200}"
    reply = replies[0]
    if reply.ok is not None:
        body = msgspec.msgpack.decode(reply.ok.payload.to_bytes())
        assert isinstance(body, dict) and body.get("ok") is True, body
        note("reply: ok")
        return None
    raw = reply.err.payload.to_bytes()
    refusal = msgspec.msgpack.decode(raw, type=Refusal)  # a timeout's plain-text error fails here
    assert refusal.ok is False and refusal.code in ERROR_CODES, refusal
    assert refusal.code != "internal", f"internal error on {payload!r:.300}: {refusal.message}"
    assert refusal.message.strip()
    note(f"reply: {refusal.code}")
    return refusal


def wait_reachable(session: zenoh.Session, key: str, payload: bytes) -> None:
    """Until the client session sees the service's queryable."""
    for _ in range(200):
        if len(ask(session, key, payload)) == 1:
            return
        time.sleep(0.05)
    raise TimeoutError(f"the queryable on {key} never became reachable")


@contextlib.contextmanager
def served(setup, endpoint: str, key: str, probe: bytes, prepare=None):
    """`setup()` (an async context manager factory) running in a LoopThread, and a client
    session on `endpoint` that already reaches `key`: yields (setup's value, session).
    `prepare(service)` runs before the session opens (e.g. to instrument a simulator)."""
    service = LoopThread(setup)
    if prepare is not None:
        prepare(service)
    session = zenoh.open(connect_config(endpoint))
    try:
        wait_reachable(session, key, probe)
        yield service.value, session
    finally:
        session.close()
        service.close()
