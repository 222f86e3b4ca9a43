"""The simulated CR1's behaviour, driven line by line with an exact clock (no pty, no waiting)."""

from __future__ import annotations

import numpy as np
import pytest

from armhand.arm.simulator import CR1Controller
from armhand.kinematics import MotionParams, default_rv2a, matrix_to_xyzabc, plan_mov

READY_Q = (0.0, 30.0, 100.0, 0.0, 45.0, 0.0)  # away from the wrist singularity of q5 = 0


class Session:
    """A controller and a clock the test moves by hand."""

    def __init__(self, initial_q=READY_Q) -> None:
        self.controller = CR1Controller(initial_q=initial_q)
        self.t = 0.0

    def send(self, *lines: str) -> str:
        answer = ""
        for line in lines:
            answer = self.controller.handle(line, self.t)
        return answer

    def ready(self) -> Session:
        assert self.send("1;1;CNTLON") == "QoK"
        assert self.send("1;1;SRVON") == "QoK"
        return self

    def q(self) -> np.ndarray:
        return self.controller.joints(self.t)


def angle_difference(a, b) -> np.ndarray:
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


def fields(answer: str) -> list[str]:
    return answer[3:].split(";")


def test_initial_state_is_documented_defaults():
    controller = CR1Controller()
    snap = controller.snapshot(0.0)
    assert not (snap.control or snap.servo or snap.moving) and snap.alarm is None
    assert snap.q == (0.0, 0.0, 90.0, 0.0, 0.0, 0.0)
    assert (snap.params.spd, snap.params.ovrd, snap.params.jovrd, snap.params.acc, snap.params.dec) == \
        (3500.0, 100.0, 100.0, 100.0, 100.0)
    assert snap.tool == (0.0,) * 6 and snap.base == (0.0,) * 6
    assert controller.handle("1;1;DSTATE", 0.0) == "QoK01060;1;0"
    assert controller.handle("1;1;STATE", 0.0) == "QoK;1;100;0;0106;0;1;0"


def test_refusals_6020_5630_6010():
    s = Session()
    assert s.send("1;1;EXECMOV P1") == "QeR6020"
    assert s.send("1;1;SRVON") == "QeR6020"
    assert s.send("1;1;EXECP1=(0,0,0,0,0,0)") == "QeR6020"
    s.send("1;1;CNTLON")
    assert s.send("1;1;EXECJ1=(0,0,90,0,0,0)") == "QoK"
    assert s.send("1;1;EXECMOV J1") == "QeR5630"
    for line in ["1;1;HELLO", "2;1;CNTLON", "1;1;DSTATEX", "CNTLON", "1;1;EXECMOV", "1;1;EXECP1=(1e3,0,0,0,0,0)",
                 "1;1;EXECP1=(nan,0,0,0,0,0)", "1;1;EXECP1=(0,0,0,0,0)", "1;1;EXECP1=(0,0,0,0,0,0)(9,0)",
                 "1;1;EXECX1=(0,0,0,0,0,0)", "1;1;EXECP_CURR=P1", "1;1;ERRORMESx",
                 "1;1;EXECP123456789=P_CURR", "1;1;EXEC" + "P1=" + "(" + "1," * 300 + "1)"]:
        assert s.send(line) == "QeR6010", line
    assert s.send("1;1;EXECMOV P77") == "QeR5630"  # servo first: nothing is looked up
    s.send("1;1;SRVON")
    assert s.send("1;1;EXECMVS J1") == "QeR6010"  # MVS takes positions only
    assert s.send("1;1;EXECMOV P77") == "QeR3320"  # undefined variable, no alarm
    assert s.send("1;1;EXECOVRD 0") == "QeR3110"
    assert s.controller.alarm is None


def test_busy_5640_during_a_move_but_queries_and_assignments_are_served():
    s = Session().ready()
    s.send("1;1;EXECJ1=(40,30,100,0,45,0)")
    assert s.send("1;1;EXECMOV J1") == "QoK"
    s.t = 0.1
    for line in ["1;1;EXECMOV J1", "1;1;EXECSPD 10", "1;1;EXECTOOL P_NTOOL", "1;1;CNTLOFF"]:
        assert s.send(line) == "QeR5640", line
    assert s.send("1;1;DSTATE").startswith("QoKE1")  # 0x40 set while moving
    assert s.send("1;1;EXECP0=P_CURR") == "QoK"
    assert 0.0 < s.controller.variables.positions["P0"].xyzabc[1]  # J1 turned positive: y > 0
    s.t = 5.0
    assert s.send("1;1;DSTATE") == "QoKA1060;1;0"
    assert s.send("1;1;EXECMOV J1") == "QoK"  # already there: a zero-length move


