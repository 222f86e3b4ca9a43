"""The driver's protocol core against the independent simulator, over a real pty.

The two parse MELFA separately, so every command the core encodes being accepted (and
every answer the simulator sends being parsed) is evidence that both follow the manual.
"""

from __future__ import annotations

import numpy as np
import pytest

from armhand.arm.protocol import (
    Acceleration,
    AlarmReport,
    ArcMove,
    Base,
    Command,
    Control,
    ControllerState,
    Conversation,
    CopyJoints,
    CopyPosition,
    ErrorMessage,
    Exchange,
    JointOverride,
    JointsReport,
    Move,
    MoveLinear,
    Override,
    PositionReport,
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
from armhand.kinematics import default_rv2a, matrix_to_xyzabc
from tests.arm.cr1_session import cr1_line


async def exchange(line, conversation: Conversation, command: Command) -> Exchange:
    line.link.write(conversation.send(command))
    while True:
        events = conversation.receive(await line.link.read_until(b"\r", timeout=3.0))
        if events:
            [event] = events
            assert isinstance(event, Exchange), event
            return event


async def settle(line, conversation: Conversation) -> ControllerState:
    while True:
        state = (await exchange(line, conversation, QueryState())).result
        if not state.moving:
            return state


async def test_every_encoded_command_is_accepted_and_every_answer_parses():
    accepted = [
        Control(True), Servo(True), Speed(400), Override(100), JointOverride(100), Acceleration(200, 300),
        Acceleration(200), SetPosition("P9", [0, 0, 120, 0, 0, 0]), Tool("P9"), Tool("P_NTOOL"),
        Base("P_NBASE"), CopyPosition("P0", "P_CURR"), SetPosition("P3", [0, 40, 0, 0, 0, 0]),
        SetPosition("P4", [0, 40, 40, 0, 0, 0]), SetPosition("P5", [0, 0, 40, 0, 0, 0]),
        CopyPosition("P1", "P0*P3"), CopyPosition("P2", "P0*P4"), CopyPosition("P6", "P0*P5"),
        SetJoints("J1", [10, 30, 100, 0, 45, 0]), CopyJoints("J0", "J_CURR"),
    ]
    motions = [
        Move("J1"), Move("J0"), Move("P1"), Move("P0*P5"), MoveLinear("P0"), MoveLinear("P_CURR*P3"),
        ArcMove("MVR", "P0", "P1", "P2"), ArcMove("MVR2", "P0", "P1", "P2"), ArcMove("MVR3", "P1", "P0", "P6"),
        ArcMove("MVC", "P0", "P1", "P2"), Move("P0"),
    ]

    async with cr1_line() as line:
        conversation = Conversation()
        answers = {}
        for command in accepted:
            answers[command] = await exchange(line, conversation, command)
        for command in motions:
            answers[command] = await exchange(line, conversation, command)
            await settle(line, conversation)
        for command in (QueryState(), QueryPosition(), QueryJoints(), QueryAlarm(),
                        QueryErrorMessage(5640), Stop(), ResetAlarm(), Servo(False), Control(False)):
            answers[command] = await exchange(line, conversation, command)
        answers, snapshot = answers, line.simulator.snapshot()
    refused = {command.encode(): e.reply.raw for command, e in answers.items() if not e.ok}
    assert refused == {}
    assert isinstance(answers[QueryState()].result, ControllerState)
    position = answers[QueryPosition()].result
    joints = answers[QueryJoints()].result
    assert isinstance(position, PositionReport) and isinstance(joints, JointsReport)
    T, flag = default_rv2a().fk(np.array(joints.q))
    assert position.pose == pytest.approx(matrix_to_xyzabc(T), abs=0.1) and position.flag1 == flag
    assert answers[QueryAlarm()].result == AlarmReport(None, None)
    assert answers[QueryErrorMessage(5640)].result == ErrorMessage(
        5640, "Cannot execute during RUN (the robot is moving)"
    )
    assert not snapshot.control and not snapshot.servo


async def test_refusals_reach_the_core_as_numbers_and_alarms_as_lower_case():
    async with cr1_line() as line:
        conversation = Conversation()
        no_cntl = await exchange(line, conversation, Move("P_CURR"))
        await exchange(line, conversation, Control(True))
        await exchange(line, conversation, Servo(True))
        await exchange(line, conversation, SetPosition("P9", [3000, 0, 0, 0, 0, 0]))
        alarm = await exchange(line, conversation, Move("P9"))
        pending = await exchange(line, conversation, QueryAlarm())
        state = await exchange(line, conversation, QueryState())
        blocked = await exchange(line, conversation, Speed(100))
    assert no_cntl.reply.error_no == 6020 and not no_cntl.reply.alarm_pending
    assert alarm.reply.error_no == 4220
    assert pending.reply.alarm_pending and pending.result == AlarmReport(4220, "L")
    assert state.result.error_no == 4220 and state.result.servo_on
    assert blocked.reply.error_no == 5600 and blocked.reply.alarm_pending
