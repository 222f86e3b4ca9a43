"""The hand's line, full duplex: the simulated SSC-32 reads and executes a command while it
still sends an earlier answer; the server writes a move or STOP right behind a poll's lines
instead of after the poll's answer; at rest a poll asks one servo, in turn, while moving
every servo in short lines; the state stays right with those polls; a synchronised start
finds no poll on the line."""

from __future__ import annotations

import asyncio
import time

import numpy as np
import pytest

from armhand.hand.calibration_file import default_calibration
from armhand.hand.simulator import Ssc32Model, Ssc32Simulator
from armhand.hand.simulator.parser import SimQueryMoving, SimQueryPulses
from armhand.runtime.serial_link import LineFraming, SerialLink
from tests.fixtures.hand_cell import hand_cell
from tests.hand.test_power_up import listen
from tests.stop.gated_cells import gated_hand

pytestmark = pytest.mark.timeout(60)

CAL = default_calibration()
CHANNELS = sorted(CAL.channels)


def _posture(fraction: float) -> np.ndarray:
    q = CAL.usable_lo + fraction * (CAL.usable_hi - CAL.usable_lo)
    q[0, :4] = 0.0
    return q


async def test_the_simulator_executes_a_move_while_it_still_sends_an_earlier_qp_answer(tmp_path):
    async with Ssc32Simulator(link_path=str(tmp_path / "ssc32"), initial_pulses=dict.fromkeys(CHANNELS, 1500)) as sim:
        link = await SerialLink.open(sim.path, LineFraming(115200))
        try:
            qp = b"".join(b"QP%d" % channel for channel in CHANNELS) + b"\r"  # the wire's bytes, written out
            move = b"#15P1700T1000\r"
            link.write(qp + move + b"Q\r")
            answer = await link.read_exactly(len(CHANNELS) + 1, timeout=5)
        finally:
            await link.close()
        assert answer[:-1] == bytes([150] * len(CHANNELS))  # QP: the pulses before the move
        assert answer[-1:] == b"+"  # the move runs, behind the QP answer
        qp_start = list(sim.line_starts)[-3].at
        started, duration = sim.model.move_history[-1]
        char = sim.framing.char_time_s
        # The move began when its CR arrived, while the 16 QP answer bytes were still going out.
        assert started == pytest.approx(qp_start + (len(qp) + len(move)) * char, abs=1e-6)
        assert started < qp_start + (len(qp) + len(CHANNELS)) * char
        assert duration == pytest.approx(1.0)


async def test_a_move_goes_out_behind_a_poll_before_its_answer_and_executes(tmp_path, zenoh_endpoint):
    async with gated_hand(tmp_path, zenoh_endpoint) as cell:
        q = _posture(0.4)
        await cell.held(lambda line: line.startswith("QP"), "a poll's QP line")
        moving = asyncio.create_task(cell.client.hand.move(q, ms=300))
        await cell.until(lambda: any(line.startswith("#") for line in cell.gate.since_held()), "the move on the wire")
        assert cell.gate.holding.is_set() and not moving.done()  # the poll's answer still owed
        cell.gate.release()
        reply = await moving
        assert reply["ok"] and reply["ms"] == 300
        expected = CAL.check_joints(q).pulses
        assert cell.sim.targets() == {**cell.sim.targets(), **expected}
        await cell.client.hand.wait_stop(timeout_s=5)
        assert cell.sim.pulses() == pytest.approx(expected, abs=0.5)


def _polls(commands: list[object]) -> list[list[object]]:
    """The received commands cut into polls: QP lines up to and including each Q."""
    polls, current = [], []
    for command in commands:
        current.append(command)
        if isinstance(command, SimQueryMoving):
            polls.append(current)
            current = []
    return polls


