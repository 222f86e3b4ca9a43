"""`armhand arm ...` and `armhand hand ...` against the servers on their simulators (real ptys,
loopback Zenoh): replies printed by their type, --json, `state`, and the exit codes. The first
command, the exit statuses and `state` run as processes; the rest run the same main() in this
process (tests/fixtures/cli_in_process.py), a process start costing more than most commands."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys

import pytest

from tests.fixtures.arm_cell import PREFIX as ARM_PREFIX
from tests.fixtures.arm_cell import READY_Q, arm_cell
from tests.fixtures.cli_in_process import run_cli
from tests.fixtures.hand_cell import PREFIX as HAND_PREFIX
from tests.fixtures.hand_cell import hand_cell

CLI = [sys.executable, "-m", "armhand.client.cli.main"]


def runner(device: str, prefix: str, endpoint: str):
    flags = ["--prefix", prefix, "--connect", endpoint, "--no-multicast-scouting"]

    async def armhand(*args: str) -> subprocess.CompletedProcess:
        return await asyncio.to_thread(subprocess.run, [*CLI, device, *args, *flags], capture_output=True,
                                       text=True, timeout=60)

    async def ok(*args: str, process: bool = False) -> str:
        result = await armhand(*args) if process else await run_cli(device, *args, *flags)
        assert result.returncode == 0, (args, result.stdout, result.stderr)
        return result.stdout

    return armhand, ok


@pytest.mark.timeout(120)
async def test_arm_replies_by_type_json_and_state(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        armhand, ok = runner("arm", ARM_PREFIX, cell.endpoint)
        assert "control = True" in await ok("cntl", "on", process=True)
        await ok("servo", "on")
        assert "accepted: predicted" in await ok("mvj", *map(str, READY_Q))
        assert "stopped" in await ok("wait-stop", "--timeout", "30")
        assert "name = P1" in await ok("set-position", "p1", "--current")
        assert "accel = [60, 70]" in await ok("accel", "60", "70")
        position = await ok("get-position")
        assert "FL1 = " in position and "T =" in position
        assert "servo on, stopped, control on" in await ok("get-state", "--timeout", "5")
        joints = json.loads(await ok("--json", "get-joints"))
        assert joints["ok"] and joints["q"] == pytest.approx(READY_Q, abs=0.01)
        assert json.loads(await ok("get-flag", "--json"))["flag"] in range(8)
        state = await ok("state", process=True)
        assert "[connected control servo]" in state and "accel = [60, 70]" in state
        assert json.loads(await ok("state", "--json"))["connected"]

        refused = await armhand("mvj", "0", "30", "200", "0", "45", "0")
        assert refused.returncode == 1 and "refused (out_of_range): " in refused.stderr
        bad = await armhand("ovrd", "500")
        assert bad.returncode == 2 and "500 is outside 1..100" in bad.stderr
        lines = cell.command_lines_since(0)
        assert lines.count("1;1;EXECACCEL 60,70") == 1 and "1;1;EXECP1=P_CURR" in lines  # p1 went out as P1


@pytest.mark.timeout(120)
async def test_hand_moves_pulses_and_reads(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        armhand, ok = runner("hand", HAND_PREFIX, zenoh_endpoint)
        leave = ["nan"] * 20
        assert "accepted: 100 ms" in await ok("move", *leave[:6], "20", *leave[7:], "--ms", "100", process=True)
        assert "ok  moving = False" in await ok("wait-stop", "--timeout", "10")
        accepted = json.loads(await ok("pulses", "15=1500", "--ms", "100", "--json"))
        assert accepted == {"ok": True, "clamped": [], "ms": 100}
        await ok("wait-stop")
        assert cell.sim.pulse(15) == 1500
        state = await ok("get-state")
        assert "connected=True moving=False" in state and "q (rows q1..q4" in state and "15=1500" in state
        assert "ok  was_moving = False" in await ok("stop")
        assert "hi (rows q1..q4" in await ok("limits")
        assert "[connected]" in await ok("state", process=True)

        bad = await armhand("move", "1", "2")
        assert bad.returncode == 2 and "expected 20 numbers" in bad.stderr


def test_no_server_exits_3():
    for device in ("arm", "hand"):
        result = subprocess.run([*CLI, device, "get-state", "--prefix", "armhand-nobody-here",
                                 "--no-multicast-scouting"], capture_output=True, text=True, timeout=60)
        assert result.returncode == 3 and f"no {device} service answers" in result.stderr
