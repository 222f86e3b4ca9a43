"""The sans-I/O timing cores of the hand's line: when the simulated SSC-32 receives each
line (one moment a line, back to back at the baud), and the window a synchronised start
keeps polls out of."""

from __future__ import annotations

import asyncio

import pytest

from armhand.hand.server.start_window import StartWindow
from armhand.hand.simulator.incoming_wire import IncomingWire

CHAR = 10 / 115200


def test_lines_arrive_when_their_last_byte_would_have_crossed_the_line():
    wire = IncomingWire(CHAR)
    pieces, starts = wire.arrive(b"QP1QP2\rQ\r#1P", now=1.0)
    assert [piece for _, piece in pieces] == [b"QP1QP2\r", b"Q\r", b"#1P"]
    assert [due for due, _ in pieces] == pytest.approx([1.0 + 7 * CHAR, 1.0 + 9 * CHAR, 1.0 + 12 * CHAR])
    assert [(s.at, chr(s.first)) for s in starts] == [(pytest.approx(1.0), "Q"), (pytest.approx(1.0 + 7 * CHAR), "Q"),
                                                       (pytest.approx(1.0 + 9 * CHAR), "#")]
    # Written while the first bytes are still on their way: behind them, back to back; the
    # rest of the started line is no new line.
    pieces, starts = wire.arrive(b"1500\r", now=1.0 + 2 * CHAR)
    assert pieces == [(pytest.approx(1.0 + 17 * CHAR), b"1500\r")]
    assert starts == []
    # Written after the line went quiet: from then.
    pieces, starts = wire.arrive(b"Q\r", now=2.0)
    assert pieces == [(pytest.approx(2.0 + 2 * CHAR), b"Q\r")] and starts[0].at == pytest.approx(2.0)


def test_no_line_is_handed_over_before_its_time():
    wire = IncomingWire(CHAR)
    now = 0.0
    for chunk in (b"QP15", b"QP14\r", b"Q\r", b"#15P1500T100\r"):
        for due, piece in wire.arrive(chunk, now)[0]:
            assert due >= now + len(piece) * CHAR
        now += CHAR  # the driver writes faster than the line carries


async def test_a_poll_waits_for_a_start_it_would_be_in_the_way_of_and_goes_on_after_it():
    window = StartWindow()
    loop = asyncio.get_running_loop()
    await window.keep_clear(0.01)  # nothing reserved: at once
    assert window.pauses == 0
    with window.reserve(loop.time() + 3600):  # far ahead: a poll now is off the line long before
        await window.keep_clear(0.01)
        assert window.pauses == 0
    reservation = window.reserve(loop.time() + 0.005)
    reservation.__enter__()
    poll = asyncio.create_task(window.keep_clear(0.01))
    await asyncio.sleep(0)
    assert not poll.done() and window.pauses == 1
    reservation.__exit__(None, None, None)  # the move went out
    async with asyncio.timeout(5):
        await poll
    assert window.reserved == 0
