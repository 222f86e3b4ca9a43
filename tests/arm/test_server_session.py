"""The toolbox's typical session against the CR1 simulator over a real pty, through real
Zenoh: from the async client, from the blocking client and from the CLI."""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from armhand.client import BlockingCell
from armhand.kinematics import MotionParams, default_rv2a, matrix_to_xyzabc, plan_mov
from tests.fixtures.arm_cell import PREFIX, READY_Q, arm_cell
from tests.fixtures.cli_in_process import CliResult, run_cli

pytestmark = pytest.mark.timeout(90)

ROBOT = default_rv2a()
TOOL = [0.0, 0.0, 120.0, 0.0, 0.0, 0.0]
SIDE_MM = 40.0


def fk_pose(q, tool=TOOL) -> np.ndarray:
    T, _ = ROBOT.fk(np.asarray(q, dtype=float), tool=np.array(tool))
    return matrix_to_xyzabc(T)


def square(p0: list[float]) -> list[list[float]]:
    x, y = p0[0], p0[1]
    corners = [(x + SIDE_MM, y), (x + SIDE_MM, y + SIDE_MM), (x, y + SIDE_MM), (x, y)]
    return [[cx, cy, *p0[2:]] for cx, cy in corners]


def circle(p0: list[float], r: float = 25.0) -> list[list[float]]:
    """Three poses on a circle of radius r in the horizontal plane, starting at p0."""
    x, y = p0[0], p0[1]
    return [[x, y, *p0[2:]], [x + r, y + r, *p0[2:]], [x + 2 * r, y, *p0[2:]]]


def assert_pose(actual, expected, mm: float = 0.02, deg: float = 0.02) -> None:
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    np.testing.assert_allclose(actual[:3], expected[:3], atol=mm)
    angle_error = (actual[3:] - expected[3:] + 180.0) % 360.0 - 180.0
    np.testing.assert_allclose(angle_error, 0.0, atol=deg)


