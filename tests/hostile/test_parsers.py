"""Raw-byte fuzzing of the protocol cores' parsers: arbitrary input never crashes or hangs.

Each parser may raise only its documented protocol error (arm driver: RemoteProtocolError;
hand driver: RemoteProtocolError; CR1 simulator: MelfaSyntaxError) and must return within
a bounded time. The simulators' line readers never raise at all.

Modest example counts by default; ``ARMHAND_HOSTILE_EXAMPLES=10000 uv run pytest
tests/hostile`` scales every property to at least 10,000 inputs (see hostile_settings.py).
"""

from __future__ import annotations

import contextlib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from armhand.arm.protocol import (
    Conversation,
    Exchange,
    GarbledReply,
    QueryAlarm,
    QueryErrorMessage,
    QueryJoints,
    QueryPosition,
    QueryState,
    RemoteProtocolError,
    Servo,
    parse_alarm,
    parse_error_message,
    parse_joints,
    parse_position,
    parse_reply,
    parse_state,
)
from armhand.arm.simulator.controller import CR1Controller
from armhand.arm.simulator.melfa_syntax import (
    MelfaSyntaxError,
    parse_expression,
    parse_request,
    parse_statement,
)
from armhand.hand import protocol as ssc
from armhand.hand.simulator.parser import Ssc32LineReader, parse_line
from tests.hostile.hostile_settings import TIMEOUT_S, bounded, hostile

pytestmark = pytest.mark.timeout(TIMEOUT_S)

LIMIT_S = 5.0  # a hang or a quadratic blow-up, not a speed claim (those live in `armhand bench`)

# -- generators: raw bytes, and near-miss text built from the protocols' own alphabet ----

PPOSF = "X;535.21;Y;-0.03;Z;779.78;A;-89.97;B;0.03;C;0.00;;7,0;50;0.00;00000000"
JPOSF = "J1;10.90;J2;70.76;J3;64.16;J4;-160.00;J5;40.06;J6;-183.40;;****,****;20;30.28;00000000"
ARM_SAMPLES = [PPOSF, JPOSF, "A1060;1;0", "E1004220;1;0", "0101", "4220;L", "0", "", "Cannot execute"]
ARM_ALPHABET = "0123456789abcdefABCDEFXYZJLQoKeRr;,.-+*e \t\r\nnaninf\x00\xff"


def _mutate(sample: str, edits: list[tuple[int, int, str]]) -> str:
    text = sample
    for kind, position, char in edits:
        if not text:
            text = char
            continue
        i = position % (len(text) + 1)
        if kind == 0:
            text = text[:i] + char + text[i:]
        elif kind == 1:
            text = text[:i] + text[i + 1:]
        else:
            text = text[:i] + char + text[i + 1:]
    return text


def near_miss(samples: list[str], alphabet: str):
    """Valid samples with a few characters inserted, deleted or replaced, or random text."""
    edit = st.tuples(st.integers(0, 2), st.integers(0, 400), st.sampled_from(alphabet))
    mutated = st.builds(_mutate, st.sampled_from(samples), st.lists(edit, max_size=6))
    return mutated | st.text(alphabet=alphabet, max_size=120) | st.text(max_size=60)


arm_text = near_miss(ARM_SAMPLES, ARM_ALPHABET)
arm_line = (
    st.binary(max_size=300)
    | st.builds(lambda prefix, body: (prefix + body).encode("utf-8") + b"\r",
                st.sampled_from(["QoK", "Qok", "QeR", "Qer", "", "Q"]), arm_text)
)


# -- the arm driver's reply parsers ---------------------------------------------------


@hostile(400)
@given(arm_line)
def test_parse_reply_raises_only_remote_protocol_error(line):
    with bounded(LIMIT_S, line):
        try:
            parse_reply(line)
        except RemoteProtocolError as error:
            assert str(error)


@hostile(300)
@given(st.sampled_from([parse_state, parse_position, parse_joints, parse_alarm]), arm_text)
def test_payload_parsers_raise_only_remote_protocol_error(parse, payload):
    with bounded(LIMIT_S, payload):
        try:
            parse(payload)
        except RemoteProtocolError as error:
            assert str(error)


@hostile(200)
@given(st.integers(-(2**40), 2**40), arm_text)
def test_parse_error_message_raises_only_remote_protocol_error(no, payload):
    with contextlib.suppress(RemoteProtocolError):
        parse_error_message(no, payload)


QUERIES = [QueryState, QueryPosition, QueryJoints, QueryAlarm, lambda: QueryErrorMessage(5640), lambda: Servo(True)]


@hostile(300)
@given(st.lists(st.tuples(st.sampled_from(QUERIES), st.lists(arm_line, max_size=4)), max_size=6),
       st.binary(max_size=5000))
