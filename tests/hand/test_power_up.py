"""Servos with no known position: after power-up the SSC-32 answers QP 0 for a servo and
ignores the time of its first move, so the servo would jump. The hand server lists them,
refuses a timed move of any of them (nothing on the wire) and positions them with `home`.
Against the SSC-32 simulator on a real pty, through real Zenoh."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest

from armhand.client import Refused
from armhand.hand.calibration_file import default_calibration
from tests.fixtures.hand_cell import HandCell, hand_cell

pytestmark = pytest.mark.timeout(60)

CAL = default_calibration()
ALL = sorted(CAL.channels)
NAN = math.nan


def one_joint(finger: int, joint: int, angle: float) -> np.ndarray:
    q = np.full((4, 5), NAN)
    q[joint - 1, finger - 1] = angle
    return q


class States:
    """Every HandState since `listen`, in arrival order."""

    def __init__(self) -> None:
        self.seen: list[dict] = []

    async def wait_for(self, found, timeout: float = 10.0) -> dict:
        async with asyncio.timeout(timeout):
            while True:
                for state in self.seen:
                    if found(state):
                        return state
                await asyncio.sleep(0.01)


async def listen(cell: HandCell) -> States:
    states = States()
    cell.client.hand.subscribe(states.seen.append)
    await states.wait_for(lambda s: True)
    return states


async def refused_not_ready(cell: HandCell, **move) -> str:
    sent = len(cell.move_lines())
    with pytest.raises(Refused) as error:
        if "pw" in move:
            await cell.client.hand.move_pulses(**move)
        else:
            await cell.client.hand.command("move", **{**move, "q": move["q"].tolist()})
    assert error.value.code == "not_ready"
    assert len(cell.move_lines()) == sent  # nothing reached the board
    return error.value.message


async def test_a_timed_first_move_of_unpositioned_servos_is_refused_and_nothing_is_sent(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint, initial_pulse=None) as cell:
        state = await cell.client.hand.get_state()
        assert state.connected and state.unpositioned == ALL
        by_channel = {servo.channel: servo for servo in state.unpositioned_joints}
        assert (by_channel[15].finger, by_channel[15].joint, by_channel[15].name) == (1, 2, "finger 1 (index) q2")
        assert set(by_channel) == set(ALL)

        message = await refused_not_ready(cell, q=one_joint(1, 2, 30.0), ms=1000)
        assert "finger 1 (index) q2 (channel 15)" in message and "home" in message and "nothing was sent" in message
        assert "channel 14" not in message  # only the servos the move involves
        await refused_not_ready(cell, q=one_joint(5, 1, 10.0))  # the default duration is a time too
        await refused_not_ready(cell, q=one_joint(5, 1, 10.0), ms=0, start_at=time.time() + 0.5)  # so is a start time
        message = await refused_not_ready(cell, pw={28: 1500})
        assert "finger 5 (thumb) q4 (channel 28)" in message
        assert cell.move_lines() == []

        # Without a time the move is what it says: the servo jumps, and has a position from then on.
        await cell.client.hand.move_pulses({15: 1300}, ms=0)
        state = await cell.client.hand.get_state()
        assert 15 not in state.unpositioned and len(state.unpositioned) == len(ALL) - 1
        await cell.client.hand.move(one_joint(1, 2, 10.0), ms=200)  # involves positioned servos only
        assert cell.sim.model.last_move_duration_s == pytest.approx(0.2)


async def test_home_positions_every_servo_then_a_timed_move_takes_its_time(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint, initial_pulse=None) as cell:
        hand = cell.client.hand
        states = await listen(cell)
        mark = len(states.seen)
        reply = await hand.home()
        assert reply.channels == ALL and sorted(servo.channel for servo in reply.positioned) == ALL
        assert [(servo.finger, servo.joint) for servo in reply.positioned] == [(j.finger, j.joint) for j in CAL.joints]
        np.testing.assert_array_equal(reply.q, CAL.home_deg)
        assert reply.ms > 0
        (line,) = cell.move_lines()
        assert b"T" not in line  # one group move, without a time
        assert any(s["moving"] for s in states.seen[mark:])  # published before the reply
        await hand.wait_stop(timeout_s=10)
        state = await hand.get_state()
        assert not state.moving and state.unpositioned == [] and state.unpositioned_joints == []
        assert cell.sim.pulses() == CAL.check_joints(CAL.home_deg).pulses
        np.testing.assert_allclose(state.q, CAL.home_deg, atol=1e-9)

        q = CAL.home_deg.copy()
        q[1, :4] = 45.0  # the four fingers' q2
        mark = len(states.seen)
        await hand.move(q, ms=1000)
        assert cell.sim.model.last_move_duration_s == pytest.approx(1.0)  # the board honoured the time
        await hand.wait_stop(timeout_s=10)
        began = await states.wait_for(lambda s: s in states.seen[mark:] and s["moving"])
        ended = await states.wait_for(lambda s: s in states.seen[mark:] and not s["moving"] and s["t"] > began["t"])
        assert ended["t"] - began["t"] > 0.5  # moving for about the asked second (loosely)


async def test_home_is_refused_busy_while_the_hand_moves(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:  # a board whose servos hold 1500 us
        assert (await cell.client.hand.get_state()).unpositioned == []
        await cell.client.hand.move(one_joint(2, 2, 60.0), ms=2000)
        with pytest.raises(Refused) as error:
            await cell.client.hand.home()
        assert error.value.code == "busy"
        reply = await cell.client.hand.home(mode="now")
        assert reply.positioned == []  # every servo had a position already
        await cell.client.hand.wait_stop(timeout_s=10)
        assert cell.sim.pulses() == CAL.check_joints(CAL.home_deg).pulses


async def wait_link(cell: HandCell, up: bool) -> None:
    async with asyncio.timeout(15):
        while cell.server.link.connected != up:
            await asyncio.sleep(0.02)


async def test_a_reconnect_after_a_power_cycle_leaves_every_servo_unpositioned_again(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint, initial_pulse=None) as cell:
        hand = cell.client.hand
        await hand.home()
        await hand.wait_stop(timeout_s=10)

        # Unplugged: nothing is known meanwhile. Plugged back into a board that kept its power:
        # QP reads the positions again.
        await cell.sim.stop()
        await wait_link(cell, up=False)
        assert (await hand.get_state()).unpositioned == ALL
        await cell.sim.start()
        await wait_link(cell, up=True)
        assert (await hand.get_state()).unpositioned == []

        # Unplugged, power-cycled, plugged back: every servo reads 0 again.
        await cell.sim.stop()
        await wait_link(cell, up=False)
        cell.power_cycle()
        await cell.sim.start()
        await wait_link(cell, up=True)
        assert (await hand.get_state()).unpositioned == ALL
        await refused_not_ready(cell, q=CAL.home_deg, ms=500)


async def test_a_board_power_cycled_under_a_live_connection_is_seen_at_the_next_poll(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        states = await listen(cell)
        assert (await cell.client.hand.get_state()).unpositioned == []
        cell.power_cycle()
        state = await states.wait_for(lambda s: s["unpositioned"] == ALL)
        assert {servo["channel"] for servo in state["unpositioned_joints"]} == set(ALL)
        await refused_not_ready(cell, q=one_joint(3, 3, 20.0), ms=300)
        await cell.client.hand.home()
        await states.wait_for(lambda s: s["unpositioned"] == [] and not s["moving"])