async def test_toolbox_session_from_the_python_client_ends_where_fk_says(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        arm = cell.arm
        assert (await arm.cntl(True))["control"] is True
        await arm.servo(True)
        await arm.jovrd(100)
        reply = await arm.mvj(READY_Q)  # off the start's wrist singularity
        predicted = plan_mov([0, 0, 90, 0, 0, 0], READY_Q, MotionParams(), robot=ROBOT).duration
        assert reply["predicted_s"] == pytest.approx(predicted, abs=1e-3)
        done = await arm.wait_stop(timeout_s=10)
        # Real timing: the simulator ran the move for the model's time, and the server saw
        # it end no earlier (to within half a poll cycle, the end's resolution).
        assert cell.sim.controller.motions[-1].planned_duration == pytest.approx(predicted, abs=1e-6)
        assert done["duration_s"] >= predicted - 0.15
        assert done["q"] == pytest.approx(READY_Q, abs=0.01)

        await arm.tool(TOOL)
        await arm.base("P_NBASE")
        p0 = (await arm.set_position("P0", current=True))["pose"]
        assert_pose(p0, fk_pose(READY_Q))
        for corner in square(p0):
            await arm.mvs(corner, mode="wait")
        await arm.wait_stop(timeout_s=10)
        assert_pose((await arm.get_position())["pose"], p0)
        await arm.mvc(*circle(p0), mode="wait")
        await arm.wait_stop(timeout_s=10)
        assert_pose((await arm.get_position())["pose"], p0, mm=0.05)  # a full circle ends where it began
        await arm.mov([p0[0] + 30, p0[1] - 30, p0[2] + 20, *p0[3:]], flag=7)
        await arm.mov("P0", mode="wait")
        await arm.wait_stop(timeout_s=10)
        await arm.servo(False)
        await arm.cntl(False)

        sim = cell.sim.snapshot()
        assert not sim.servo and not sim.control
        np.testing.assert_allclose(sim.q, READY_Q, atol=1e-6)  # MOV P0 came back exactly
        assert_pose(sim.pose, p0, mm=1e-3, deg=1e-3)
        assert_pose(fk_pose(sim.q), p0)
        state = await arm.state()
        assert state["connected"] and not state["moving"] and not state["servo"] and not state["control"]
        assert state["tool"] == TOOL
        assert_pose(state["pose"], p0)
        assert state["flag"] == 7
        lines = cell.command_lines_since(0)
        assert "1;1;EXECTOOL PAH1" in lines and "1;1;EXECBASE P_NBASE" in lines and "1;1;EXECP0=P_CURR" in lines
        assert sum(line.startswith("1;1;EXECMVS PAH1") for line in lines) == 4
        assert "1;1;EXECMVC PAH1,PAH2,PAH3" in lines and "1;1;EXECMOV P0" in lines
        assert len(cell.events_of("done")) == 8  # mvj, 4 mvs, mvc, mov, mov
        assert all(e["data"]["predicted_s"] is not None for e in cell.events_of("done"))


async def test_state_is_published_with_pose_from_fk_of_the_joints(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        await cell.arm.tool(TOOL)
        await cell.arm.ovrd(80)
        await cell.arm.accel(200, 150)
        await cell.arm.spd(500)
        states: list[dict] = []
        five = asyncio.Event()  # states keep coming (~6.9 a second at 9600 8E2): wait for five

        def on_state(message: dict) -> None:  # on the loop
            states.append(message)
            if len(states) >= 5:
                five.set()

        subscription = cell.arm.subscribe(on_state)
        async with asyncio.timeout(30):  # against a hang only
            await five.wait()
        subscription.undeclare()
        last = states[-1]
        assert last["connected"] and last["servo"] and last["control"] and not last["moving"]
        assert last["q"] == pytest.approx(READY_Q, abs=0.01)
        assert_pose(last["pose"], fk_pose(last["q"]), mm=1e-6, deg=1e-6)
        assert (last["ovrd"], last["jovrd"], last["spd"], last["accel"]) == (80, 100, 500.0, [200, 150])
        assert last["tool"] == TOOL and last["alarm"] is None
        assert [s["seq"] for s in states] == sorted(s["seq"] for s in states)
        sim = cell.sim.snapshot()
        assert sim.params.ovrd == 80 and sim.params.spd == 500 and (sim.params.acc, sim.params.dec) == (200, 150)


async def test_blocking_client_twin(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:

        def session() -> tuple[dict, dict, list[float]]:
            with BlockingCell(prefix=PREFIX, connect=[cell.endpoint], multicast_scouting=False) as blocking:
                blocking.arm.cntl(True)
                blocking.arm.servo(True)
                blocking.arm.set_joints("J1", [10, 30, 100, 0, 45, 0])
                blocking.arm.mvj("J1")
                stopped = blocking.arm.wait_stop(timeout_s=10)
                return stopped, blocking.arm.state(), blocking.arm.get_joints()

        stopped, state, q = await asyncio.to_thread(session)
        assert stopped["stopped"] and q == pytest.approx([10, 30, 100, 0, 45, 0], abs=0.01)
        assert state["connected"]
        assert cell.command_lines_since(0)[-2:] == ["1;1;EXECJ1=(10.000,30.000,100.000,0.000,45.000,0.000)",
                                                    "1;1;EXECMOV J1"]


CLI = [sys.executable, "-m", "armhand.client.cli.main", "arm"]


@pytest.mark.long  # tens of seconds alone: started early (tests/conftest.py)
@pytest.mark.timeout(120)
async def test_toolbox_session_through_the_cli(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        flags = ["--prefix", PREFIX, "--connect", cell.endpoint, "--no-multicast-scouting"]

        async def armhand_process(*args: str) -> subprocess.CompletedProcess:
            return await asyncio.to_thread(subprocess.run, [*CLI, *args, *flags], capture_output=True,
                                           text=True, timeout=60)

        async def armhand(*args: str) -> CliResult:
            return await run_cli("arm", *args, *flags)

        async def ok(*args: str, process: bool = False) -> str:
            result = await (armhand_process if process else armhand)(*args)
            assert result.returncode == 0, (args, result.stdout, result.stderr)
            return result.stdout

        # One real process for the first command, the exit statuses and the last; the rest run
        # the same main() in this process (a process start costs more than most commands).
        await ok("cntl", "on", process=True)
        await ok("servo", "on")
        assert "accepted: predicted" in await ok("mvj", *map(str, READY_Q))
        assert "stopped" in await ok("wait-stop")
        await ok("tool", "0", "0", "120", "0", "0", "0")
        await ok("base", "P_NBASE")
        await ok("set-position", "P0", "--current")
        p0 = [float(v) for v in fk_pose(READY_Q)]
        for i, corner in enumerate(square(p0)):
            await ok("set-position", f"P{i + 1}", *map(str, corner), "--flag", "7")
            await ok("mvs", f"P{i + 1}", "--mode", "wait")
        arc = circle(p0)
        await ok("mvc", *(",".join(map(str, pose)) for pose in arc), "--mode", "wait")
        await ok("mov", "P0", "--mode", "wait")
        await ok("wait-stop")
        position = await ok("get-position")
        assert "FL1 = 7 (RAN)" in position
        joints = await ok("get-joints", "--json")
        assert '"q"' in joints
        for run in (armhand_process, armhand):
            refused = await run("mvj", "0", "30", "200", "0", "45", "0")
            assert refused.returncode == 1, refused
            assert "refused (out_of_range): " in refused.stderr and "J3 = 200" in refused.stderr
        bad = await armhand_process("mov", "1", "2", "3")
        assert bad.returncode == 2 and "6 numbers" in bad.stderr
        assert "name = P9" in await ok("set-position", "P9", "300", "-100", "400", "-180", "0", "180")  # negatives
        await ok("servo", "off")
        await ok("cntl", "off")
        state = await ok("state", process=True)
        assert "[connected]" in state and "FL1 = 7 (RAN)" in state

        sim = cell.sim.snapshot()
        np.testing.assert_allclose(sim.q, READY_Q, atol=1e-6)
        assert_pose(sim.pose, p0, mm=0.01)  # P0 came from P_CURR on the controller: exact
        assert not sim.servo and not sim.control
        lines = cell.command_lines_since(0)
        assert sum(line.startswith("1;1;EXECMVS P") for line in lines) == 4
        assert "1;1;EXECMVC PAH1,PAH2,PAH3" in lines


@pytest.mark.long  # tens of seconds alone: started early (tests/conftest.py)
async def test_armhand_serve_arm_as_a_process_with_settings_from_config(tmp_path, zenoh_endpoint):
    from armhand.arm.simulator import CR1Simulator
    from armhand.client import Cell

    port = tmp_path / "cr1"
    config = tmp_path / "cell.toml"
    config.write_text(f'[arm]\nport = "{port}"\nbaud = 9600\nframing = "8E2"\n')
    async with CR1Simulator(link_path=port, initial_q=READY_Q) as sim:
        server = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "armhand.client.cli.main", "serve", "arm", "--config", str(config),
            "--prefix", PREFIX, "--listen", zenoh_endpoint, "--no-multicast-scouting", "--log-level", "warning",
            stderr=asyncio.subprocess.PIPE, start_new_session=True)  # its own group, ended whole below
        client = await Cell.open(prefix=PREFIX, connect=[zenoh_endpoint], multicast_scouting=False)
        try:
            async with asyncio.timeout(60):  # the process loads its kinematics kernels first
                while True:
                    try:
                        if (await client.arm.state(timeout=0.5))["connected"]:
                            break
                    except TimeoutError:
                        pass
                    await asyncio.sleep(0.05)
            assert (await client.arm.cntl(True))["control"] is True
            assert sim.snapshot().control
            assert (await client.arm.get_joints()) == pytest.approx(READY_Q, abs=0.01)
        finally:
            client.close()
            with contextlib.suppress(ProcessLookupError):
                os.killpg(server.pid, signal.SIGTERM)
            _, stderr = await server.communicate()
        assert server.returncode == 0, stderr.decode()


def test_cli_without_an_arm_server_says_so():
    result = subprocess.run([*CLI, "get-state", "--prefix", "nobody-here", "--no-multicast-scouting"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 3 and "no arm service" in result.stderr
