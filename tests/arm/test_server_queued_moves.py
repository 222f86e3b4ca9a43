"""A move queued behind a running one (mode `wait`), as the CR1 simulator saw it: its
variable is written while the running move runs, its statement goes as soon as a DSTATE
showed the end (no JPOSF in between), and the line keeps the manual's 100 ms between
messages for as long as a move runs."""

from __future__ import annotations

import asyncio
import itertools

import pytest

from tests.fixtures.arm_cell import READY_Q, arm_cell

pytestmark = pytest.mark.timeout(180)

TARGETS = ([25.0, 20.0, 110.0, 10.0, 35.0, 20.0], READY_Q, [-20.0, 40.0, 90.0, 0.0, 45.0, 0.0])


def _literal(q: list[float]) -> str:
    return "(" + ",".join(f"{v:.3f}" for v in q) + ")"


def _word(text: str) -> str:
    return text.split(";", 2)[-1]


async def test_queued_moves_go_back_to_back_and_the_line_keeps_its_spacing(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready(jovrd=40)
        first_line = len(cell.sim.received)
        first_motion = len(cell.sim.controller.motions)
        await cell.arm.mvj(TARGETS[0])
        replies = await asyncio.gather(*(cell.arm.mvj(target, mode="wait") for target in TARGETS[1:]))
        assert all(reply.predicted_s > 0 for reply in replies)
        await cell.arm.wait_stop(timeout_s=20)
        lines = list(cell.sim.received)[first_line:]
        motions = [(cell.sim.loop_time_of(m.started_at), cell.sim.loop_time_of(m.ended_at))
                   for m in list(cell.sim.controller.motions)[first_motion:]]
        assert len(motions) == len(TARGETS)
        statements = [line for line in lines if _word(line.text).startswith("EXECMOV")]
        assert len(statements) == len(TARGETS)
        for (_, end), statement in zip(motions, statements[1:], strict=False):
            # The queued move's statement came after the end, as soon as a DSTATE showed it:
            # no JPOSF in between (at most the move's own variable).
            assert statement.complete_at >= end
            between = [_word(line.text) for line in lines if end < line.complete_at < statement.complete_at]
            assert between and between[0] == "DSTATE", between
            assert all(word == "DSTATE" or word.startswith("EXECJAH1=") for word in between), between
        # The second move's variable went while the first move ran (the first in line writes
        # ahead; the third, queued behind the second, shares the variable and waits).
        start, end = motions[0]
        assert any(start < line.complete_at < end and _word(line.text) == f"EXECJAH1={_literal(TARGETS[1])}"
                   for line in lines), [line.text for line in lines]
        # While a move runs, >= 100 ms from each message's start to the next one's.
        moving = 0
        for previous, line in itertools.pairwise(lines):
            if any(start < line.written_at < end for start, end in motions):
                moving += 1
                assert line.written_at - previous.written_at >= 0.1 - 0.005, (previous.text, line.text)
        assert moving >= 3 * len(TARGETS)
        # And the server said each move was done before the next was accepted.
        kinds = [e["kind"] for e in cell.events if e["kind"] in ("accepted", "done")][-2 * len(TARGETS):]
        assert kinds == ["accepted", "done"] * len(TARGETS)
