"""The driver's SSC-32 protocol core, with bytes only (no port)."""

import math

import numpy as np
import pytest

from armhand.hand.protocol import (
    GroupMove,
    LocalProtocolError,
    MovingReply,
    PulsesReply,
    QueryMoving,
    QueryPulses,
    QueryVersion,
    RemoteProtocolError,
    ReplyParser,
    ServoMove,
    StopServo,
    VersionReply,
    encode,
)


def test_group_move_with_time():
    move = GroupMove((ServoMove(15, 1500), ServoMove(16, 1500), ServoMove(17, 2000)), 3000)
    assert encode(move) == b"#15P1500#16P1500#17P2000T3000\r"


def test_group_move_with_speeds_and_no_time():
    move = GroupMove((ServoMove(0, 500, 100), ServoMove(31, 2500)))
    assert encode(move) == b"#0P500S100#31P2500\r"


def test_single_move_example_from_the_manual():
    assert encode(GroupMove((ServoMove(15, 1600),), 2000)) == b"#15P1600T2000\r"


def test_pulse_off_and_time_bounds_are_encodable():
    assert encode(GroupMove((ServoMove(3, 0),), 0)) == b"#3P0T0\r"
    assert encode(GroupMove((ServoMove(3, 2500),), 65535)) == b"#3P2500T65535\r"


def test_numpy_integers_are_accepted():
    move = GroupMove((ServoMove(np.int64(7), np.int32(1234)),), np.uint16(100))
    assert encode(move) == b"#7P1234T100\r"


def test_from_pulses_keeps_order():
    move = GroupMove.from_pulses({15: 1300, 28: 2000}, 500)
    assert encode(move) == b"#15P1300#28P2000T500\r"


def test_queries_and_stop():
    assert encode(QueryMoving()) == b"Q\r"
    assert encode(QueryPulses((15,))) == b"QP15\r"
    assert encode(QueryPulses((15, 14, 28))) == b"QP15QP14QP28\r"
    assert encode(QueryVersion()) == b"VER\r"
    assert encode(StopServo(28)) == b"STOP 28\r"


@pytest.mark.parametrize("channel", [-1, 32, 100, 1.0, 15.5, math.nan, True, "15", None])
def test_bad_channel_is_refused(channel):
    with pytest.raises(LocalProtocolError):
        ServoMove(channel, 1500)
    with pytest.raises(LocalProtocolError):
        StopServo(channel)
    with pytest.raises(LocalProtocolError):
        QueryPulses((channel,))


@pytest.mark.parametrize("pulse", [1, 499, 2501, 3000, -1500, 1500.0, math.nan, math.inf, False])
def test_bad_pulse_is_refused(pulse):
    with pytest.raises(LocalProtocolError):
        ServoMove(15, pulse)


@pytest.mark.parametrize("time_ms", [-1, 65536, 1000.0, math.nan, math.inf])
def test_bad_time_is_refused(time_ms):
    with pytest.raises(LocalProtocolError):
        GroupMove((ServoMove(15, 1500),), time_ms)


@pytest.mark.parametrize("speed", [0, -5, 65536, 10.5, math.inf])
def test_bad_speed_is_refused(speed):
    with pytest.raises(LocalProtocolError):
        ServoMove(15, 1500, speed)


def test_empty_and_duplicate_groups_are_refused():
    with pytest.raises(LocalProtocolError):
        GroupMove(())
    with pytest.raises(LocalProtocolError):
        GroupMove((ServoMove(15, 1500), ServoMove(15, 1600)))
    with pytest.raises(LocalProtocolError):
        QueryPulses(())
    with pytest.raises(LocalProtocolError):
        QueryPulses((4, 4))
    with pytest.raises(LocalProtocolError):
        encode("Q")


def test_parser_q_replies_in_order():
    parser = ReplyParser()
    parser.expect(QueryMoving())
    parser.expect(QueryMoving())
    assert parser.feed(b"+.") == [MovingReply(True), MovingReply(False)]
    assert not parser.awaiting_reply


def test_parser_commands_without_reply_owe_nothing():
    parser = ReplyParser()
    assert parser.send(GroupMove((ServoMove(1, 1500),), 100)) == b"#1P1500T100\r"
    assert parser.send(StopServo(1)) == b"STOP 1\r"
    assert parser.pending == ()
    with pytest.raises(RemoteProtocolError):
        parser.feed(b".")


def test_parser_qp_bytes_are_pulse_over_ten_and_may_come_split():
    parser = ReplyParser()
    parser.expect(QueryPulses((15, 14, 28)))
    assert parser.feed(bytes([150])) == []
    assert parser.feed(bytes([0])) == []
    assert parser.buffered == bytes([150, 0])
    replies = parser.feed(bytes([250]))
    assert replies == [PulsesReply({15: 1500, 14: 0, 28: 2500})]
    assert dict(replies[0].pulses) == {15: 1500, 14: 0, 28: 2500}


def test_parser_qp_byte_that_looks_like_text_is_still_a_pulse():
    # 46 is '.', 43 is '+', 13 is CR: binary QP bytes must never be read as Q / VER answers.
    parser = ReplyParser()
    parser.expect(QueryPulses((1, 2, 3)))
    parser.expect(QueryMoving())
    assert parser.feed(bytes([46, 43, 13]) + b"+") == [PulsesReply({1: 460, 2: 430, 3: 130}),
                                                       MovingReply(True)]


def test_parser_version_string_up_to_cr():
    parser = ReplyParser()
    parser.expect(QueryVersion())
    parser.expect(QueryMoving())
    assert parser.feed(b"SSC32-V2") == []
    assert parser.feed(b".50USB\r.") == [VersionReply("SSC32-V2.50USB"), MovingReply(False)]


def test_parser_mixed_sequence_in_one_chunk():
    parser = ReplyParser()
    for command in (QueryVersion(), QueryPulses((15,)), GroupMove((ServoMove(15, 900),)), QueryMoving()):
        parser.expect(command)
    assert parser.feed(b"SSC32-V2.50USB\r" + bytes([90]) + b"+") == [
        VersionReply("SSC32-V2.50USB"), PulsesReply({15: 900}), MovingReply(True)]


def test_parser_rejects_a_bad_q_answer_and_recovers_after_reset():
    parser = ReplyParser()
    parser.expect(QueryMoving())
    with pytest.raises(RemoteProtocolError):
        parser.feed(b"x")
    parser.reset()
    parser.expect(QueryMoving())
    assert parser.feed(b".") == [MovingReply(False)]


def test_parser_rejects_endless_version_text():
    parser = ReplyParser()
    parser.expect(QueryVersion())
    with pytest.raises(RemoteProtocolError):
        parser.feed(b"x" * 100)


def test_parser_unexpected_bytes():
    with pytest.raises(RemoteProtocolError):
        ReplyParser().feed(b"+")
