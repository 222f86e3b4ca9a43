"""Hostile commands against the arm server and its CR1 simulator over a real pty, through a
real Zenoh session: exactly one reply, a known code and never `internal`,
the server still answers afterwards, and a command the server itself refuses (bad_request,
out_of_range, unreachable, forbidden: checked before the wire) puts no line on the serial
link. Controller refusals (busy, not_ready, device_error) did go to the controller: that
is how the server learns them.

Modest example counts by default; ARMHAND_HOSTILE_EXAMPLES=10000 scales them up."""

from __future__ import annotations

import time

import pytest
from hypothesis import given

from armhand.schemas import KeySpace
from tests.fixtures import arm_cell as arm_cell_module
from tests.fixtures.zenoh_helpers import free_port
from tests.hostile.hostile_payloads import UNIONS, pack, payloads
from tests.hostile.hostile_settings import TIMEOUT_S, hostile
from tests.hostile.hostile_zenoh import ask, check_one_reply, served

pytestmark = pytest.mark.timeout(TIMEOUT_S)

ARM_KEYS = KeySpace(arm_cell_module.PREFIX)
ARM_KIND, ARM_OPS, ARM_VALID = UNIONS["arm"]
REFUSED_BEFORE_THE_WIRE = {"bad_request", "out_of_range", "unreachable", "forbidden"}


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    tmp = tmp_path_factory.mktemp("hostile-arm")
    with served(lambda: arm_cell_module.arm_cell(tmp, endpoint, speed_factor=20.0), endpoint,
                ARM_KEYS.arm_cmd, pack({"op": "get_flag"})) as served_cell:
        yield served_cell


def command_lines(cell) -> int:
    """Lines the controller received that the server's own polls did not send."""
    return len(cell.command_lines_since(0))


@hostile(200)
@given(payload=payloads(ARM_VALID))
def test_arm_hostile_commands_get_one_reply_and_server_refusals_send_nothing(arm, payload):
    cell, session = arm
    before = command_lines(cell)
    refusal = check_one_reply(ask(session, ARM_KEYS.arm_cmd, payload), payload)
    if refusal is None or refusal.code not in REFUSED_BEFORE_THE_WIRE:
        # Whatever it started ends here (stop is never refused for hostile reasons), so the
        # next example meets an arm at rest.
        check_one_reply(ask(session, ARM_KEYS.arm_cmd, pack({"op": "stop"})), b"stop")
        return
    time.sleep(0.005)
    assert command_lines(cell) == before, f"refused ({refusal.code}) yet a line was sent: {payload!r:.200}"


def test_arm_still_answers_after_the_storm(arm):
    cell, session = arm
    assert check_one_reply(ask(session, ARM_KEYS.arm_cmd, pack({"op": "get_joints"})), b"get_joints") is None
    assert cell.server.line.connected
