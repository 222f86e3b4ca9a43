"""`armhand arm jog` in a real terminal (a pty the test types into), against the arm server on
the CR1 simulator: refused without CNTL/servo or with someone else's lease (nothing sent),
joint and tool-frame steps, a taught pose written into a copy of the cell file with the rest
of it kept, the urgent stop key, and the speed put back at exit."""

from __future__ import annotations

import asyncio
import re
import tomllib
from importlib import resources

import numpy as np
import pytest

from armhand.client.lease import lease
from armhand.kinematics.transforms import xyzabc_to_matrix
from tests.bringup.pty_terminal import CLI, PtyTerminal
from tests.fixtures.arm_cell import PREFIX, READY_Q, arm_cell
from tests.fixtures.zenoh_helpers import cli_flags

READY = re.escape(", ".join(f"{v:.2f}" for v in READY_Q))


def cell_copy(tmp_path):
    text = resources.files("armhand.coordinator").joinpath("data/cell.toml").read_text(encoding="utf-8")
    path = tmp_path / "cell.toml"
    path.write_text(text)
    return path, text


async def accepted(cell, op: str, after: int, timeout: float = 30.0) -> dict:
    """The arm server's `accepted` event of `op` (the move is on its way)."""
    async with asyncio.timeout(timeout):
        while True:
            for event in cell.events[after:]:
                if event["kind"] == "accepted" and event.get("op") == op:
                    return event
            await asyncio.sleep(0.01)


@pytest.mark.timeout(300)
async def test_jog_refuses_then_steps_teaches_and_stops(tmp_path, zenoh_endpoint):
    cell_file, original = cell_copy(tmp_path)
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        argv = [*CLI, "arm", "jog", "--cell", str(cell_file), "--speed", "50", "--step", "5", "--step-mm", "10",
                "--prefix", PREFIX, *cli_flags(cell.endpoint)]

        mark = cell.mark()
        async with PtyTerminal(argv) as term:
            await term.expect(r"refused: the jog moves nothing without .*`armhand arm cntl on`.*`armhand arm servo on`")
            assert await term.exit_code() == 1
        assert cell.command_lines_since(mark) == []  # not a byte but the polls
        await cell.ready()
        mark = cell.mark()
        async with lease(cell.client, "operator-1", devices=("arm",)), PtyTerminal(argv) as term:
            await term.expect(r"refused \(forbidden\): .*'operator-1'.*run it again")
            assert await term.exit_code() == 3  # not allowed: another holds the lease
        assert cell.command_lines_since(mark) == []

        async with PtyTerminal(argv) as term:
            await term.expect(rf"\[joint J1\] step 5 deg, speed 50 % \| q \[{READY}\]")
            term.type("++")
            await term.expect(r"q \[10\.00, 30\.00, 100\.00, 0\.00, 45\.00, 0\.00\]")
            assert await cell.arm.get_joints() == pytest.approx([10, 30, 100, 0, 45, 0], abs=0.01)

            before = (await cell.arm.get_position()).pose
            term.type("t3-")  # the tool frame's Z, one 10 mm step back
            await term.expect(r"\[tool Z\] step 10 mm, speed 50 % \| q \[(?!10\.00, 30\.00, 100\.00, 0\.00)")
            after = (await cell.arm.get_position()).pose
            tool_z = xyzabc_to_matrix(np.array(before))[:3, 2]
            assert np.array(after[:3]) - np.array(before[:3]) == pytest.approx(-10 * tool_z, abs=0.05)
            assert after[3:] == pytest.approx(before[3:], abs=0.01)

            term.type("pbad/name\r")
            await term.expect(r"not saved: 'bad/name' is not a pose name")
            term.type("ptaught\r")
            await term.expect(r"pose 'taught' added in .*cell\.toml: q = \[")
            taught = await cell.arm.get_joints()

            # Slowest speed, a 30 deg step, and the stop key while it runs.
            seen = len(cell.events)
            term.type("j1<<<<<\x1b[A\x1b[A+")
            await accepted(cell, "mvj", after=seen)
            term.type(" ")
            await term.expect(r"STOPPED")
            await term.expect(r"\[joint J1\] step 30 deg, speed 1 % \| q \[(?!10\.00)")
            j1 = (await cell.arm.get_joints())[0]
            assert 10 < j1 < 39, j1  # stopped on the way to 40
            term.type("q")
            assert await term.exit_code() == 0
            assert "speed (OVRD) back to 100 %" in term.screen
        assert (await cell.arm.state())["ovrd"] == 100

    written = tomllib.loads(cell_file.read_text())
    assert written["poses"]["taught"] == {"q": pytest.approx(taught, abs=0.001)}
    del written["poses"]["taught"]
    assert written == tomllib.loads(original)  # nothing else changed
    text = cell_file.read_text()
    assert "# A pose is either joints (q: a MVJ) or a MELFA vector (target: a MOV, optional flag)." in text
    assert re.search(r"^taught = \{ q = \[.*\] \}  # taught by jog: pose \[.*\] FL1 \d", text, re.M)
