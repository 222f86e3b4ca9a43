"""Sequences without dead time, as the simulators saw them (both in this process, one clock):
steps overlap only where the runner's rule allows, the CR1 line keeps the manual's 100 ms
between messages while a move runs, coord/state reports each step's predicted and measured
time, and a STOP or an abort while a step waits on the servers still stops both devices.

On the folder's one cell (conftest.py); the overlap sequence runs once for the three tests
that read its record. An arm slower than its model needs a simulator of its own:
tests/coordinator/test_sequence_slow_arm.py."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

import pytest
import pytest_asyncio

from armhand.tools.bench.coord import POSES
from tests.fixtures.whole_cell import SLOW, SimulatedCellHarness, ready_from_anywhere

pytestmark = [pytest.mark.cell, pytest.mark.timeout(180), pytest.mark.asyncio(loop_scope="package")]

SETTLE_MS = 150
# Each rule of the runner at least once (see armhand.coordinator.runner):
OVERLAP_SEQUENCE = {"name": "overlap", "steps": [
    {"name": "home", "hand": {"op": "home"}},
    {"name": "sync 1", "arm": {"op": "mvj", "target": POSES[0]}, "shape": "open"},
    {"name": "arm after sync", "arm": {"op": "mvj", "target": POSES[1]}},  # handed over, mode wait
    {"name": "arm after arm", "arm": {"op": "mvj", "target": POSES[0]}},  # queued on the arm server
    {"name": "hand after arm", "shape": "power", "settle_ms": SETTLE_MS},  # waits for the arm seen stopped
    {"name": "arm after hand", "arm": {"op": "mvj", "target": POSES[1]}},  # after the hand's end + settle
    {"name": "sync 2", "arm": {"op": "mvj", "target": POSES[0]}, "shape": "open"},
]}  # fmt: skip
ARM_STEPS = (1, 2, 3, 5, 6)  # the steps that move the arm, in order
HAND_STEPS = (0, 1, 4, 6)


@dataclass
class Run:
    final: dict
    arm: list[tuple[float, float]]  # (start, end) of each arm motion, loop clock
    hand: list[tuple[float, float]]  # the same for the hand
    lines: list[tuple[float, str]] = field(default_factory=list)  # (arrival, line) on the CR1 line
    states: list[dict] = field(default_factory=list)  # coord/state as published during the run


def _tap_lines(cell: SimulatedCellHarness, lines: list[tuple[float, str]]) -> None:
    pending = bytearray()
    started: list[float] = []

    def tap(data: bytes, at: float) -> None:
        if not pending:
            started.append(at)  # a line's first byte: when the driver wrote it
        pending.extend(data)
        while b"\r" in pending:
            end = pending.index(b"\r")
            lines.append((started.pop(0) if started else at, bytes(pending[:end]).decode("latin-1")))
            del pending[: end + 1]
            if pending:
                started.append(at)

    cell.cr1.pty.input_tap = tap


@pytest_asyncio.fixture(loop_scope="package", scope="module")
async def overlap_run(cell: SimulatedCellHarness) -> Run:
    client = cell.client
    await ready_from_anywhere(cell)
    await client.arm.mvj(POSES[1])
    await client.arm.wait_stop()
    arm_before, hand_before = len(cell.arm_motions()), len(cell.hand_moves())
    lines: list[tuple[float, str]] = []
    _tap_lines(cell, lines)
    states: list[dict] = []
    try:
        accepted = await client.coord.run(sequence=OVERLAP_SEQUENCE)
        final = await client.coord.follow(accepted["sequence"], states.append, timeout=60)
    finally:
        cell.cr1.pty.input_tap = None
    return Run(final, cell.arm_motions()[arm_before:], cell.hand_moves()[hand_before:], lines, states)


async def test_steps_overlap_only_where_allowed(overlap_run: Run):
    run = overlap_run
    assert run.final["state"] == "done", run.final.get("reason")
    assert len(run.arm) == len(ARM_STEPS) and len(run.hand) == len(HAND_STEPS), (run.arm, run.hand)
    arm = dict(zip(ARM_STEPS, run.arm, strict=True))
    hand = dict(zip(HAND_STEPS, run.hand, strict=True))
    tolerance = 0.002  # the two simulators' records: one clock, a loop turn apart at most
    # The arm runs one move at a time, in order (the CR1 itself would refuse a move during RUN).
    for (_, end), (start, _) in zip(run.arm, run.arm[1:], strict=False):
        assert start >= end - tolerance
    # The hand closes only once the arm has arrived, the arm leaves only once the hand has
    # closed and settled.
    assert hand[4][0] >= arm[3][1] - tolerance
    assert arm[5][0] >= hand[4][1] + SETTLE_MS / 1000.0 - tolerance
    # The synchronised steps start together, after the home and the previous arm move.
    assert hand[1][0] >= hand[0][1] - tolerance
    assert hand[6][0] >= arm[5][1] - tolerance
    for step in (1, 6):
        assert abs(arm[step][0] - hand[step][0]) < 0.05, (step, arm[step], hand[step])
    # Outside the synchronised steps, no arm move overlaps a hand move.
    for step, (a_start, a_end) in arm.items():
        for other, (h_start, h_end) in hand.items():
            if other != step:
                assert a_end <= h_start + tolerance or h_end <= a_start + tolerance, (step, other)
    # Where the CR1 allows it, the next move was handed over early: the variable of the
    # move queued behind "arm after sync" reached the controller while that move ran.
    start, end = arm[2]
    assert any(start < at < end and "EXECJAH1=" in line for at, line in run.lines), run.lines


async def test_cr1_line_keeps_100_ms_between_messages_while_a_move_runs(overlap_run: Run):
    starts = [at for at, _ in overlap_run.lines]
    checked = 0
    for previous, (at, line) in zip(starts, overlap_run.lines[1:], strict=False):
        if any(start < at < end for start, end in overlap_run.arm):
            checked += 1
            # Arrivals are when this process read the pty: a loaded loop reads a line late
            # (and so the next one seemingly early) by up to tens of ms; a driver without the
            # spacing would send DSTATEs ~33 ms apart.
            assert at - previous >= 0.1 - 0.02, (line, at - previous)
    # Polls, variables and statements were sent while moving: about three lines a move at the
    # line's 4-5 messages a second, fewer when a loaded machine stretches the exchanges.
    assert checked >= 2 * len(ARM_STEPS)


async def test_per_step_report_in_coord_state(overlap_run: Run):
    final = overlap_run.final
    times = final["step_times"]
    assert [t["name"] for t in times] == [s["name"] for s in OVERLAP_SEQUENCE["steps"]]
    assert final["predicted_s"] == pytest.approx(sum(t["predicted_s"] for t in times), abs=1e-3)
    for index, timing in enumerate(times):
        assert timing["started_s"] is not None and timing["measured_s"] is not None, timing
        if index in ARM_STEPS or index in HAND_STEPS[1:]:
            assert timing["predicted_s"] > 0, timing
    # Steps start in order.
    starts = [t["started_s"] for t in times]
    assert starts[1:] == sorted(starts[1:])
    # Published while running: the report fills in step by step.
    running = [s for s in overlap_run.states if s.get("state") == "running" and s.get("step_times")]
    assert running and any(t.get("measured_s") is None for t in running[0]["step_times"])


# -- a STOP or an abort while steps wait on the servers ---------------------------------------

QUEUED_SEQUENCE = {"name": "queued", "steps": [
    {"name": "slow 1", "arm": {"op": "mvj", "target": SLOW[0]}},
    {"name": "slow 2", "arm": {"op": "mvj", "target": SLOW[1]}},  # queued on the arm server
    {"name": "sync", "arm": {"op": "mvj", "target": SLOW[0]}, "shape": "power"},
]}  # fmt: skip


async def _wait_for(condition, timeout: float = 10.0) -> None:
    async with asyncio.timeout(timeout):
        while not condition():
            await asyncio.sleep(0.01)


async def test_stop_during_a_queued_step_stops_both_and_drops_the_queued_move(cell: SimulatedCellHarness):
    await ready_from_anywhere(cell, jovrd=15)  # slow: STOP and alarm find the first legs running
    arm_before = len(cell.arm_motions())
    refused: asyncio.Future = asyncio.get_running_loop().create_future()

    def on_event(event: dict) -> None:
        if event.get("kind") == "refused" and not refused.done():
            refused.set_result(event)

    subscription = cell.client.arm.subscribe(on_event, events=True)
    lines: list[tuple[float, str]] = []
    _tap_lines(cell, lines)
    try:
        accepted = await cell.client.coord.run(sequence=QUEUED_SEQUENCE)
        follow = asyncio.ensure_future(cell.client.coord.follow(accepted["sequence"], timeout=30))
        # The second step is with the arm server (mode wait: its variable is written) while
        # the first one runs.
        await _wait_for(lambda: cell.cr1.snapshot().moving and sum("EXECJAH1=" in line for _, line in lines) >= 2)
    finally:
        cell.cr1.pty.input_tap = None
    await cell.client.coord.stop()
    final = await follow
    assert final["state"] == "aborted" and "stop" in final["reason"]
    event = await asyncio.wait_for(refused, 5)  # the queued move, dropped by the STOP
    assert "stop" in event["message"]
    await _wait_for(lambda: not cell.cr1.snapshot().moving and not cell.ssc32.moving)
    await cell.client.arm.wait_stop()
    assert len(cell.arm_motions()) == arm_before + 1  # the queued move never reached the CR1
    subscription.undeclare()


async def test_alarm_during_a_handed_over_step_stops_both(cell: SimulatedCellHarness):
    await ready_from_anywhere(cell, jovrd=15)  # slow: STOP and alarm find the first legs running
    states: list[dict] = []
    accepted = await cell.client.coord.run(sequence=QUEUED_SEQUENCE)
    follow = asyncio.ensure_future(cell.client.coord.follow(accepted["sequence"], states.append, timeout=30))
    # The synchronised step is with both servers (held for its start_at) while "slow 2" runs.
    await _wait_for(lambda: cell.cr1.snapshot().moving and any(s.get("step") == 3 for s in states), 30)
    await cell.cr1.inject("alarm")
    final = await follow
    assert final["state"] == "aborted" and "alarm" in final["reason"]
    await _wait_for(lambda: not cell.cr1.snapshot().moving and not cell.ssc32.moving)
    await cell.client.arm.reset()
