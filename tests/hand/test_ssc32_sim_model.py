"""The simulator's parser and servo model, with made-up times (no pty, exact numbers)."""

import pytest

from armhand.hand import protocol
from armhand.hand.simulator.model import SG90_OWN_SPEED_US_PER_S, Ssc32Model, firmware_clamp
from armhand.hand.simulator.parser import (
    SimGroupMove,
    SimQueryMoving,
    SimQueryPulses,
    SimServoTarget,
    SimStop,
    SimVersion,
    Ssc32LineReader,
    parse_line,
)


def run(model, text, now):
    """Feed one or more CR-terminated lines at time `now`; return the concatenated replies."""
    reader = Ssc32LineReader()
    replies = b""
    for line in reader.feed(text.encode() if isinstance(text, str) else text):
        if line.command is not None:
            replies += model.execute(line.command, now)
    return replies


# -- parser ---------------------------------------------------------------------------------

def test_parse_commands():
    assert parse_line(b"#15P1500#16P1600S200T3000") == SimGroupMove(
        (SimServoTarget(15, 1500, None), SimServoTarget(16, 1600, 200)), 3000)
    assert parse_line(b"Q") == SimQueryMoving()
    assert parse_line(b"QP5QP31") == SimQueryPulses((5, 31))
    assert parse_line(b"VER") == SimVersion()
    assert parse_line(b"STOP 7") == SimStop(7)


def test_parse_is_case_insensitive_and_ignores_spaces():
    assert parse_line(b" # 15 p 1500 s 100 t 20 ") == SimGroupMove((SimServoTarget(15, 1500, 100),), 20)
    assert parse_line(b"qp 5 qp 6") == SimQueryPulses((5, 6))
    assert parse_line(b"ver") == SimVersion()
    assert parse_line(b"stop28") == SimStop(28)


@pytest.mark.parametrize("garbage", [
    b"", b"hello", b"#", b"#15", b"#15P", b"#15S100", b"#32P1500", b"#15P3001", b"#15P1500T65536",
    b"#15P1500X", b"T100", b"QP", b"QP32", b"QPX", b"STOP", b"STOP 32", b"QQ", b"VERSION",
    b"#15P1500T100#16P1500", b"\xff\xfe", b"#15P-100", b"#15P15.5",
])
def test_garbage_is_not_a_command(garbage):
    assert parse_line(garbage) is None


def test_line_reader_splits_at_cr_and_honours_escape():
    reader = Ssc32LineReader()
    assert reader.feed(b"VE") == []
    lines = reader.feed(b"R\rQ\r#1P15\x1b#2P1500\r")
    assert [line.raw for line in lines] == [b"VER", b"Q", b"#2P1500"]
    assert lines[2].command == SimGroupMove((SimServoTarget(2, 1500, None),), None)


def test_line_reader_drops_overlong_lines():
    reader = Ssc32LineReader()
    (line,) = reader.feed(b"Q" * 2000 + b"\r")
    assert line.command is None
    assert reader.feed(b"Q\r")[0].command == SimQueryMoving()


def test_driver_encoding_means_the_same_to_the_simulator():
    # Two independent implementations must agree on every command the driver can send.
    move = protocol.GroupMove((protocol.ServoMove(15, 1300, 750), protocol.ServoMove(28, 2000)), 1500)
    assert parse_line(protocol.encode(move).rstrip(b"\r")) == SimGroupMove(
        (SimServoTarget(15, 1300, 750), SimServoTarget(28, 2000, None)), 1500)
    assert parse_line(protocol.encode(protocol.QueryPulses((15, 28))).rstrip(b"\r")) == \
        SimQueryPulses((15, 28))
    assert parse_line(protocol.encode(protocol.StopServo(9))[:-1]) == SimStop(9)
    assert parse_line(protocol.encode(protocol.QueryMoving())[:-1]) == SimQueryMoving()
    assert parse_line(protocol.encode(protocol.QueryVersion())[:-1]) == SimVersion()


# -- model ----------------------------------------------------------------------------------

def test_firmware_clamp():
    assert [firmware_clamp(p) for p in (0, 1, 499, 500, 1500, 2500, 2501, 3000)] == \
        [0, 500, 500, 500, 1500, 2500, 2500, 2500]


