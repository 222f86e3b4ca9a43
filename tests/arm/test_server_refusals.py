"""Every refusal of the arm server: what it says, and that no byte reached the controller
where the server itself refused (the simulator's received lines show what arrived)."""

from __future__ import annotations

import asyncio
import math

import pytest

from armhand.client import Refused
from tests.fixtures.arm_cell import READY_Q, arm_cell

pytestmark = pytest.mark.timeout(60)

NAN = math.nan
FAR_AWAY = [0.0, 0.0, 2000.0, 180.0, 0.0, 180.0]


async def refused(call) -> Refused:
    with pytest.raises(Refused) as error:
        await call
    return error.value


async def test_server_refusals_send_no_byte(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        arm = cell.arm
        await arm.set_position("P1", [450.0, 0.0, 400.0, 180.0, 0.0, 180.0], flag=7)
        mark = cell.mark()

        error = await refused(arm.mvj([0, 30, 200, 0, 45, 0]))  # limits
        assert error.code == "out_of_range" and "J3 = 200 deg is outside 50..170 deg" in error.message
        error = await refused(arm.mvj([170, 30, 100, 0, 45, 250]))
        assert "J1 = 170" in error.message and "J6 = 250" in error.message

        error = await refused(arm.mov(FAR_AWAY))  # out of reach in every posture
        assert error.code == "unreachable" and "every posture" in error.message
        error = await refused(arm.mov([450.0, 0.0, 400.0, 180.0, 0.0, 180.0], flag=0))  # below: not reachable
        assert error.code == "unreachable" and "LBF (FL1=0)" in error.message and "RAN (FL1=7)" in error.message
        error = await refused(arm.mvs([450.0, 0.0, 400.0, 180.0, 0.0, 180.0], flag=6))  # MVS keeps the posture
        assert error.code == "unreachable" and "RAF (FL1=6)" in error.message and "mov" in error.message
        error = await refused(arm.mvs([-300.0, 300.0, 420.0, 180.0, 5.0, 180.0]))  # the line passes the column
        assert error.code == "unreachable" and "path leaves the workspace" in error.message
        error = await refused(
            arm.mvc([450, 0, 400, 180, 0, 180], [460, 0, 400, 180, 0, 180], [470, 0, 400, 180, 0, 180])
        )
        assert error.code == "bad_request" and "collinear" in error.message  # no circle through them

        error = await refused(arm.mov("P7"))  # names
        assert error.code == "bad_request" and "set_position" in error.message
        error = await refused(arm.mvj("J9"))
        assert error.code == "bad_request" and "set_joints" in error.message
        error = await refused(arm.mov("P1", flag=3))
        assert error.code == "bad_request" and "RAN (FL1=7)" in error.message
        error = await refused(arm.mov("X1"))
        assert error.code == "bad_request" and "position variable" in error.message
        error = await refused(arm.set_position("PAH1", [300, 0, 400, 180, 0, 180]))
        assert error.code == "bad_request" and "reserved" in error.message
        error = await refused(arm.set_position("P123456789", [300, 0, 400, 180, 0, 180]))
        assert error.code == "bad_request" and "MELFA variable name" in error.message  # 8 characters at most
        error = await refused(arm.mvt("P1*P1"))
        assert error.code == "bad_request"
        error = await refused(arm.tool("P8"))
        assert error.code == "bad_request" and "set_position" in error.message

        for call in (arm.mov([NAN, 0, 400, 180, 0, 180]), arm.mvj([0, 30, NAN, 0, 45, 0]),  # numbers
                     arm.set_joints("J1", [0, 30, math.inf, 0, 45, 0]), arm.spd(NAN), arm.ovrd(0),
                     arm.accel(500), arm.mov([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]]),
                     arm.command("mov", target=[1, 2, 3]), arm.command("teleport")):
            error = await refused(call)
            assert error.code == "bad_request", error.message
        error = await refused(arm.acquire("me"))  # no liveliness token P/lease/me
        assert error.code == "not_ready" and "lease/me" in error.message

        await asyncio.sleep(0.3)  # anything sent would have arrived by now
        assert cell.command_lines_since(mark) == []
        assert len(cell.events_of("refused")) >= 14  # those past the decoder (it answers the rest itself)


