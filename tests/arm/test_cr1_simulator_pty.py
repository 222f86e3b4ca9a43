"""The CR1 simulator over a real pseudo-terminal, through armhand.runtime.serial_link.

Timing assertions are lower bounds (physics of the link and the motion model) with
generous upper bounds: this machine is small and noisy.
"""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from armhand.kinematics import MotionParams, default_rv2a, matrix_to_xyzabc, plan_mov
from tests.arm.cr1_session import CR1_LINE, READY_Q, cr1_line, numbers

XYZABC = ("X", "Y", "Z", "A", "B", "C")
JOINTS = ("J1", "J2", "J3", "J4", "J5", "J6")


async def test_mov_sets_the_run_bit_for_the_models_duration():
    async with cr1_line() as line:
        assert await line.ask_all("1;1;CNTLON", "1;1;SRVON", "1;1;EXECJOVRD 100",
                                  "1;1;EXECJ1=(30.000,30.000,100.000,0.000,45.000,0.000)") == ["QoK"] * 4
        assert await line.ask("1;1;DSTATE") == "QoKA1060;1;0"
        predicted = plan_mov(READY_Q, (30, 30, 100, 0, 45, 0), MotionParams(), robot=default_rv2a()).duration
        sent_at = line.loop.time()
        assert await line.ask("1;1;EXECMOV J1") == "QoK"
        assert (await line.ask("1;1;DSTATE")).startswith("QoKE1000")  # 0x40 running, STOP byte 0
        ended_at = await line.wait_until_still()
        assert await line.ask("1;1;DSTATE") == "QoKA1060;1;0"
        predicted, observed, joints = predicted, ended_at - sent_at, await line.ask("1;9;JPOSF")
    assert predicted > 0.3
    # The move starts once the 15-byte line has arrived; the end is seen by the first DSTATE after it.
    assert observed >= predicted + 15 / 800 - 0.005
    assert observed <= predicted + 1.0
    assert numbers("QoK" + joints[3:], JOINTS) == pytest.approx([30, 30, 100, 0, 45, 0], abs=0.005)


async def test_refusals_over_the_line():
    async with cr1_line() as line:
        answers = {"no cntl": await line.ask("1;1;EXECMOV P_CURR")}
        await line.ask("1;1;CNTLON")
        answers["servo off"] = await line.ask("1;1;EXECMOV P_CURR")
        answers["unknown"] = await line.ask("1;1;JUMP")
        await line.ask_all("1;1;SRVON", "1;1;EXECJ1=(-60.000,30.000,100.000,0.000,45.000,0.000)")
        assert await line.ask("1;1;EXECMOV J1") == "QoK"
        answers["busy"] = await line.ask("1;1;EXECMOV P_CURR")
        await line.wait_until_still()
        await line.ask("1;1;EXECP9=(0.000,0.000,2000.000,0.000,0.000,0.000)")
        answers["unreachable"] = await line.ask("1;1;EXECMOV P9")
        answers["during alarm"] = await line.ask("1;1;EXECMOV J1")
        answers["error"] = await line.ask("1;1;ERROR")
        answers["message"] = await line.ask("1;1;ERRORMES4220")
        answers["reset"] = await line.ask("1;1;RSTALRM")
        answers["after reset"] = await line.ask("1;1;DSTATE")
        answers["joints"] = await line.ask("1;9;JPOSF")
    assert answers["no cntl"] == "QeR6020"
    assert answers["servo off"] == "QeR5630"
    assert answers["unknown"] == "QeR6010"
    assert answers["busy"] == "QeR5640"
    assert answers["unreachable"] == "QeR4220"
    assert answers["during alarm"] == "Qer5600"
    assert answers["error"] == "Qok4220;L"
    assert answers["message"] == "QokPosition is out of the operating range"
    assert answers["reset"] == "QoK"
    assert answers["after reset"] == "QoKA1060;1;0"
    assert numbers(answers["joints"], JOINTS)[0] == pytest.approx(-60.0, abs=0.005)  # P9 never moved it


async def test_pposf_and_jposf_agree_with_forward_kinematics_during_and_after_a_move():
    robot = default_rv2a()

    async with cr1_line() as line:
        await line.ask_all("1;1;CNTLON", "1;1;SRVON", "1;1;EXECJOVRD 30",
                           "1;1;EXECJ1=(25.000,45.000,95.000,20.000,60.000,-30.000)", "1;1;EXECMOV J1")
        pairs = []
        while await line.moving():
            pairs.append((await line.ask("1;9;JPOSF"), await line.ask("1;9;PPOSF")))
        pairs.append((await line.ask("1;9;JPOSF"), await line.ask("1;9;PPOSF")))
    assert len(pairs) >= 3
    joints_answer, pose_answer = pairs[-1]  # at rest, so both answers describe the same instant
    q = np.array(numbers(joints_answer, JOINTS))
    np.testing.assert_allclose(q, [25, 45, 95, 20, 60, -30], atol=0.005)
    T, flag = robot.fk(q)
    assert numbers(pose_answer, XYZABC) == pytest.approx(matrix_to_xyzabc(T), abs=0.1)
    assert pose_answer.split(";;")[1].startswith(f"{flag},0;")
    # During the move each JPOSF lies between start and target, joint by joint.
    for joints_answer, _ in pairs[:-1]:
        q_mid = np.array(numbers(joints_answer, JOINTS))
        low = np.minimum(READY_Q, [25, 45, 95, 20, 60, -30]) - 0.005
        high = np.maximum(READY_Q, [25, 45, 95, 20, 60, -30]) + 0.005
        assert np.all((low <= q_mid) & (q_mid <= high))
    speeds = [float(j.split(";;")[1].split(";")[2]) for j, _ in pairs[:-1]]
    assert max(speeds) > 0.0 and float(pairs[-1][0].split(";;")[1].split(";")[2]) == 0.0


