"""Parsing the controller's answers, and matching them to the command in flight."""

from __future__ import annotations

import pytest

from armhand.arm.protocol import (
    AlarmReport,
    ControllerState,
    Conversation,
    ConversationBusy,
    ErrorMessage,
    Exchange,
    GarbledReply,
    JointsReport,
    Move,
    PositionReport,
    QueryAlarm,
    QueryErrorMessage,
    QueryJoints,
    QueryPosition,
    QueryState,
    RemoteProtocolError,
    Servo,
    parse_alarm,
    parse_joints,
    parse_position,
    parse_reply,
    parse_state,
)

PPOSF = b"QoKX;535.21;Y;-0.03;Z;779.78;A;-89.97;B;0.03;C;0.00;;7,0;50;0.00;00000000\r"
JPOSF = b"QoKJ1;10.90;J2;70.76;J3;64.16;J4;-160.00;J5;40.06;J6;-183.40;;****,****;20;30.28;00000000\r"


@pytest.mark.parametrize(("line", "ok", "alarm", "error_no", "text"), [
    (b"QoK\r", True, False, None, ""),
    (b"QoKA1060;1;0\r", True, False, None, "A1060;1;0"),
    (b"Qok\r", True, True, None, ""),
    (b"Qok4220;L", True, True, None, "4220;L"),  # the CR is optional
    (b"QeR5640\r", False, False, 5640, ""),
    (b"QeR6010extra\r", False, False, 6010, "extra"),
    (b"Qer5600\r", False, True, 5600, ""),
])
def test_every_answer_form_is_classified(line, ok, alarm, error_no, text):
    reply = parse_reply(line)
    assert (reply.ok, reply.alarm_pending, reply.error_no, reply.text) == (ok, alarm, error_no, text)
    assert reply.refused is (not ok)
    assert reply.raw == line


@pytest.mark.parametrize("line", [b"\r", b"OK\r", b"qok\r", b"QeR56\r", b"QeRabcd\r", b"QoK\xff\r", b"QER5600\r"])
def test_lines_that_are_no_answer_raise_remote_protocol_error(line):
    with pytest.raises(RemoteProtocolError):
        parse_reply(line)


def test_dstate_bits_and_fields():
    state = parse_state("A1060;1;0")
    assert state == ControllerState(0xA1, 0x06, 0, 1, 0)
    assert state.servo_on and state.operation_enabled and not state.moving
    assert state.stopped and not state.emergency_stop
    moving = parse_state("E1004220;1;0")
    assert moving.moving and moving.error_no == 4220 and not moving.stopped
    off = parse_state("0101")
    assert not (off.servo_on or off.moving or off.operation_enabled)
    assert off.emergency_stop and off.error_no == 0 and off.step is None


@pytest.mark.parametrize("payload", ["A1", "ZZ060;1;0", "A106x;1;0", "A1060;a;0"])
def test_bad_dstate_raises(payload):
    with pytest.raises(RemoteProtocolError):
        parse_state(payload)


def test_pposf_fields():
    report = parse_position(parse_reply(PPOSF).text)
    assert report == PositionReport((535.21, -0.03, 779.78, -89.97, 0.03, 0.0), 7, 0, 50.0, 0.0, 0, 0)


def test_jposf_fields_with_placeholders():
    report = parse_joints(parse_reply(JPOSF).text)
    assert report == JointsReport((10.90, 70.76, 64.16, -160.0, 40.06, -183.40), None, None, 20.0, 30.28, 0, 0)


def test_position_reports_tolerate_extra_axes_and_comma_limits():
    text = "X;1;Y;2;Z;3;A;4;B;5;C;6;L1;0.00;;3,0;100;12.5;0001,0002"
    report = parse_position(text)
    assert report.pose == (1, 2, 3, 4, 5, 6) and report.flag1 == 3
    assert (report.plus_limits, report.minus_limits) == (1, 2)