async def test_busy_now_and_wait(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready(jovrd=20)
        arm = cell.arm
        far = [60.0, 30.0, 100.0, 0.0, 45.0, 0.0]  # 60 deg of J1 at 30 deg/s: about 2 s
        predicted = (await arm.mvj(far))["predicted_s"]
        assert predicted > 1.5
        mark = cell.mark()
        error = await refused(arm.mvj(READY_Q))
        assert error.code == "busy" and "'now'" in error.message and "'wait'" in error.message
        await asyncio.sleep(0.2)
        assert cell.command_lines_since(mark) == []  # busy: refused before the wire

        await asyncio.sleep(0.4)
        back = [-10.0, 30.0, 100.0, 0.0, 45.0, 0.0]
        await arm.mvj(back, mode="now")  # STOP, wait for the stop, then move
        lines = cell.command_lines_since(mark)
        assert lines[0] == "1;1;STOP" and lines[-1] == "1;1;EXECMOV JAH1"
        stopped = await cell.wait_event("stopped")
        assert "now" in stopped["data"]["reason"]
        assert stopped["data"]["duration_s"] < predicted
        first = cell.sim.controller.motions[-2]
        assert first.stopped and first.ended_at - first.started_at < predicted
        await arm.wait_stop(timeout_s=10)
        assert cell.sim.snapshot().q == pytest.approx(back, abs=1e-6)

        await arm.jovrd(100)
        await arm.mvj(far)
        second = [20.0, 30.0, 100.0, 0.0, 45.0, 0.0]
        reply = await arm.mvj(second, mode="wait")  # answered once the first has ended
        assert cell.sim.controller.motions[-2].ended_at is not None
        assert not cell.sim.controller.motions[-2].stopped
        # Planned from where the first move ended: 40 deg of J1 at 150 deg/s.
        assert reply["predicted_s"] == pytest.approx(cell.sim.controller.motions[-1].planned_duration, abs=0.02)
        await arm.wait_stop(timeout_s=10)
        assert cell.sim.snapshot().q == pytest.approx(second, abs=1e-6)

        await arm.jovrd(20)
        await arm.mvj(READY_Q)
        queued = asyncio.create_task(arm.mvj(far, mode="wait"))
        await asyncio.sleep(0.3)
        await arm.stop()  # a STOP drops moves queued with 'wait'
        error = await refused(queued)
        assert error.code == "busy" and "stop" in error.message
        assert cell.command_lines_since(mark)[-1] == "1;1;STOP"
        await arm.wait_stop(timeout_s=10)

        await arm.mvj(far)
        error = await refused(arm.wait_stop(timeout_s=0.2))
        assert error.code == "timeout" and "still moving" in error.message
        await arm.stop()
        await arm.wait_stop(timeout_s=10)


async def test_controller_refusals_say_what_to_do(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint, initial_q=READY_Q) as cell:
        arm = cell.arm
        error = await refused(arm.mvj([10, 30, 100, 0, 45, 0]))  # no CNTL
        assert error.code == "not_ready" and "6020" in error.message and "cntl on" in error.message
        await arm.cntl(True)
        error = await refused(arm.mvj([10, 30, 100, 0, 45, 0]))  # servo off
        assert error.code == "not_ready" and "5630" in error.message and "servo on" in error.message
        await arm.servo(True)
        await arm.mvs([507.48, 20.0, 420.72, 180.0, 5.0, 180.0])  # off the singularity already
        await arm.wait_stop(timeout_s=5)
        errors = cell.events_of("error")
        assert [e["data"]["no"] for e in errors] == [6020, 5630]
        state = await arm.get_state()
        assert state.to_dict() == {"ok": True, "servo": True, "stopped": True, "control": True}


async def test_mvs_from_the_wrist_singularity_is_refused_before_the_wire(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:  # the simulator starts at q5 = 0
        await cell.arm.cntl(True)
        await cell.arm.servo(True)
        pose = (await cell.arm.get_position())["pose"]
        mark = cell.mark()
        error = await refused(cell.arm.mvs([pose[0], pose[1] + 20, *pose[2:]]))
        assert error.code == "unreachable" and "singularity" in error.message
        await asyncio.sleep(0.2)
        assert cell.command_lines_since(mark) == []


async def test_a_long_mvs_path_is_followed_in_a_worker_and_refused_before_the_wire(tmp_path, zenoh_endpoint):
    """At SPD 20 the line through the column lasts tens of seconds: thousands of grid
    points, more than the server follows on its event loop (the short ones above are)."""
    import numpy as np

    from armhand.arm.server.targets import PoseTarget
    from armhand.arm.server.validation import INLINE_GRID_POINTS, MotionCheck

    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        await cell.arm.spd(20)
        server = cell.server
        target = [-300.0, 300.0, 420.0, 180.0, 5.0, 180.0]
        check = MotionCheck(server.robot, server.model.settings, server.model.q)
        motion = check.plan_linear(PoseTarget("PAH1", np.array(target), None, (), "target"))
        assert check.grid_points(motion) > INLINE_GRID_POINTS
        mark = cell.mark()
        error = await refused(cell.arm.mvs(target))
        assert error.code == "unreachable" and "path leaves the workspace" in error.message
        await asyncio.sleep(0.3)
        assert cell.command_lines_since(mark) == []
