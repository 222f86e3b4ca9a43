"""The benchmark's client in a thread of its own with its own event loop, as a client is in
its own process: the server's loop then does only the server's (and the simulated
device's) work, and the client's wake-ups do not wait behind the server's publications.

Times are `time.monotonic()`, the clock of every asyncio loop here, so stamps taken in
either thread compare."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Awaitable, Callable
from typing import Any, TypeVar

T = TypeVar("T")

__all__ = ["ClientThread", "RemoteMethods"]


class ClientThread:
    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self.loop.run_forever, name="bench-client", daemon=True)
        self._thread.start()

    async def call(self, make: Callable[[], Awaitable[T]]) -> T:
        """Await `make()` on the client's loop."""

        async def run() -> T:
            return await make()

        return await asyncio.wrap_future(asyncio.run_coroutine_threadsafe(run(), self.loop))

    async def timed(self, make: Callable[[], Awaitable[T]]) -> tuple[T, float, float]:
        """`make()` on the client's loop, timed there: (result, sent, replied)."""

        async def run() -> tuple[T, float, float]:
            started = time.monotonic()
            result = await make()
            return result, started, time.monotonic()

        return await asyncio.wrap_future(asyncio.run_coroutine_threadsafe(run(), self.loop))

    def close(self) -> None:
        self.loop.call_soon_threadsafe(self.loop.stop)
        self._thread.join(5)
        self.loop.close()


class RemoteMethods:
    """`await remote.mvj(q)` runs `target.mvj(q)` on the client's loop."""

    def __init__(self, target: Any, thread: ClientThread) -> None:
        self._target = target
        self._thread = thread

    def __getattr__(self, name: str) -> Callable[..., Awaitable[Any]]:
        method = getattr(self._target, name)
        return lambda *args, **kwargs: self._thread.call(lambda: method(*args, **kwargs))