@pytest.mark.parametrize("payload", [
    "X;1;Y;2;Z;3;A;4;B;5;C;6",  # no ';;' trailer
    "X;1;Y;2;Z;3;A;4;B;5;;7,0;50;0;00000000",  # C missing
    "X;1;Y;2;Z;3;A;4;B;5;C;oops;;7,0;50;0;00000000",
    "X;1;Y;2;Z;3;A;4;B;5;C;nan;;7,0;50;0;00000000",
    "X;1;Y;2;Z;3;A;4;B;5;C;6;;x,0;50;0;00000000",
    "X;1;Y;2;Z;3;A;4;B;5;C;;;7,0;50;0;00000000",  # a label without a value
])
def test_bad_position_reports_raise(payload):
    with pytest.raises(RemoteProtocolError):
        parse_position(payload)


def test_error_answers():
    assert parse_alarm("") == AlarmReport(None, None)
    assert not parse_alarm("0").pending
    alarm = parse_alarm("4220;L")
    assert alarm == AlarmReport(4220, "L") and alarm.pending


def test_typed_results_of_each_query():
    assert QueryState().result(parse_reply(b"QoKA1060;1;0\r")) == ControllerState(0xA1, 6, 0, 1, 0)
    assert QueryPosition().result(parse_reply(PPOSF)).flag1 == 7
    assert QueryJoints().result(parse_reply(JPOSF)).q[5] == -183.40
    assert QueryAlarm().result(parse_reply(b"Qok2603;L\r")) == AlarmReport(2603, "L")
    assert QueryErrorMessage(5640).result(parse_reply(b"QoKCannot execute during RUN\r")) == \
        ErrorMessage(5640, "Cannot execute during RUN")
    assert QueryState().result(parse_reply(b"QeR6010\r")) is None  # refused: no result
    assert Servo(True).result(parse_reply(b"QoK\r")) is None


def test_conversation_matches_each_answer_to_the_command_in_flight():
    conversation = Conversation()
    assert conversation.idle
    wire = conversation.send(QueryState())
    assert wire == b"1;1;DSTATE\r"
    with pytest.raises(ConversationBusy):
        conversation.send(Move("P1"))
    assert conversation.receive(b"QoKA10") == []  # partial: nothing yet
    [exchange] = conversation.receive(b"60;1;0\r")
    assert isinstance(exchange, Exchange) and exchange.ok
    assert exchange.command == QueryState() and exchange.result.servo_on
    assert conversation.idle
    conversation.send(Move("P1"))
    [refused] = conversation.receive(b"QeR5640\r")
    assert not refused.ok and refused.reply.error_no == 5640 and refused.result is None


def test_conversation_reports_unsolicited_and_garbled_lines():
    conversation = Conversation()
    [stray] = conversation.receive(b"QoK\r")
    assert isinstance(stray, GarbledReply) and stray.command is None
    conversation.send(QueryJoints())
    [garbled] = conversation.receive(b"QoKJ1;xx;;\r")
    assert isinstance(garbled, GarbledReply) and garbled.command == QueryJoints()
    assert conversation.idle  # the controller did answer: the line is free again


def test_conversation_ignores_blank_lines_and_lf_and_recovers_from_noise():
    conversation = Conversation()
    conversation.send(QueryAlarm())
    [exchange] = conversation.receive(b"\r\nQoK\r")
    assert exchange.ok and exchange.result == AlarmReport(None, None)
    conversation.send(QueryAlarm())
    events = conversation.receive(b"x" * 2000)
    assert len(events) == 1 and isinstance(events[0], GarbledReply)
    assert conversation.idle


def test_abandon_forgets_the_command_and_partial_input():
    conversation = Conversation()
    conversation.send(QueryPosition())
    conversation.receive(b"QoKX;1")
    assert conversation.abandon() == QueryPosition()
    conversation.send(QueryAlarm())
    [exchange] = conversation.receive(b"QoK\r")
    assert exchange.command == QueryAlarm()
