"""LineArbiter: STOPs before commands before polls, and what a STOP does to moves (the
stoppable exchanges) that wait for the line or hold it. Ordering only: every step waits for
the arbiter's own state, never for time."""

from __future__ import annotations

import asyncio
import time

import pytest

from armhand.runtime.line_arbiter import LineArbiter, StoppedFirst
from armhand.runtime.sync_start import hold_until_send


async def _until(predicate, what: str) -> None:
    async with asyncio.timeout(5):
        while not predicate():
            await asyncio.sleep(0)
    assert predicate(), what


class _Holder:
    """A task that has the line (as a command) until `release` is set."""

    def __init__(self, arbiter: LineArbiter) -> None:
        self.release = asyncio.Event()
        self.holding = asyncio.Event()

        async def hold() -> None:
            async with arbiter.command():
                self.holding.set()
                await self.release.wait()

        self.task = asyncio.create_task(hold())


async def _use(arbiter: LineArbiter, lane: str, order: list[str], name: str, since: int | None = None) -> None:
    manager = {"stop": arbiter.stop, "poll": arbiter.poll}.get(lane)
    async with manager() if manager else arbiter.command(since=since):
        order.append(name)
        await asyncio.sleep(0)  # someone else could now take the line, if the arbiter let them


async def test_a_stop_goes_before_queued_commands_and_polls():
    arbiter = LineArbiter()
    holder = _Holder(arbiter)
    await holder.holding.wait()
    order: list[str] = []
    tasks = [asyncio.create_task(_use(arbiter, "poll", order, "poll"))]
    await _until(lambda: arbiter.waiting("poll") == 1, "the poll queued")
    tasks.append(asyncio.create_task(_use(arbiter, "command", order, "command 1")))
    tasks.append(asyncio.create_task(_use(arbiter, "command", order, "command 2")))
    await _until(lambda: arbiter.waiting("command") == 2, "the commands queued")
    tasks.append(asyncio.create_task(_use(arbiter, "stop", order, "stop")))
    await _until(lambda: arbiter.waiting("stop") == 1, "the stop queued")
    holder.release.set()
    await asyncio.gather(holder.task, *tasks)
    assert order == ["stop", "command 1", "command 2", "poll"]
    assert not arbiter.held and not arbiter.stop_pending


async def test_a_move_waiting_for_the_line_is_dropped_by_a_later_stop():
    arbiter = LineArbiter()
    holder = _Holder(arbiter)
    await holder.holding.wait()
    order: list[str] = []
    move = asyncio.create_task(_use(arbiter, "command", order, "move", since=arbiter.stops))
    query = asyncio.create_task(_use(arbiter, "command", order, "query"))
    await _until(lambda: arbiter.waiting("command") == 2, "both queued")
    stop = asyncio.create_task(_use(arbiter, "stop", order, "stop"))
    await _until(lambda: arbiter.stop_pending, "the stop asked")
    holder.release.set()
    with pytest.raises(StoppedFirst):
        await move
    await asyncio.gather(holder.task, query, stop)
    assert order == ["stop", "query"]  # a plain command still goes, after the stop; the move never


async def test_a_move_asked_for_before_a_stop_is_dropped_even_if_it_reaches_the_line_after_it():
    arbiter = LineArbiter()
    since = arbiter.stops  # the move is admitted here, then (say) checks its path for a while
    order: list[str] = []
    await _use(arbiter, "stop", order, "stop")
    with pytest.raises(StoppedFirst):
        await _use(arbiter, "command", order, "move", since=since)
    await _use(arbiter, "command", order, "next move", since=arbiter.stops)  # asked for after the stop: goes
    assert order == ["stop", "next move"]


async def test_a_move_asked_for_while_a_stop_is_pending_is_refused_at_once():
    arbiter = LineArbiter()
    holder = _Holder(arbiter)
    await holder.holding.wait()
    order: list[str] = []
    stop = asyncio.create_task(_use(arbiter, "stop", order, "stop"))
    await _until(lambda: arbiter.stop_pending, "the stop asked")
    with pytest.raises(StoppedFirst):
        await _use(arbiter, "command", order, "move", since=arbiter.stops)
    holder.release.set()
    await asyncio.gather(holder.task, stop)
    assert order == ["stop"]


async def test_a_held_synchronised_start_is_dropped_when_a_stop_asks():
    arbiter = LineArbiter()
    order: list[str] = []

    async def synchronised_move() -> None:
        since = arbiter.stops
        async with arbiter.command(since=since):
            order.append("setup")
            await hold_until_send(arbiter, time.time() + 1e9, 0.0, since)  # never, unless stopped
            order.append("move")

    move = asyncio.create_task(synchronised_move())
    await _until(lambda: order == ["setup"], "the move holds the line")
    await _use(arbiter, "stop", order, "stop")
    with pytest.raises(StoppedFirst):
        await move
    assert order == ["setup", "stop"]


