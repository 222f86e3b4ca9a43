"""Synchronised starts ahead of the hand's line, so that polls keep off it then.

A move with `start_at` takes the line a moment before its line must be written; a poll
exchange still on the wire at that moment would make the move late. Each such move
reserves its moment here; the poller does not start an exchange that could still be in
flight then, and goes on once the move has gone out (or was dropped).

Everything runs on one event loop (its clock); nothing here is thread-safe."""

from __future__ import annotations

import asyncio
import contextlib
import itertools
from collections.abc import Iterator

__all__ = ["StartWindow"]

# A reservation is dropped by its move in any case; this only bounds a wait on a lost one.
_RECHECK_S = 0.5


class StartWindow:
    def __init__(self) -> None:
        self._takes: dict[int, float] = {}  # reservation -> when its move takes the line (loop clock)
        self._ids = itertools.count()
        self._changed = asyncio.Event()
        self.pauses = 0  # times a poll waited for a start (for tests and benchmarks)

    @property
    def reserved(self) -> int:
        return len(self._takes)

    @contextlib.contextmanager
    def reserve(self, take_at: float) -> Iterator[None]:
        """For a move that takes the line at `take_at` (loop clock), until it has gone out."""
        key = next(self._ids)
        self._takes[key] = take_at
        self._notify()
        try:
            yield
        finally:
            del self._takes[key]
            self._notify()

    def _notify(self) -> None:
        changed, self._changed = self._changed, asyncio.Event()
        changed.set()

    def next_take(self) -> float | None:
        return min(self._takes.values(), default=None)

    async def keep_clear(self, exchange_s: float) -> None:
        """Return once an exchange of `exchange_s` started now would be off the line
        before every reserved start takes it; wait (without the line) otherwise."""
        loop = asyncio.get_running_loop()
        paused = False
        while (take := self.next_take()) is not None and take <= loop.time() + exchange_s:
            if not paused:
                paused = True
                self.pauses += 1
            changed = self._changed
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(_RECHECK_S):
                    await changed.wait()