def test_mov_timing_follows_the_motion_model_and_joints_interpolate():
    s = Session().ready()
    s.send("1;1;EXECJOVRD 50", "1;1;EXECJ2=(60,30,100,0,45,0)")
    assert s.send("1;1;EXECMOV J2") == "QoK"
    expected = plan_mov(READY_Q, (60, 30, 100, 0, 45, 0), MotionParams(jovrd=50), robot=default_rv2a())
    assert s.controller.motions[-1].planned_duration == pytest.approx(expected.duration)
    s.t = expected.duration / 2
    assert s.q()[0] == pytest.approx(30.0, abs=1e-6)  # the trapezoid is symmetric
    s.t = expected.duration + 1e-6
    assert not s.controller.moving(s.t)
    np.testing.assert_allclose(s.q(), (60, 30, 100, 0, 45, 0))


def test_pposf_and_jposf_report_fk_with_two_decimals():
    s = Session().ready()
    robot = default_rv2a()
    T, flag = robot.fk(np.array(READY_Q))
    expected = matrix_to_xyzabc(T)
    answer = s.send("1;9;PPOSF")
    values = fields(answer)
    assert [values[i] for i in (0, 2, 4, 6, 8, 10)] == list("XYZABC")
    assert [float(values[i]) for i in (1, 3, 5, 7, 9, 11)] == pytest.approx(expected, abs=0.006)
    assert all(len(values[i].split(".")[1]) == 2 for i in (1, 3, 5, 7, 9, 11))
    assert answer.endswith(f";;{flag},0;100;0.00;00000000")
    assert s.send("1;9;JPOSF") == \
        "QoKJ1;0.00;J2;30.00;J3;100.00;J4;0.00;J5;45.00;J6;0.00;;****,****;100;0.00;00000000"


def test_mov_without_flag_takes_least_travel_and_with_flag_that_posture():
    s = Session().ready()
    robot = default_rv2a()
    target_q = np.array([20.0, 40.0, 95.0, 30.0, 50.0, 10.0])
    target = matrix_to_xyzabc(robot.fk(target_q)[0])
    literal = ",".join(f"{v:.3f}" for v in target)
    s.send(f"1;1;EXECP1=({literal})")
    assert s.send("1;1;EXECMOV P1") == "QoK"
    s.t = 10.0
    np.testing.assert_allclose(s.q(), target_q, atol=1e-3)
    # The same pose asked in the wrist-flipped posture: J4 +-180, J5 negated.
    flipped = robot.flag(target_q) ^ 1
    s.send(f"1;1;EXECP2=({literal})({flipped},0)")
    assert s.send("1;1;EXECMOV P2") == "QoK"
    s.t = 20.0
    assert robot.flag(s.q()) == flipped
    assert s.q()[4] == pytest.approx(-50.0, abs=1e-3)


def test_unreachable_pose_and_joint_limit_raise_alarms_until_rstalrm():
    s = Session().ready()
    s.send("1;1;EXECP9=(2000,0,300,180,0,180)")
    assert s.send("1;1;EXECMOV P9") == "QeR4220"
    assert s.controller.alarm == 4220 and not s.controller.moving(s.t)
    assert s.send("1;1;DSTATE") == "QokA1064220;1;0"
    assert s.send("1;1;ERROR") == "Qok4220;L"
    assert s.send("1;1;ERRORMES4220").startswith("QokPosition is out")
    assert s.send("1;1;EXECSPD 100") == "Qer5600"
    assert s.send("1;1;SRVOFF") == "Qer5600"
    assert s.send("1;1;FOO") == "Qer6010"
    assert s.send("1;1;STOP") == "Qok"
    assert s.send("1;1;RSTALRM") == "QoK"
    assert s.send("1;1;ERROR") == "QoK"
    s.send("1;1;EXECJ1=(0,30,175,0,45,0)")
    assert s.send("1;1;EXECMOV J1") == "QeR2603"  # J3 is limited to 50..170
    np.testing.assert_allclose(s.q(), READY_Q)  # nothing moved


def test_mvs_follows_a_straight_line_in_the_current_posture():
    s = Session().ready()
    s.send("1;1;EXECSPD 200", "1;1;EXECP1=P_CURR", "1;1;EXECP2=(0,80,-60,0,0,0)")
    start = np.array(s.controller.pose_value(0.0).xyzabc)
    assert s.send("1;1;EXECMVS P1*P2") == "QoK"
    duration = s.controller.motions[-1].planned_duration
    end = None
    for k in range(1, 20):
        s.t = duration * k / 20
        p = np.array(s.controller.pose_value(s.t).xyzabc)
        end = p if end is None else end
        direction = p[:3] - start[:3]
        if k > 1:
            # every sample is on the line through start and the first sample
            first = end[:3] - start[:3]
            cross = np.linalg.norm(np.cross(direction, first)) / np.linalg.norm(first)
            assert cross < 0.05
        np.testing.assert_allclose(angle_difference(p[3:], start[3:]), 0.0, atol=1e-3)
    s.t = duration + 0.01
    final = np.array(s.controller.pose_value(s.t).xyzabc)
    assert np.linalg.norm(final[:3] - start[:3]) == pytest.approx(100.0, abs=1e-3)


