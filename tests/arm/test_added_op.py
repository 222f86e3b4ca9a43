"""The op of docs/adding-an-op.md (`get_alarm`) end to end: a schema struct, the protocol
command, one server method and the simulator's answer were all it took. The client's
generic op access and the derived CLI serve it without an edit of their own."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys

import pytest

from armhand.schemas import arm as msg
from tests.fixtures.arm_cell import PREFIX, arm_cell

pytestmark = pytest.mark.timeout(120)

CLI = [sys.executable, "-m", "armhand.client.cli.main", "arm"]
COLLISION = 1010  # the simulator's alarm switch raises this by default


async def test_get_alarm_through_the_client_and_the_cli(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        flags = ["--prefix", PREFIX, "--connect", cell.endpoint, "--no-multicast-scouting"]

        async def cli(*args: str) -> subprocess.CompletedProcess:
            return await asyncio.to_thread(subprocess.run, [*CLI, *args, *flags], capture_output=True,
                                           text=True, timeout=60)

        reply = await cell.arm.get_alarm()
        assert isinstance(reply, msg.AlarmReply) and reply.alarm is None

        await cell.sim.inject("alarm")
        await cell.wait_event("alarm")  # the poller has seen it (and asked ERROR, ERRORMES once)
        mark = cell.mark()
        reply = await cell.arm.get_alarm()
        assert isinstance(reply, msg.AlarmReply)
        assert reply.alarm == msg.Alarm(no=COLLISION, message="Collision detected", level=1)
        asked = [line.text.split(";", 2)[-1] for line in list(cell.sim.received)[mark:]]
        assert asked.count("ERROR") == 1  # the op asked the controller itself (its text is known by now)

        shown = await cli("get-alarm", "--json")
        assert shown.returncode == 0, (shown.stdout, shown.stderr)
        assert json.loads(shown.stdout)["alarm"] == {"no": COLLISION, "message": "Collision detected", "level": 1}
        plain = await cli("get-alarm")
        assert plain.returncode == 0 and str(COLLISION) in plain.stdout, (plain.stdout, plain.stderr)
        assert "get-alarm" in (await cli("--help")).stdout

        await cell.arm.reset()
        assert (await cell.arm.get_alarm()).alarm is None
        assert json.loads((await cli("get-alarm", "--json")).stdout)["alarm"] is None