async def test_at_rest_a_poll_asks_one_servo_in_turn_and_while_moving_every_servo_in_short_lines(
        tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        states = await listen(cell)
        mark = len(states.seen)
        await states.wait_for(lambda _: len(states.seen) >= mark + 40)
        rest = _polls([line.command for line in list(cell.sim.received_lines)[-80:]])[1:]
        assert len(rest) >= 16
        for poll in rest:
            assert len(poll) == 2 and isinstance(poll[0], SimQueryPulses) and len(poll[0].channels) == 1
        asked = [poll[0].channels[0] for poll in rest[:16]]
        assert sorted(asked) == CHANNELS  # every servo re-read within 16 polls

        await cell.client.hand.move(_posture(0.6), ms=600)
        mark = len(states.seen)
        await states.wait_for(lambda _: len(states.seen) >= mark + 10)
        assert cell.sim.moving
        moving = _polls([line.command for line in list(cell.sim.received_lines)[-40:]])[1:]
        assert len(moving) >= 2
        for poll in moving:
            lines, q = poll[:-1], poll[-1]
            assert isinstance(q, SimQueryMoving)
            assert all(isinstance(line, SimQueryPulses) and len(line.channels) <= 2 for line in lines)
            assert sorted(channel for line in lines for channel in line.channels) == CHANNELS


async def test_the_state_follows_positions_motion_and_unpositioned_servos_with_one_poll(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        states = await listen(cell)
        q = _posture(0.6)
        mark = len(states.seen)
        await hand.move(q, ms=400)
        began = await states.wait_for(lambda s: s in states.seen[mark:] and s["moving"])
        ended = await states.wait_for(lambda s: s in states.seen[mark:] and not s["moving"] and s["t"] > began["t"])
        expected = CAL.check_joints(q).pulses
        settled = await states.wait_for(lambda s: s["t"] >= ended["t"] and s["pw"] == {str(c): p for c, p in
                                                                                        _qp(expected).items()})
        np.testing.assert_allclose(np.array(settled["q"]), q, atol=0.6)
        assert settled["unpositioned"] == []

        # The board loses two servos' pulses (as after P0): the next polls say so.
        lost = (31, 7)
        known = {ch: int(cell.sim.pulse(ch)) for ch in CHANNELS if ch not in lost}
        cell.sim.model = Ssc32Model(CAL.own_speed_us_per_s(), initial_pulses=known, version=cell.sim.model.version)
        state = await states.wait_for(lambda s: s["unpositioned"] == sorted(lost))
        assert state["pw"]["31"] == 0 and state["pw"]["7"] == 0 and not state["moving"]


def _qp(pulses: dict[int, int]) -> dict[int, int]:
    """What QP reads back of `pulses` (10 us steps)."""
    return {channel: int(pulse / 10 + 0.5) * 10 for channel, pulse in pulses.items()}


async def test_a_synchronised_start_pauses_polling_just_ahead_and_finds_the_line_free(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        server = cell.server
        char = cell.sim.framing.char_time_s
        # The wire as the simulator sees it: each write follows what is still on the way.
        arrivals: list[tuple[float, bytes, float]] = []  # (arrived, bytes, the line free from)
        free = [0.0]

        def tap(data: bytes, at: float) -> None:
            arrivals.append((at, data, free[0]))
            free[0] = max(at, free[0]) + len(data) * char

        cell.sim.pty.input_tap = tap
        lead = 0.4
        start_at = time.time() + lead
        reply = await cell.client.hand.command("move", q=_posture(0.5).tolist(), ms=300, start_at=start_at)
        assert reply["ok"]
        moves = [(at, line_free) for at, data, line_free in arrivals if data.startswith(b"#")]
        assert len(moves) == 1
        at, line_free = moves[0]
        polls_before = [data for arrived, data, _ in arrivals if arrived < at and data.startswith(b"QP")]
        # Polls went on during the lead, and the line was free when the synchronised move came.
        assert len(polls_before) > 10
        assert line_free <= at
        assert server.line.starts.pauses >= 1


async def test_a_synchronised_start_goes_out_at_its_moment_behind_a_poll_still_owed_its_answer(
        tmp_path, zenoh_endpoint):
    async with gated_hand(tmp_path, zenoh_endpoint) as cell:
        await cell.held(lambda line: line.startswith("QP"), "a poll's QP line")
        start_at = time.time() + 0.3
        synchronised = asyncio.create_task(
            cell.client.hand.command("move", q=_posture(0.5).tolist(), ms=300, start_at=start_at))
        await cell.until(lambda: any(line.startswith("#") for line in cell.gate.since_held()), "the move on the wire")
        written = time.time()
        assert cell.gate.holding.is_set() and not synchronised.done()  # the poll's answer still owed
        assert written >= start_at - 0.05  # at its moment, not as soon as asked
        cell.gate.release()
        assert (await synchronised)["ok"]
        assert cell.sim.targets() == {**cell.sim.targets(), **CAL.check_joints(_posture(0.5)).pulses}
