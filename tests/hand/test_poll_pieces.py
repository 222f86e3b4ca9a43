"""A poll goes out in pieces (short QP lines, each handed over when the one before is nearly
out on the wire) so that a move arriving mid-poll goes out at the next line boundary: the
poll is cut there (its other lines and its Q never go out), its answer is one byte per
servo asked so far and is still read right, and the move follows. At rest a poll asks one
servo in turn; a reading that differs from the last (a reset reads 0) makes the next
poll full again.

The move-mid-poll tests run the line at 2400 baud (one of the SSC-32's jumper settings):
a full poll then takes ~0.3 s on the wire, so a request sent when its first line arrives
lands while it is still going out."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from armhand.hand.calibration_file import default_calibration
from armhand.hand.protocol import RemoteProtocolError
from armhand.hand.server.poll_plan import PollPlan
from armhand.hand.server.poll_request import PollRequest, poll_cycle_chars
from armhand.hand.server.poll_stream import PIECE_LEAD_CHARS
from armhand.hand.simulator.parser import SimGroupMove, SimQueryMoving, SimQueryPulses
from tests.fixtures.hand_cell import hand_cell
from tests.hand.test_power_up import listen

pytestmark = pytest.mark.timeout(90)

CAL = default_calibration()
CHANNELS = tuple(sorted(CAL.channels))
SLOW_BAUD = 2400


def _posture(fraction: float) -> np.ndarray:
    q = CAL.usable_lo + fraction * (CAL.usable_hi - CAL.usable_lo)
    q[0, :4] = 0.0
    return q


# -- the request and the plan, without a line -------------------------------------------


def test_a_full_request_goes_out_as_short_qp_lines_with_the_q_behind_the_last():
    request = PollRequest.for_channels(CHANNELS, per_line=2)
    pieces = []
    while not request.done:
        pieces.append(request.next_piece())
    assert pieces[0] == b"QP7QP8\r" and pieces[-1] == b"QP30QP31\rQ\r"
    assert len(pieces) == 8 and request.q_sent and request.answer_length == 17
    assert request.total_bytes == sum(map(len, pieces)) == request.sent_bytes
    moving, pulses = request.read(bytes([150] * 16) + b"+")
    assert moving is True and pulses == dict.fromkeys(CHANNELS, 1500)
    full = request.fresh()
    while not full.done:
        full.next_piece()
    with pytest.raises(RemoteProtocolError):
        full.read(bytes([150] * 16) + b"x")


def test_a_request_cut_after_two_lines_answers_one_byte_per_servo_asked_and_says_nothing_of_motion():
    request = PollRequest.for_channels(CHANNELS, per_line=2)
    request.next_piece()
    request.next_piece()
    request.cut_short()
    assert request.done and not request.q_sent
    assert request.asked == CHANNELS[:4] and request.answer_length == 4
    moving, pulses = request.read(bytes([120, 130, 140, 150]))
    assert moving is None and pulses == dict(zip(CHANNELS[:4], (1200, 1300, 1400, 1500), strict=True))


def test_the_cycle_counts_each_lines_answer_back_while_the_next_line_goes_out():
    # One line "QP7\r" + "Q\r": QP's byte after 4 characters, Q's after 6, each one long.
    assert poll_cycle_chars(PollRequest.for_channels((7,), per_line=1)) == 7
    # Two lines of one servo: "QP7\r" "QP8\rQ\r": answers at 4-5, 8-9, and Q's 10-11.
    assert poll_cycle_chars(PollRequest.for_channels((7, 8), per_line=1)) == 11
    # The same two servos in one line: "QP7QP8\r" "Q\r": 7-9, then Q's 9-10.
    assert poll_cycle_chars(PollRequest.for_channels((7, 8), per_line=2)) == 10


def test_the_plan_reads_everything_after_a_command_and_one_servo_in_turn_at_rest():
    plan = PollPlan(CHANNELS, 10 / 115200)
    last = dict.fromkeys(CHANNELS, 1500)
    first = plan.next(moving=False, command_written_at=-1.0)
    assert len(first.asked) == 0 and first.pieces == 8  # nothing read on this connection yet
    _complete(first)
    plan.took(first, 1.0, last, last, superseded=False)
    light = [plan.next(moving=False, command_written_at=0.5) for _ in range(16)]
    for request in light:
        _complete(request)
    assert sorted(request.asked[0] for request in light) == list(CHANNELS)
    assert all(request.pieces == 1 and len(request.asked) == 1 for request in light)
    assert plan.next(moving=True, command_written_at=0.5).pieces == 8  # something moves
    assert plan.next(moving=False, command_written_at=2.0).pieces == 8  # a command since the last full reading


def test_the_plan_reads_everything_after_a_light_reading_that_differs_or_a_cut_poll():
    plan = PollPlan(CHANNELS, 10 / 115200)
    last = dict.fromkeys(CHANNELS, 1500)
    full = _complete(plan.next(moving=False, command_written_at=-1.0))
    plan.took(full, 1.0, last, last, superseded=False)
    light = _complete(plan.next(moving=False, command_written_at=0.0))
    plan.took(light, 2.0, {light.asked[0]: 1500}, last, superseded=False)
    assert plan.next(moving=False, command_written_at=0.0).pieces == 1  # it agreed: still light
    reset = _complete(plan.next(moving=False, command_written_at=0.0))
    plan.took(reset, 3.0, {reset.asked[0]: 0}, last, superseded=False)  # the board was reset
    cut = plan.next(moving=False, command_written_at=0.0)
    assert cut.pieces == 8
    cut.next_piece()
    cut.cut_short()
    plan.took(cut, 4.0, {CHANNELS[0]: 0, CHANNELS[1]: 0}, last, superseded=True)
    assert plan.next(moving=False, command_written_at=0.0).pieces == 8  # cut: read everything again


def _complete(request: PollRequest) -> PollRequest:
    while not request.done:
        request.next_piece()
    return request


# -- on the line -----------------------------------------------------------------------------


async def test_a_move_arriving_mid_poll_goes_out_at_the_line_boundary_and_the_answers_stay_right(
        tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint, baud=SLOW_BAUD) as cell:
        char = cell.sim.framing.char_time_s
        chunks: list[tuple[float, bytes, float]] = []  # (handed over, bytes, when the line was free)
        free = [0.0]

        def tap(data: bytes, at: float) -> None:
            chunks.append((at, data, free[0]))
            free[0] = max(at, free[0]) + len(data) * char

        readings: list[tuple[tuple[int, ...], bool, dict[int, int]]] = []  # (asked, cut, pulses) of each poll
        took = cell.server.poller._took

        def recording(request, asked_at, moving, pulses):
            readings.append((request.asked, request.cut, dict(pulses)))
            took(request, asked_at, moving, pulses)

        cell.server.poller._took = recording
        cell.sim.pty.input_tap = tap
        hand = cell.client.hand
        await hand.move(_posture(0.2), ms=0)
        await hand.wait_stop(timeout_s=10)
        before = {channel: int(cell.sim.pulse(channel) / 10 + 0.5) * 10 for channel in CHANNELS}
        for _attempt in range(3):  # a loaded machine may stall past a whole poll: try again
            first = await _full_poll_begins(cell, chunks)
            reply = await hand.move(_posture(0.2), ms=200, mode="now")  # to where it is: nothing moves
            assert reply["ok"]
            sent = [data for _, data, _ in chunks[first:]]
            move = next(i for i, data in enumerate(sent) if data.startswith(b"#"))
            if b"Q\r" not in b"".join(sent[:move]):
                break
        cut = sent[:move]
        # The poll's lines up to the move (the pty may deliver two writes in one read): whole
        # QP lines, not all of them, and no Q among them.
        cut_lines = b"".join(cut).split(b"\r")
        assert cut_lines[-1] == b"" and sent[move].endswith(b"\rQ\r"), sent
        cut_lines = cut_lines[:-1]
        assert 1 <= len(cut_lines) < 8 and all(line.startswith(b"QP") for line in cut_lines), sent
        # Written behind the line in flight: at most that line's wire time after it arrived,
        # and the little a line is handed over ahead of the one before it; the simulator
        # times arrivals by when its loop read them, which a loaded machine delays by up to a
        # line (30 ms here): well under the rest of the poll (8 lines) all the same.
        at, _, line_free = chunks[first + move]
        assert line_free - at <= (2 * len(cut[-1]) + PIECE_LEAD_CHARS) * char
        # On the board: the cut poll's QP lines, then the move, then its Q.
        lines = [line.command for line in cell.sim.received_lines]
        index = max(i for i, command in enumerate(lines) if isinstance(command, SimGroupMove))
        assert isinstance(lines[index + 1], SimQueryMoving)
        before_move = lines[index - len(cut_lines):index]
        assert all(isinstance(command, SimQueryPulses) for command in before_move)
        asked = [channel for command in before_move for channel in command.channels]
        assert asked == list(CHANNELS[:len(asked)]) and len(asked) == 2 * len(cut_lines)
        # The answers were read in order: the cut poll gave the model exactly the servos it
        # asked, with the board's pulses, and nothing failed on the line.
        await hand.wait_stop(timeout_s=10)
        cut_reading = next(pulses for channels, cut, pulses in reversed(readings) if cut and list(channels) == asked)
        assert cut_reading == {channel: before[channel] for channel in asked}
        assert cell.server.link.failures == 0 and cell.server.line.fault is None
        state = await hand.get_state()
        assert {int(channel): pw for channel, pw in state.pw.items()} == before


async def _full_poll_begins(cell, chunks: list[tuple[float, bytes, float]], timeout: float = 10.0) -> int:
    """The index in `chunks` of the first line of a full poll begun from now on (at rest
    the server polls one servo: the plan is told to read every servo, as after a command,
    until such a poll begins)."""
    mark = len(chunks)
    async with asyncio.timeout(timeout):
        while True:
            found = next((i for i in range(mark, len(chunks)) if chunks[i][1].startswith(b"QP7QP8\r")), None)
            if found is not None:
                return found
            cell.server.poller.plan.restart()
            await asyncio.sleep(0.002)


async def test_a_reset_seen_by_a_light_poll_makes_the_next_poll_read_every_servo(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        states = await listen(cell)
        plan = cell.server.poller.plan
        await states.wait_for(lambda _: plan.light_polls >= 20)
        mark = len(cell.sim.received_lines)
        cell.power_cycle()
        await states.wait_for(lambda s: s["unpositioned"] == list(CHANNELS))
        polls = _polls_after(cell, mark)
        # The first poll after the reset reads one servo (0), the next one reads every servo.
        assert len(polls[0]) == 1 and len(polls[1]) == len(CHANNELS), polls[:3]


def _polls_after(cell, mark: int) -> list[list[int]]:
    """The channels each poll asked, for the polls received after `mark`."""
    polls, current = [], []
    for line in list(cell.sim.received_lines)[mark:]:
        if isinstance(line.command, SimQueryPulses):
            current.extend(line.command.channels)
        elif isinstance(line.command, SimQueryMoving):
            polls.append(current)
            current = []
    return [poll for poll in polls if poll]


async def test_polled_as_fast_as_the_line_allows_the_next_poll_goes_out_while_the_answer_comes_back(
        tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        server, char = cell.server, cell.sim.framing.char_time_s
        readings: list[tuple[float, dict[int, int]]] = []
        took = server.poller._took

        def recording(request, asked_at, moving, pulses):
            readings.append((asyncio.get_running_loop().time(), dict(pulses)))
            took(request, asked_at, moving, pulses)

        server.poller._took = recording
        chunks: list[tuple[float, bytes]] = []
        cell.sim.pty.input_tap = lambda data, at: chunks.append((at, data))
        server.poller.period_s = 0.0005  # as fast as the line allows
        await cell.client.hand.move(_posture(0.7), ms=1500)
        followed = server.line.stream.followed
        mark = len(readings)
        await _until_count(lambda: len(readings) - mark, 40)
        assert server.line.stream.followed - followed >= 20  # polls went out behind polls
        # A poll's first line went out before the poll ahead of it could have been answered:
        # handed over less than the last line's own wire time (its Q included) after that
        # line, where an answer comes a character after it at the earliest.
        firsts = [at for at, data in chunks if data.startswith(b"QP7QP8\r")]
        lasts = [at for at, data in chunks if data.endswith(b"QP30QP31\rQ\r")]
        assert any(0 <= first - last < len(b"QP30QP31\rQ\r") * char for first in firsts for last in lasts)
        assert server.link.failures == 0 and server.line.fault is None
        await cell.client.hand.wait_stop(timeout_s=10)
        server.poller.period_s = 0.01
        expected = CAL.check_joints(_posture(0.7)).pulses
        state = await cell.client.hand.get_state()
        assert all(abs(state.pw[str(channel)] - pulse) <= 10 for channel, pulse in expected.items())


async def _until_count(count, at_least: int, timeout: float = 10.0) -> None:
    async with asyncio.timeout(timeout):
        while count() < at_least:
            await asyncio.sleep(0.005)
