"""The R-protocol encoder: the exact bytes the lab's toolbox sent, and what it must refuse."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armhand.arm.protocol import (
    Acceleration,
    ArcMove,
    Base,
    Control,
    CopyJoints,
    CopyPosition,
    JointOverride,
    LocalProtocolError,
    Move,
    MoveLinear,
    Override,
    QueryAlarm,
    QueryErrorMessage,
    QueryJoints,
    QueryPosition,
    QueryState,
    ResetAlarm,
    Servo,
    SetJoints,
    SetPosition,
    Speed,
    Stop,
    Tool,
)

TOOLBOX_LINES = [
    (Control(True), b"1;1;CNTLON\r"),
    (Control(False), b"1;1;CNTLOFF\r"),
    (Servo(True), b"1;1;SRVON\r"),
    (Servo(False), b"1;1;SRVOFF\r"),
    (Stop(), b"1;1;STOP\r"),
    (ResetAlarm(), b"1;1;RSTALRM\r"),
    (SetPosition("P1", [300, -100, 400, 180, 0, 180], 7),
     b"1;1;EXECP1=(300.000,-100.000,400.000,180.000,0.000,180.000)(7,0)\r"),
    (SetPosition("P1", [300, -100, 400, 180, 0, 180]),
     b"1;1;EXECP1=(300.000,-100.000,400.000,180.000,0.000,180.000)\r"),
    (CopyPosition("P0", "P_CURR"), b"1;1;EXECP0=P_CURR\r"),
    (CopyPosition("P2", "P1*P3"), b"1;1;EXECP2=P1*P3\r"),
    (SetJoints("J1", [0, 0, 90, 0, 40, 0]), b"1;1;EXECJ1=(0.000,0.000,90.000,0.000,40.000,0.000)\r"),
    (CopyJoints("J0", "J_CURR"), b"1;1;EXECJ0=J_CURR\r"),
    (Move("P1"), b"1;1;EXECMOV P1\r"),
    (Move("P1*P3"), b"1;1;EXECMOV P1*P3\r"),
    (Move("J1"), b"1;1;EXECMOV J1\r"),
    (Move("P_CURR*P9"), b"1;1;EXECMOV P_CURR*P9\r"),
    (MoveLinear("P1"), b"1;1;EXECMVS P1\r"),
    (MoveLinear("P_CURR*P9"), b"1;1;EXECMVS P_CURR*P9\r"),
    (ArcMove("MVR", "P1", "P2", "P3"), b"1;1;EXECMVR P1,P2,P3\r"),
    (ArcMove("MVR2", "P1", "P2", "P3"), b"1;1;EXECMVR2 P1,P2,P3\r"),
    (ArcMove("MVR3", "P1", "P2", "P3"), b"1;1;EXECMVR3 P1,P2,P3\r"),
    (ArcMove("MVC", "P1", "P2", "P3"), b"1;1;EXECMVC P1,P2,P3\r"),
    (Speed(400), b"1;1;EXECSPD 400\r"),
    (Override(50), b"1;1;EXECOVRD 50\r"),
    (JointOverride(60), b"1;1;EXECJOVRD 60\r"),
    (Acceleration(60, 70), b"1;1;EXECACCEL 60,70\r"),
    (Acceleration(60), b"1;1;EXECACCEL 60\r"),
    (Base("P9"), b"1;1;EXECBASE P9\r"),
    (Tool("P9"), b"1;1;EXECTOOL P9\r"),
    (Base("P_NBASE"), b"1;1;EXECBASE P_NBASE\r"),
    (Tool("P_NTOOL"), b"1;1;EXECTOOL P_NTOOL\r"),
    (QueryState(), b"1;1;DSTATE\r"),
    (QueryPosition(), b"1;9;PPOSF\r"),
    (QueryJoints(), b"1;9;JPOSF\r"),
    (QueryAlarm(), b"1;1;ERROR\r"),
    (QueryErrorMessage(5640), b"1;1;ERRORMES5640\r"),
]


@pytest.mark.parametrize(("command", "wire"), TOOLBOX_LINES, ids=[w.decode().strip() for _, w in TOOLBOX_LINES])
def test_every_toolbox_command_encodes_to_its_exact_bytes(command, wire):
    assert command.encode() == wire


def test_motion_commands_are_marked_as_starting_motion():
    assert Move("P1").starts_motion and MoveLinear("P1").starts_motion
    assert ArcMove("MVC", "P1", "P2", "P3").starts_motion
    assert not Speed(10).starts_motion and not QueryState().starts_motion


def test_names_are_normalised_to_upper_case_and_numbers_to_three_decimals():
    assert Move(" p1 * p3 ").encode() == b"1;1;EXECMOV P1*P3\r"
    assert SetPosition("p5", np.array([1.23456, -0.0001, 2, 3, 4, 5]), np.int64(3)).encode() == \
        b"1;1;EXECP5=(1.235,0.000,2.000,3.000,4.000,5.000)(3,0)\r"
    assert Speed(12.5).encode() == b"1;1;EXECSPD 12.500\r"
    assert Override(np.float64(100.0)).encode() == b"1;1;EXECOVRD 100\r"


@pytest.mark.parametrize("make", [
    lambda: Move("X1"),  # not a P/J variable
    lambda: Move("1P"),
    lambda: Move("P"),  # a lone letter is no name
    lambda: Move("P123456789"),  # over 8 characters
    lambda: Move("P1*P2*P3"),
    lambda: Move("P1*J2"),
    lambda: Move("J1*J2"),
    lambda: Move(""),
    lambda: Move(1),
    lambda: MoveLinear("J1"),  # MVS takes positions only
    lambda: SetPosition("J1", [0] * 6),
    lambda: SetPosition("P_CURR", [0] * 6),  # read-only system variable
    lambda: SetJoints("P1", [0] * 6),
    lambda: SetJoints("J_CURR", [0] * 6),
    lambda: CopyPosition("P0", "J_CURR"),
    lambda: CopyJoints("J0", "P_CURR"),
    lambda: Base("J9"),
    lambda: Tool("9"),
    lambda: ArcMove("MVX", "P1", "P2", "P3"),
    lambda: ArcMove("MVR", "P1", "J2", "P3"),
    lambda: Move("P1;CNTLOFF"),  # no command injection through a name
])
def test_bad_variable_names_are_refused(make):
    with pytest.raises(LocalProtocolError):
        make()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "1.0", None, True])
def test_non_finite_or_non_numeric_values_are_refused(bad):
    pose = [300.0, 0.0, 400.0, 180.0, 0.0, bad]
    with pytest.raises(LocalProtocolError):
        SetPosition("P1", pose)
    with pytest.raises(LocalProtocolError):
        SetJoints("J1", pose)


@pytest.mark.parametrize("flag1", [-1, 8, 2.0, True, "7"])
def test_flag1_must_be_an_integer_0_to_7(flag1):
    with pytest.raises(LocalProtocolError):
        SetPosition("P1", [0] * 6, flag1)


def test_vectors_need_exactly_six_numbers():
    for values in ([0] * 5, [0] * 7, 5):
        with pytest.raises(LocalProtocolError):
            SetPosition("P1", values)


@pytest.mark.parametrize("make", [
    lambda: Speed(0), lambda: Speed(-1), lambda: Speed(3500.5), lambda: Speed(math.nan),
    lambda: Override(0), lambda: Override(101), lambda: JointOverride(0.5),
    lambda: JointOverride(math.inf), lambda: Acceleration(0), lambda: Acceleration(100, 401),
    lambda: QueryErrorMessage(0), lambda: QueryErrorMessage(10000), lambda: QueryErrorMessage("5600"),
])
def test_parameters_outside_the_controllers_ranges_are_refused(make):
    with pytest.raises(LocalProtocolError):
        make()


def test_a_line_over_255_bytes_is_refused():
    # 1e60 with three decimals is 65 characters: six of them cannot fit in one line.
    with pytest.raises(LocalProtocolError, match="255"):
        SetPosition("P1", [1e60] * 6)
    longest_fitting = SetPosition("P1", [-1e30] * 6, 7).encode()
    assert len(longest_fitting) <= 255


def test_refusals_are_value_errors_with_a_clear_message():
    with pytest.raises(ValueError, match="must start with P"):
        Move("Q1")
    with pytest.raises(ValueError, match="finite"):
        SetPosition("P1", [0, 0, math.nan, 0, 0, 0])
