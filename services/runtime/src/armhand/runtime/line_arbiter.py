"""Who has a device's serial line next: STOPs, then commands, then polls.

One exchange has the line at a time. When it lets go, the line goes to the first STOP
waiting, else the first command, else the first poll (each lane in arrival order). An
exchange already on the wire always finishes: a STOP never cuts a request from its answer.

A device that takes lines back to back and answers them in order (the SSC-32) may have a
line written behind the one of the exchange that holds the line, while that one only
waits for its answer. The writer of that line then reads its own answer next, before any
STOP still waiting: it asks with `next_in_line` (the `next` lane, ahead of the others).

What a STOP jumps besides the queues:

- An exchange that holds the line without writing (a synchronised start waiting for its
  moment, the CR1's spacing between messages while the arm moves) waits through `pause`,
  which a STOP interrupts: a *stoppable* holder (a move) gives up with `StoppedFirst`; any
  other steps aside, gets the line back right after the STOP(s), and goes on.
- A move asked for before a STOP must not start after it. A stoppable exchange carries
  `since`, the `stops` count when its request was admitted; it is refused `StoppedFirst`
  when it gets the line (or at any later `check` / `pause` while it holds it) if a STOP
  has asked for the line since, or if one is waiting or on the wire right now.

Everything runs on one event loop; nothing here is thread-safe."""

from __future__ import annotations

import asyncio
import contextlib
from collections import deque
from collections.abc import AsyncIterator, Sequence
from typing import Literal

__all__ = ["Lane", "LineArbiter", "StoppedFirst"]

Lane = Literal["next", "stop", "command", "poll"]
_LANES: tuple[Lane, ...] = ("next", "stop", "command", "poll")


class StoppedFirst(Exception):
    """A STOP asked for the line before this move went out; nothing of the move was sent
    after that point. `done`: what the exchange had already completed (e.g. the answers to
    a temporary variable written before the move statement), for its bookkeeping."""

    def __init__(self, done: Sequence[object] = ()) -> None:
        super().__init__("a STOP asked for the line first")
        self.done = list(done)


class _Turn:
    """One exchange's claim on the line (its future resolves when the line is handed to it)."""

    __slots__ = ("future", "lane")

    def __init__(self, lane: Lane) -> None:
        self.lane = lane
        self.future: asyncio.Future[None] | None = None


class LineArbiter:
    def __init__(self) -> None:
        self._current: _Turn | None = None  # the exchange that has the line
        self._waiting: dict[Lane, deque[_Turn]] = {lane: deque() for lane in _LANES}
        self.stops = 0  # STOPs that asked for the line so far
        self._stops_pending = 0  # STOPs waiting for the line or on it now
        self._stop_asked = asyncio.Event()  # set (and replaced) when a STOP asks: wakes `pause`

    # -- what others may look at ------------------------------------------------------------

    @property
    def held(self) -> bool:
        return self._current is not None

    @property
    def holder(self) -> Lane | None:
        """The lane of the exchange that has the line now."""
        return None if self._current is None else self._current.lane

    def waiting(self, lane: Lane) -> int:
        return sum(turn.future is not None and not turn.future.done() for turn in self._waiting[lane])

    @property
    def commands_waiting(self) -> int:
        return self.waiting("command")

    @property
    def stop_pending(self) -> bool:
        """A STOP waits for the line or is on it."""
        return self._stops_pending > 0

    def check(self, since: int) -> None:
        """Raise StoppedFirst if a STOP asked for the line after `since` (a `stops` count)
        or one is pending now."""
        if self.stops != since or self._stops_pending:
            raise StoppedFirst()

    # -- the lanes --------------------------------------------------------------------------

    @contextlib.asynccontextmanager
    async def stop(self, *, next_in_line: bool = False) -> AsyncIterator[None]:
        """The line for a STOP; `next_in_line`: its line is already written behind the
        holder's (see the module's docstring)."""
        self.stops += 1
        self._stops_pending += 1
        asked, self._stop_asked = self._stop_asked, asyncio.Event()
        asked.set()
        try:
            async with self._line("next" if next_in_line else "stop"):
                yield
        finally:
            self._stops_pending -= 1

    @contextlib.asynccontextmanager
    async def command(self, *, since: int | None = None, next_in_line: bool = False) -> AsyncIterator[None]:
        """The line for a command; with `since`, a stoppable one (see the module's docstring).
        `next_in_line`: its line is already written behind the holder's, so no STOP can
        drop it any more (and `since` is not given)."""
        if since is not None:
            self.check(since)
        async with self._line("next" if next_in_line else "command"):
            if since is not None:
                self.check(since)
            yield

    async def wait_unless_stopped(self, seconds: float, since: int) -> None:
        """Without the line: let `seconds` pass, unless a STOP asks for the line (now, or
        after `since`, a `stops` count) first: then StoppedFirst. For a move waiting to take
        the line just before its synchronised start."""
        self.check(since)
        if seconds > 0:
            asked = self._stop_asked
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(seconds):
                    await asked.wait()
        self.check(since)

    @contextlib.asynccontextmanager
    async def poll(self) -> AsyncIterator[None]:
        async with self._line("poll"):
            yield

    # -- holding the line without writing --------------------------------------------------------

    async def pause(self, seconds: float, since: int | None = None) -> bool:
        """With the line held, let `seconds` pass; True if they did. A STOP asking for the
        line meanwhile goes first: with `since` (a stoppable holder) this raises
        StoppedFirst; otherwise the holder steps aside, has the line back right after the
        STOP(s), ahead of the rest of its lane, and this returns False (a wait measured from
        the last message must start over). A STOP holding the line pauses plainly."""
        turn = self._current
        if turn is None:
            raise RuntimeError("pause() is for the exchange that holds the line")
        if turn.lane == "stop":
            await asyncio.sleep(max(0.0, seconds))
            return True
        if since is not None:
            self.check(since)
        if seconds > 0 and not self._waiting["stop"]:
            asked = self._stop_asked
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(seconds):
                    await asked.wait()
        if not self._waiting["stop"]:
            return True
        if since is not None:
            raise StoppedFirst()
        self._pass_on()  # to the STOP
        await self._take(turn, front=True)
        return False

    # -- the hand-over -------------------------------------------------------------------------

    @contextlib.asynccontextmanager
    async def _line(self, lane: Lane) -> AsyncIterator[None]:
        turn = _Turn(lane)
        await self._take(turn)
        try:
            yield
        finally:
            if self._current is turn:  # not while stepped aside (cancelled before its turn came back)
                self._pass_on()

    async def _take(self, turn: _Turn, *, front: bool = False) -> None:
        if self._current is None and not any(self._waiting.values()):
            self._current = turn
            return
        future = turn.future = asyncio.get_running_loop().create_future()
        (self._waiting[turn.lane].appendleft if front else self._waiting[turn.lane].append)(turn)
        try:
            await future
        except asyncio.CancelledError:
            if self._current is turn:
                self._pass_on()  # handed the line in the moment we were cancelled: pass it on
            else:
                with contextlib.suppress(ValueError):
                    self._waiting[turn.lane].remove(turn)
            raise

    def _pass_on(self) -> None:
        for lane in _LANES:
            queue = self._waiting[lane]
            while queue:
                turn = queue.popleft()
                if turn.future is not None and not turn.future.done():
                    self._current = turn
                    turn.future.set_result(None)
                    return
        self._current = None