async def test_a_command_pausing_on_the_line_steps_aside_for_a_stop_and_resumes_before_the_queue():
    arbiter = LineArbiter()
    order: list[str] = []
    results: list[bool] = []
    paused = asyncio.Event()

    async def spaced_command() -> None:
        async with arbiter.command():
            paused.set()
            results.append(await arbiter.pause(1e9))  # e.g. the CR1's spacing between messages
            order.append("spaced command")

    spaced = asyncio.create_task(spaced_command())
    await paused.wait()
    others = [asyncio.create_task(_use(arbiter, "command", order, "queued command")),
              asyncio.create_task(_use(arbiter, "poll", order, "poll"))]
    await _until(lambda: arbiter.waiting("command") == 1 and arbiter.waiting("poll") == 1, "queued")
    await _use(arbiter, "stop", order, "stop")
    await asyncio.gather(spaced, *others)
    assert order == ["stop", "spaced command", "queued command", "poll"]
    assert results == [False]  # its wait was cut short: it measures the spacing again


async def test_cancelled_waiters_leave_the_line_usable():
    arbiter = LineArbiter()
    holder = _Holder(arbiter)
    await holder.holding.wait()
    order: list[str] = []
    doomed = asyncio.create_task(_use(arbiter, "command", order, "cancelled"))
    await _until(lambda: arbiter.waiting("command") == 1, "queued")
    doomed.cancel()
    holder.release.set()
    await holder.task
    with pytest.raises(asyncio.CancelledError):
        await doomed
    await _use(arbiter, "poll", order, "poll")
    assert order == ["poll"] and not arbiter.held


async def test_a_holder_cancelled_while_stepped_aside_does_not_release_the_stops_line():
    arbiter = LineArbiter()
    stop_has_line = asyncio.Event()
    stop_may_end = asyncio.Event()
    paused = asyncio.Event()

    async def spaced_command() -> None:
        async with arbiter.command():
            paused.set()
            await arbiter.pause(1e9)

    async def stop() -> None:
        async with arbiter.stop():
            stop_has_line.set()
            await stop_may_end.wait()

    spaced = asyncio.create_task(spaced_command())
    await paused.wait()
    stopping = asyncio.create_task(stop())
    await stop_has_line.wait()
    spaced.cancel()
    with pytest.raises(asyncio.CancelledError):
        await spaced
    assert arbiter.held  # still the stop's
    order: list[str] = []
    poll = asyncio.create_task(_use(arbiter, "poll", order, "poll"))
    await _until(lambda: arbiter.waiting("poll") == 1, "the poll waits for the stop")
    stop_may_end.set()
    await asyncio.gather(stopping, poll)
    assert order == ["poll"] and not arbiter.held


async def test_a_non_move_holding_for_its_moment_lets_a_stop_through_and_keeps_waiting():
    arbiter = LineArbiter()
    order: list[str] = []
    holding = asyncio.Event()

    async def timed_line() -> None:
        async with arbiter.command():
            holding.set()
            await hold_until_send(arbiter, time.time() + 0.2, 0.0, None)
            order.append("timed line")

    timed = asyncio.create_task(timed_line())
    await holding.wait()
    await _use(arbiter, "stop", order, "stop")
    await timed
    assert order == ["stop", "timed line"]


async def test_lines_written_behind_the_holder_read_next_in_order_ahead_of_a_waiting_stop():
    arbiter = LineArbiter()
    holder = _Holder(arbiter)
    await holder.holding.wait()
    order: list[str] = []
    tasks = [asyncio.create_task(_use(arbiter, "command", order, "queued move", since=arbiter.stops)),
             asyncio.create_task(_use(arbiter, "stop", order, "queued stop"))]
    await _until(lambda: arbiter.waiting("command") == 1 and arbiter.waiting("stop") == 1, "queued")

    async def written_behind(name: str, *, stop: bool) -> None:
        async with arbiter.stop(next_in_line=True) if stop else arbiter.command(next_in_line=True):
            order.append(name)
            await asyncio.sleep(0)

    behind = [asyncio.create_task(written_behind("move behind", stop=False)),
              asyncio.create_task(written_behind("stop behind", stop=True))]
    await _until(lambda: arbiter.waiting("next") == 2, "both behind")
    holder.release.set()
    with pytest.raises(StoppedFirst):
        await tasks[0]  # asked for before the STOPs, never on the wire: dropped
    await asyncio.gather(holder.task, tasks[1], *behind)
    assert order == ["move behind", "stop behind", "queued stop"]
    assert not arbiter.held and not arbiter.stop_pending


async def test_a_move_waiting_for_its_moment_without_the_line_is_dropped_when_a_stop_asks():
    arbiter = LineArbiter()
    since = arbiter.stops
    waiting = asyncio.create_task(arbiter.wait_unless_stopped(1e9, since))
    await asyncio.sleep(0)
    assert not waiting.done()
    order: list[str] = []
    await _use(arbiter, "stop", order, "stop")
    with pytest.raises(StoppedFirst):
        await waiting
    await arbiter.wait_unless_stopped(0.0, arbiter.stops)  # asked for after the stop: no objection
    assert order == ["stop"]