def test_mvs_refuses_other_posture_and_paths_out_of_reach():
    s = Session().ready()
    flag = s.controller.pose_value(0.0).flag1
    pose = ",".join(f"{v:.3f}" for v in s.controller.pose_value(0.0).xyzabc)
    s.send(f"1;1;EXECP1=({pose})({flag ^ 1},0)")
    assert s.send("1;1;EXECMVS P1") == "QeR4240"
    s.send("1;1;RSTALRM")
    s.send("1;1;EXECP2=(0,0,0,0,0,0)")  # the base origin: inside the robot, unreachable
    assert s.send("1;1;EXECMVS P2") == "QeR4220"
    s.send("1;1;RSTALRM")
    # A reachable target on the far side: the straight line passes through the robot.
    robot = default_rv2a()
    other = matrix_to_xyzabc(robot.fk(np.array([150.0, 30.0, 100.0, 0.0, 45.0, 0.0]))[0])
    s.send("1;1;EXECP3=(" + ",".join(f"{v:.3f}" for v in other) + ")")
    assert s.send("1;1;EXECMVS P3") == "QeR4230"
    np.testing.assert_allclose(s.q(), READY_Q)


def test_arcs_run_and_degenerate_arcs_alarm():
    s = Session().ready()
    s.send("1;1;EXECSPD 500", "1;1;EXECP1=P_CURR")
    s.send("1;1;EXECP2=P1*(0,50,50,0,0,0)", "1;1;EXECP3=P1*(0,100,0,0,0,0)")
    assert s.send("1;1;EXECMVR P1,P2,P3") == "QoK"
    s.t = 10.0
    end = np.array(s.controller.pose_value(s.t).xyzabc)
    np.testing.assert_allclose(end, s.controller.variables.positions["P3"].xyzabc, atol=1e-3)
    s.send("1;1;EXECP4=P1*(0,200,0,0,0,0)")
    assert s.send("1;1;EXECMVC P1,P3,P4") == "QeR4270"  # three points on one line


def test_stop_decelerates_along_the_path_and_srvoff_stops_at_once():
    s = Session().ready()
    s.send("1;1;EXECJ1=(120,30,100,0,45,0)", "1;1;EXECMOV J1")
    duration = s.controller.motions[-1].planned_duration
    s.t = duration / 2
    q_at_stop = s.q()[0]
    assert s.send("1;1;STOP") == "QoK"
    s.t += 0.1
    assert s.controller.moving(s.t) and s.q()[0] > q_at_stop  # still braking
    s.t += 0.2
    assert not s.controller.moving(s.t)
    stopped_at = s.q()[0]
    assert q_at_stop < stopped_at < 120.0
    record = s.controller.motions[-1]
    assert record.stopped and record.ended_at == pytest.approx(duration / 2 + 0.2)
    assert s.send("1;1;EXECMOV J1") == "QoK"
    s.t += duration / 4
    assert s.send("1;1;SRVOFF") == "QoK"
    frozen = s.q()[0]
    s.t += 1.0
    assert s.q()[0] == frozen and not s.controller.moving(s.t)
    assert s.send("1;1;DSTATE") == "QoK81060;1;0"


def test_tool_base_and_relative_moves():
    s = Session().ready()
    robot = default_rv2a()
    s.send("1;1;EXECP9=(0,0,120,0,0,0)", "1;1;EXECTOOL P9", "1;1;EXECP8=(10,20,30,0,0,90)", "1;1;EXECBASE P8")
    values = fields(s.send("1;9;PPOSF"))
    T, _ = robot.fk(np.array(READY_Q), tool=[0, 0, 120, 0, 0, 0], base=[10, 20, 30, 0, 0, 90])
    assert [float(values[i]) for i in (1, 3, 5)] == pytest.approx(T[:3, 3], abs=0.006)
    s.send("1;1;EXECP7=(0,0,-30,0,0,0)")
    assert s.send("1;1;EXECMOV P_CURR*P7") == "QoK"
    s.t = 10.0
    T2, _ = robot.fk(s.q(), tool=[0, 0, 120, 0, 0, 0], base=[10, 20, 30, 0, 0, 90])
    np.testing.assert_allclose(T2[:3, 3], T[:3, 3] - 30.0 * T[:3, 2], atol=1e-3)
    s.send("1;1;EXECTOOL P_NTOOL", "1;1;EXECBASE P_NBASE")
    assert s.controller.frames.tool == (0.0,) * 6 and s.controller.frames.base == (0.0,) * 6
