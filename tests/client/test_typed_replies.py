"""Every op of the arm and the hand, sent by the client to its server on a simulator over a
real pty, answers with the reply struct its command names. The ops that take no argument
are sent through the generic op methods of a bare DeviceClient, so an op added to the
contract is covered here without a line of client code."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest

from armhand.client.device import DeviceClient
from armhand.hand.calibration_file import default_calibration
from armhand.schemas.arm import ARM, MoveReply, PositionReply
from armhand.schemas.common import Command, Reply
from armhand.schemas.device import DeviceCommands
from armhand.schemas.hand import HAND, HandMoveReply
from tests.fixtures.arm_cell import READY_Q, arm_cell
from tests.fixtures.hand_cell import hand_cell

pytestmark = pytest.mark.timeout(180)


def takes_no_argument(kind: type[Command]) -> bool:
    return not any(f.required for f in msgspec.structs.fields(kind))


class Checked:
    """Sends through `client` and checks each reply against its op's reply struct."""

    def __init__(self, client: DeviceClient, commands: DeviceCommands) -> None:
        self.client, self.commands, self.seen = client, commands, set()

    def check(self, op: str, reply: Reply) -> Reply:
        assert type(reply) is self.commands.by_op[op].reply, f"{op} answered with a {type(reply).__name__}"
        self.seen.add(op)
        return reply

    async def __call__(self, op: str, **fields) -> Reply:
        return self.check(op, await self.client.command(op, **fields))

    async def lease_round(self, cell_client, holder: str) -> None:
        """acquire and release, with the liveliness token the servers look for first."""
        node = cell_client.node
        token = node.declare_token(node.keys.lease(holder))
        try:
            assert (await self("acquire", client=holder)).holder == holder
            assert (await self("release", client=holder)).holder is None
        finally:
            token.undeclare()

    async def every_op_without_arguments(self) -> None:
        """Through a DeviceClient with no friendly methods: each op is reached by name."""
        generic = DeviceClient(self.client._c, self.commands)
        for kind in self.commands.commands:
            if takes_no_argument(kind):
                op = kind.op_name()
                self.check(op, await getattr(generic, op)())

    def assert_all_seen(self) -> None:
        assert set(self.commands.ops) - self.seen == set()


@pytest.mark.long  # tens of seconds alone: started early (tests/conftest.py)
async def test_every_arm_op_answers_with_its_reply_struct(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        ask = Checked(cell.arm, ARM)
        ask.check("cntl", await cell.arm.cntl(True))  # the friendly methods return them too
        await ask("servo", on=True)
        await ask("ovrd", value=100)
        await ask("jovrd", value=100)
        await ask("spd", value=200.0)
        await ask("accel", acc=100, dec=100)
        assert isinstance(await ask("mvj", target=np.array(READY_Q)), MoveReply)  # numpy arrays welcome
        await cell.arm.wait_stop(timeout_s=10)
        await ask("tool", target=[0.0] * 6)
        await ask("base", target="P_NBASE")
        p0 = (await ask("set_position", name="P0", current=True)).pose
        await ask("set_joints", name="J0", current=True)
        x, y, z, *orientation = p0
        await ask("set_position", name="P1", target=[x + 20, y, z, *orientation])
        await ask("set_position", name="P2", target=[x + 40, y + 20, z, *orientation])
        await ask("set_position", name="P3", target=[x + 60, y, z, *orientation])
        await ask("set_position", name="PC", target=[x + 40, y, z, *orientation])
        moves = [
            ("mov", {"target": "P1"}), ("mvs", {"target": [x, y, z - 20, *orientation], "flag": 7}),
            ("mov", {"target": "P1"}),
            ("mvr", {"targets": ["P1", "P2", "P3"]}), ("mov", {"target": "P1"}),
            ("mvr2", {"targets": ["P1", "P2", "P3"]}), ("mov", {"target": "P1"}),
            ("mvr3", {"targets": ["P1", "PC", "P2"]}), ("mov", {"target": "P0"}),
            ("mvc", {"targets": [p0, [x + 20, y + 20, z, *orientation], [x + 40, y, z, *orientation]]}),
            ("mvt", {"target": [0.0, 0.0, 10.0, 0.0, 0.0, 0.0], "straight": True}),
        ]  # fmt: skip
        for op, fields in moves:
            await ask(op, mode="wait", **fields)
            await cell.arm.wait_stop(timeout_s=10)
        await ask.lease_round(cell.client, "typed-replies")
        await ask.every_op_without_arguments()
        assert isinstance(await cell.arm.get_position(), PositionReply)
        ask.assert_all_seen()


async def test_every_hand_op_answers_with_its_reply_struct(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        ask = Checked(hand, HAND)
        calibration = default_calibration()
        q = calibration.usable_lo + 0.3 * (calibration.usable_hi - calibration.usable_lo)
        q[0, :4] = 0.0
        q[2, 2] = np.nan  # leave the ring finger's q3 where it is
        assert isinstance(await ask("move", q=q.tolist(), ms=200), HandMoveReply)
        await hand.wait_stop(timeout_s=5)
        ask.check("move", await hand.move(q, ms=100))  # numpy, NaN and all
        await hand.wait_stop(timeout_s=5)
        await ask("move_pulses", pw={"15": 1500}, ms=100)
        await hand.wait_stop(timeout_s=5)  # `home` (no argument) below is a move: refused busy while one runs
        await ask.lease_round(cell.client, "typed-replies")
        await ask.every_op_without_arguments()
        state = await hand.get_state()
        assert state.connected and np.asarray(state.q).shape == (4, 5)
        ask.assert_all_seen()