def test_first_move_jumps_then_moves_ramp():
    model = Ssc32Model()
    run(model, "#1P1000T5000\r", now=0.0)
    assert model.pulses(0.0) == {1: 1000}  # no known start: jump
    assert not model.is_moving(0.0)
    run(model, "#1P2000T1000\r", now=10.0)
    assert model.pulse(1, 10.0) == 1000
    assert model.pulse(1, 10.25) == pytest.approx(1250)
    assert model.pulse(1, 10.5) == pytest.approx(1500)
    assert model.is_moving(10.99) and not model.is_moving(11.0)
    assert model.pulse(1, 20.0) == 2000


def test_group_move_starts_and_ends_together_slowest_servo_sets_duration():
    model = Ssc32Model(initial_pulses={1: 1000, 2: 1000, 3: 1000})
    # T = 1 s; servo 2 at S=500 needs 2 s for 1000 us; servo 3 has no S: follows T.
    run(model, "#1P1500#2P2000S500#3P1100T1000\r", now=0.0)
    assert model.last_move_duration_s == pytest.approx(2.0)
    assert model.pulses(1.0) == {1: 1250, 2: 1500, 3: 1050}
    assert model.moving_channels(1.99) == [1, 2, 3]
    assert model.moving_channels(2.0) == []


def test_time_longer_than_speed_wins():
    model = Ssc32Model(initial_pulses={1: 1000})
    run(model, "#1P1100S1000T3000\r", now=0.0)  # S alone: 0.1 s; T: 3 s
    assert model.last_move_duration_s == pytest.approx(3.0)


def test_no_speed_no_time_uses_the_servos_own_speed():
    model = Ssc32Model({5: 5000.0}, initial_pulses={5: 1000, 6: 1000})
    run(model, "#5P2000\r", now=0.0)
    assert model.last_move_duration_s == pytest.approx(0.2)
    run(model, "#6P2000\r", now=1.0)  # unlisted channel: SG90 speed
    assert model.last_move_duration_s == pytest.approx(1000 / SG90_OWN_SPEED_US_PER_S)
    assert SG90_OWN_SPEED_US_PER_S == pytest.approx(60 / 0.14 * 2000 / 180)


def test_t0_without_speed_jumps():
    model = Ssc32Model(initial_pulses={1: 1000})
    run(model, "#1P2000T0\r", now=0.0)
    assert model.pulses(0.0) == {1: 2000} and not model.is_moving(0.0)


def test_new_move_starts_from_the_interpolated_position():
    model = Ssc32Model(initial_pulses={1: 1000, 2: 1000})
    run(model, "#1P2000#2P2000T1000\r", now=0.0)
    run(model, "#1P1000T1000\r", now=0.5)  # channel 1 reverses from 1500; channel 2 carries on
    assert model.pulse(1, 0.5) == pytest.approx(1500)
    assert model.pulse(1, 1.0) == pytest.approx(1250)
    assert model.pulse(2, 1.0) == pytest.approx(2000)
    assert model.pulse(1, 1.5) == pytest.approx(1000)


def test_clamping_and_pulse_off():
    model = Ssc32Model()
    run(model, "#1P1#2P3000#3P1500\r", now=0.0)
    assert model.pulses(0.0) == {1: 500, 2: 2500, 3: 1500}
    run(model, "#3P0\r", now=1.0)
    assert 3 not in model.pulses(1.0)
    assert run(model, "QP3\r", now=1.0) == bytes([0])
    run(model, "#3P2000T1000\r", now=2.0)  # position unknown again after P0: jumps
    assert model.pulses(2.0)[3] == 2000


def test_stop_freezes_one_servo():
    model = Ssc32Model(initial_pulses={1: 1000, 2: 1000})
    run(model, "#1P2000#2P2000T1000\r", now=0.0)
    run(model, "STOP 1\r", now=0.25)
    assert model.pulse(1, 0.9) == pytest.approx(1250)
    assert model.is_moving(0.9)  # channel 2 still moving
    assert model.pulse(2, 1.0) == 2000
    assert not model.is_moving(1.0)


def test_replies():
    model = Ssc32Model(initial_pulses={1: 1000})
    assert run(model, "VER\r", now=0.0) == b"SSC32-V2.50USB\r"
    assert run(model, "Q\r", now=0.0) == b"."
    run(model, "#1P2000T1000\r", now=0.0)
    assert run(model, "Q\rQP1QP2\r", now=0.5) == b"+" + bytes([150, 0])
    assert run(model, "Q\r", now=1.0) == b"."
    assert run(model, "#1P1505T0\rQP1\r", now=2.0) == bytes([151])  # /10, rounded