def test_conversation_receive_never_raises(script, flood):
    """Send queries, feed arbitrary chunks (and a flood without CR): only events, no exception."""
    conversation = Conversation()
    with bounded(LIMIT_S * 2, script):
        for make, chunks in script:
            if conversation.idle:
                conversation.send(make())
            for chunk in chunks:
                events = conversation.receive(chunk)
                assert all(isinstance(e, Exchange | GarbledReply) for e in events)
        events = conversation.receive(flood.replace(b"\r", b""))
        assert all(isinstance(e, Exchange | GarbledReply) for e in events)
        assert len(conversation._buffer) <= 4096 + len(flood)


# -- the hand driver's reply parser ----------------------------------------------------

HAND_QUERIES = st.one_of(
    st.just(ssc.QueryMoving()),
    st.just(ssc.QueryVersion()),
    st.lists(st.integers(0, 31), min_size=1, max_size=32, unique=True).map(lambda c: ssc.QueryPulses(tuple(c))),
)


@hostile(400)
@given(st.lists(st.tuples(st.lists(HAND_QUERIES, max_size=4), st.binary(max_size=200)), max_size=8))
def test_hand_reply_parser_raises_only_remote_protocol_error(script):
    parser = ssc.ReplyParser()
    with bounded(LIMIT_S, script):
        for commands, chunk in script:
            for command in commands:
                parser.expect(command)
            try:
                replies = parser.feed(chunk)
                assert all(isinstance(r, ssc.MovingReply | ssc.PulsesReply | ssc.VersionReply) for r in replies)
            except ssc.RemoteProtocolError as error:
                assert str(error)
                parser.reset()


# -- the CR1 simulator's own parser and controller -------------------------------------

MELFA_SAMPLES = [
    "1;1;CNTLON", "1;9;PPOSF", "1;1;ERRORMES5640", "1;1;EXECMOV P1", "1;1;EXECMVS P1*P3",
    "1;1;EXECP1=(300.000,-100.000,400.000,180.000,0.000,180.000)(7,0)", "1;1;EXECP0=P_CURR",
    "1;1;EXECMVR P1,P2,P3", "1;1;EXECSPD 100", "1;1;EXECACCEL 100,100", "1;1;EXECTOOL (0,0,120,0,0,0)",
    "1;1;EXECJ1=(0,0,90,0,90,0)", "1;1;EXECMOV J1", "1;1;DSTATE",
]
MELFA_ALPHABET = "0123456789;,.-+*=()PJ_ CURRMOVSEXECSPDACCELTOOLBASE\t\xb2\u0663\x00\xff"
melfa_text = near_miss(MELFA_SAMPLES, MELFA_ALPHABET) | st.binary(max_size=300).map(lambda b: b.decode("latin-1"))


@hostile(400)
@given(melfa_text)
def test_melfa_parsers_raise_only_melfa_syntax_error(line):
    with bounded(LIMIT_S, line):
        for parse in (parse_request, parse_statement, parse_expression):
            try:
                parse(line)
            except MelfaSyntaxError as error:
                assert str(error)
        statement = line.split(";", 2)[-1][4:]
        with contextlib.suppress(MelfaSyntaxError):
            parse_statement(statement)


@hostile(300)
@given(st.lists(melfa_text, max_size=8))
def test_cr1_controller_answers_every_line(lines):
    """The simulated controller answers every line with QoK/Qok/QeR/Qer and never raises."""
    controller = CR1Controller()
    now = 0.0
    with bounded(LIMIT_S * 2, lines):
        for line in lines:
            now += 0.05
            answer = controller.handle(line, now)
            assert answer[:3] in ("QoK", "Qok", "QeR", "Qer"), (line, answer)


# -- the SSC-32 simulator's own parser --------------------------------------------------

SSC_SAMPLES = ["#0P1500T1000", "#0P1500S100#1P900", "Q", "VER", "QP15QP14", "STOP3", "#31P2500", "#5 P1500 T65535"]
SSC_ALPHABET = "#0123456789PSTQVERSTOP \t\n\x1b\x00\xff"
ssc_bytes = (
    st.binary(max_size=400)
    | near_miss(SSC_SAMPLES, SSC_ALPHABET).map(lambda t: t.encode("utf-8") + b"\r")
)


@hostile(400)
@given(st.lists(ssc_bytes, max_size=8))
def test_ssc32_simulator_reader_never_raises(chunks):
    reader = Ssc32LineReader()
    with bounded(LIMIT_S, chunks):
        for chunk in chunks:
            reader.feed(chunk)
            for raw in chunk.split(b"\r"):
                parse_line(raw)


def test_a_superscript_digit_is_a_syntax_error():
    """Regression (found by the property above): '²' (latin-1 0xB2, as the CR1 simulator
    decodes its input) passed str.isdigit and int() then raised a bare ValueError."""
    for line in ("\xb21;1;CNTLON", "1;\xb9;CNTLON", "1;1;EXECP1=(1,2,3,4,5,6)(\xb2,0)"):
        try:
            parse_request(line)
            parse_statement(line.split(";", 2)[2][4:])
        except MelfaSyntaxError:
            pass
    assert CR1Controller().handle("\xb21;1;CNTLON", 0.0).startswith("QeR")