async def test_mvs_samples_lie_on_the_straight_line():
    async with cr1_line() as line:
        await line.ask_all("1;1;CNTLON", "1;1;SRVON", "1;1;EXECSPD 150", "1;1;EXECP1=P_CURR",
                           "1;1;EXECP2=(0.000,120.000,-80.000,0.000,0.000,0.000)")
        start = numbers(await line.ask("1;9;PPOSF"), XYZABC)
        assert await line.ask("1;1;EXECMVS P1*P2") == "QoK"
        samples = []
        while await line.moving():
            samples.append(numbers(await line.ask("1;9;PPOSF"), XYZABC))
        end = numbers(await line.ask("1;9;PPOSF"), XYZABC)
        start, samples, end = np.array(start), np.array(samples), np.array(end)
    assert len(samples) >= 4
    direction = (end[:3] - start[:3]) / np.linalg.norm(end[:3] - start[:3])
    assert np.linalg.norm(end[:3] - start[:3]) == pytest.approx(np.hypot(120, 80), abs=0.05)
    for sample in samples:
        offset = sample[:3] - start[:3]
        assert np.linalg.norm(offset - (offset @ direction) * direction) < 0.05  # PPOSF has 2 decimals
        assert -0.01 <= offset @ direction <= np.linalg.norm(end[:3] - start[:3]) + 0.01
        assert (sample[3:] - start[3:] + 180) % 360 - 180 == pytest.approx([0, 0, 0], abs=0.02)


async def test_stop_mid_move_brakes_short_of_the_target():
    async with cr1_line() as line:
        await line.ask_all("1;1;CNTLON", "1;1;SRVON",
                           "1;1;EXECJ1=(140.000,30.000,100.000,0.000,45.000,0.000)", "1;1;EXECMOV J1")
        await asyncio.sleep(0.4)
        assert await line.moving()
        assert await line.ask("1;1;STOP") == "QoK"
        at_stop = numbers(await line.ask("1;9;JPOSF"), JOINTS)[0]
        await line.wait_until_still(timeout=1.0)
        final = numbers(await line.ask("1;9;JPOSF"), JOINTS)[0]
        record = line.simulator.controller.motions[-1]
    assert record.stopped and record.ended_at < record.started_at + record.planned_duration
    assert 0.0 < at_stop <= final < 140.0


async def test_answers_are_paced_at_800_characters_per_second():
    async with cr1_line() as line:
        timed = [await line.timed(command) for command in ("1;9;JPOSF", "1;1;DSTATE", "1;9;PPOSF")]
    for (answer, elapsed), command in zip(timed, ("1;9;JPOSF", "1;1;DSTATE", "1;9;PPOSF"), strict=True):
        characters = len(command) + 1 + len(answer) + 1  # both ways, with their CRs
        assert elapsed >= CR1_LINE.wire_time_s(characters) - 0.002, (answer, elapsed)
        assert elapsed < CR1_LINE.wire_time_s(characters) + 0.5
    assert CR1_LINE.char_time_s == pytest.approx(1 / 800)


async def test_no_answer_arrives_before_its_wire_time_busy_or_not():
    # Each answer leaves in one burst when its last character is due: a reader timing the
    # whole exchange must never see it sooner than both lines take on a real 9600 8E2 line.
    async with cr1_line() as line:
        await line.ask_all("1;1;CNTLON", "1;1;SRVON", "1;1;EXECJ1=(-60.000,30.000,100.000,0.000,45.000,0.000)")
        timed = {"move": await line.timed("1;1;EXECMOV J1")}
        timed["busy"] = await line.timed("1;1;EXECMOV P_CURR")  # refused: the arm is moving
        timed["state while moving"] = await line.timed("1;1;DSTATE")
        timed["joints while moving"] = await line.timed("1;9;JPOSF")
        await line.wait_until_still()
    commands = {"move": "1;1;EXECMOV J1", "busy": "1;1;EXECMOV P_CURR", "state while moving": "1;1;DSTATE",
                "joints while moving": "1;9;JPOSF"}  # fmt: skip
    assert timed["move"][0] == "QoK" and timed["busy"][0] == "QeR5640"
    assert timed["state while moving"][0].startswith("QoKE1")  # the RUN byte's moving bit
    for what, (answer, elapsed) in timed.items():
        characters = len(commands[what]) + 1 + len(answer) + 1  # both ways, with their CRs
        assert elapsed >= CR1_LINE.wire_time_s(characters), (what, answer, elapsed)


async def test_a_slower_baud_rate_is_paced_slower():
    # The driver side still opens at 9600: a pty ignores the rate, the simulator's pacing does not.
    async with cr1_line(baud=2400) as line:
        answer, elapsed = await line.timed("1;1;DSTATE")
    assert answer == "QoK01060;1;0"
    assert elapsed >= (len("1;1;DSTATE\r") + len(answer) + 1) * 12 / 2400 - 0.002


async def test_speed_factor_runs_moves_faster_than_real_time():
    async with cr1_line(speed_factor=4.0) as line:
        await line.ask_all("1;1;CNTLON", "1;1;SRVON", "1;1;EXECJ1=(150.000,30.000,100.000,0.000,45.000,0.000)")
        sent_at = line.loop.time()
        assert await line.ask("1;1;EXECMOV J1") == "QoK"
        ended_at = await line.wait_until_still()
        observed, planned = ended_at - sent_at, line.simulator.controller.motions[-1].planned_duration
    assert planned == pytest.approx(1.2)  # 150 deg at 150 deg/s, plus half of each 0.2 s ramp
    assert observed < planned / 2
