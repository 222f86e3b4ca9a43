"""Alarms and reset, the serial link going away and coming back, a port with nothing
behind it, and the remaining ops (frames, relative moves, arcs, queries)."""

from __future__ import annotations

import asyncio
import os

import numpy as np
import pytest

from armhand.arm.server import ArmServer
from armhand.arm.simulator.variables import PoseValue
from armhand.client import Cell, Refused
from armhand.kinematics import default_rv2a, matrix_to_xyzabc, xyzabc_to_matrix
from armhand.runtime import Node
from armhand.schemas import KeySpace
from tests.fixtures.arm_cell import PREFIX, READY_Q, arm_cell
from tests.fixtures.zenoh_helpers import listen_config

pytestmark = pytest.mark.timeout(60)

ROBOT = default_rv2a()


async def refused(call) -> Refused:
    with pytest.raises(Refused) as error:
        await call
    return error.value


async def test_alarm_is_reported_and_reset(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        arm = cell.arm
        await arm.set_position("P5", [450.0, 0.0, 400.0, 180.0, 0.0, 180.0])
        # Someone at the teaching pendant changes P5 behind the server's back: the
        # server's check passes, the controller raises an alarm.
        cell.sim.controller.variables.positions["P5"] = PoseValue((0.0, 0.0, 2000.0, 0.0, 0.0, 0.0))
        error = await refused(arm.mov("P5"))
        assert (
            error.code == "device_error" and "4220" in error.message and "out of the operating range" in error.message
        )
        alarm_event = await cell.wait_event("alarm")
        assert alarm_event["data"]["no"] == 4220
        state = await arm.state()
        async with asyncio.timeout(5):
            while state["alarm"] is None or not state["alarm"]["message"]:
                await asyncio.sleep(0.05)
                state = await arm.state()
        assert state["alarm"]["no"] == 4220 and "operating range" in state["alarm"]["message"]

        error = await refused(arm.mvj([10, 30, 100, 0, 45, 0]))
        assert error.code == "not_ready" and "5600" in error.message and "reset" in error.message
        assert "4220" in error.message  # names the pending alarm
        assert (await arm.reset())["cleared"] == 4220
        assert cell.sim.snapshot().alarm is None
        await asyncio.sleep(0.4)
        assert (await arm.state())["alarm"] is None
        assert cell.events_of("alarm_reset")
        await arm.mvj([10, 30, 100, 0, 45, 0])
        await arm.wait_stop(timeout_s=5)
        assert cell.sim.snapshot().q == pytest.approx([10, 30, 100, 0, 45, 0], abs=1e-6)


async def test_unplug_mid_move_reports_refuses_and_reconnects(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready(jovrd=20)
        arm = cell.arm
        target = [60.0, 30.0, 100.0, 0.0, 45.0, 0.0]
        await arm.mvj(target)  # about 2 s
        await asyncio.sleep(0.3)
        await cell.sim.stop()  # the cable is pulled mid-move
        async with asyncio.timeout(5):
            while cell.server.line.connected:
                await asyncio.sleep(0.02)
        await asyncio.sleep(0.1)
        state = await arm.state()
        assert state["connected"] is False
        error = await refused(arm.mvj(READY_Q, mode="now"))
        assert error.code == "not_ready" and "not connected" in error.message
        error = await refused(arm.get_joints())
        assert error.code == "not_ready"
        assert cell.events_of("disconnected")
        lost = [e for e in cell.events_of("error") if "link went away" in e["message"]]
        assert lost and lost[0]["op"] == "mvj"

        await cell.sim.start()  # plugged back in: a new pty behind the same link path
        await cell.wait_connected(timeout=10)
        await arm.wait_stop(timeout_s=10)  # the controller finished the move meanwhile (or still runs it)
        assert (await arm.get_joints()) == pytest.approx(target, abs=0.01)
        await arm.mvj(READY_Q)
        await arm.wait_stop(timeout_s=10)
        assert cell.sim.snapshot().q == pytest.approx(READY_Q, abs=1e-6)
        assert cell.events_of("connected")  # the reconnection (the first came before we subscribed)


async def test_a_port_with_nothing_behind_it_is_not_connected(tmp_path, zenoh_endpoint):
    master, slave = os.openpty()  # a line that never answers
    port = tmp_path / "silent"
    port.symlink_to(os.ttyname(slave))
    node = await Node.open(listen_config(zenoh_endpoint), KeySpace(PREFIX), "arm")
    server = ArmServer(node, str(port), answer_margin_s=0.1)
    stop = asyncio.Event()
    task = asyncio.create_task(server.run(stop))
    client = await Cell.open(prefix=PREFIX, connect=[zenoh_endpoint], multicast_scouting=False)
    try:
        await asyncio.sleep(1.5)  # several handshakes time out meanwhile
        assert not server.line.connected
        assert "no" in server.line.reason or "within" in server.line.reason
        error = await refused(client.arm.cntl(True))
        assert error.code == "not_ready" and "not connected" in error.message
        assert (await client.arm.state())["connected"] is False
    finally:
        client.close()
        stop.set()
        await task
        node.close()
        os.close(master)
        os.close(slave)


async def test_frames_relative_moves_arcs_and_queries(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        arm = cell.arm
        tool = np.eye(4)
        tool[2, 3] = 100.0
        await arm.tool(tool)  # a 4x4
        assert cell.sim.snapshot().tool == pytest.approx((0, 0, 100, 0, 0, 0))
        await arm.base([0.0, 0.0, 50.0, 0.0, 0.0, 0.0])
        await asyncio.sleep(0.3)  # the state published after the command reaches the client
        assert (await arm.state())["base"] == [0.0, 0.0, 50.0, 0.0, 0.0, 0.0]
        await arm.base(np.zeros(6))  # zeros reset
        assert cell.command_lines_since(0)[-1] == "1;1;EXECBASE P_NBASE"
        assert await arm.get_flag() == 7
        await arm.set_joints("J0", current=True)
        assert cell.command_lines_since(0)[-1] == "1;1;EXECJ0=J_CURR"

        start = (await arm.get_position())["pose"]
        await arm.mvt([0.0, 0.0, 30.0, 0.0, 0.0, 0.0], straight=True)  # 30 mm along the tool's z
        await arm.wait_stop(timeout_s=5)
        moved = (await arm.get_position())["pose"]
        expected = matrix_to_xyzabc(xyzabc_to_matrix(start) @ xyzabc_to_matrix([0, 0, 30, 0, 0, 0]))
        np.testing.assert_allclose(moved[:3], expected[:3], atol=0.02)
        assert cell.command_lines_since(0)[-1] == "1;1;EXECMVS P_CURR*PAH1"
        await arm.mvt([0.0, 0.0, -30.0, 0.0, 0.0, 0.0])  # joint-interpolated back
        await arm.wait_stop(timeout_s=5)
        np.testing.assert_allclose((await arm.get_position())["pose"][:3], start[:3], atol=0.02)

        x, y, z = start[:3]
        orientation = start[3:]
        await arm.set_position("P1", [x, y, z, *orientation])
        await arm.set_position("P2", [x + 20, y + 20, z, *orientation])
        await arm.set_position("P3", [x + 40, y, z, *orientation])
        for op in ("mvr", "mvr2"):
            await arm.command(op, targets=["P1", "P2", "P3"], mode="wait")
            await arm.wait_stop(timeout_s=5)
            np.testing.assert_allclose((await arm.get_position())["pose"][:3], [x + 40, y, z], atol=0.05)
            await arm.mov("P1")
            await arm.wait_stop(timeout_s=5)
        await arm.set_position("PC", [x + 20, y, z, *orientation])
        await arm.mvr3("P1", "PC", "P2")  # PC the centre: a quarter circle from P1 to P2
        await arm.wait_stop(timeout_s=5)
        np.testing.assert_allclose((await arm.get_position())["pose"][:3], [x + 20, y + 20, z], atol=0.05)
        lines = cell.command_lines_since(0)
        for line in ("1;1;EXECMVR P1,P2,P3", "1;1;EXECMVR2 P1,P2,P3", "1;1;EXECMVR3 P1,PC,P2"):
            assert line in lines
        await arm.set_position("P9", [0.0, 0.0, -20.0, 0.0, 0.0, 0.0])
        await arm.mov("P1*P9")  # P9 seen from P1: 20 mm back along P1's tool z
        await arm.wait_stop(timeout_s=10)
        expected = matrix_to_xyzabc(xyzabc_to_matrix(start) @ xyzabc_to_matrix([0, 0, -20, 0, 0, 0]))
        np.testing.assert_allclose((await arm.get_position())["pose"][:3], expected[:3], atol=0.02)
        assert cell.command_lines_since(0)[-1] == "1;1;EXECMOV P1*P9"
        await arm.accel(300)
        await asyncio.sleep(0.3)
        assert (await arm.state())["accel"] == [300, 300]
