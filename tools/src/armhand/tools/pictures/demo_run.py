"""One pick-and-place of the demo on simulators, recorded by the monitor into a file: the
same cell `armhand demo` starts, driven here so the coordinator's last state (with its
per-step predicted and measured times) comes back to the caller."""

from __future__ import annotations

import asyncio
import uuid
from pathlib import Path
from typing import Any

from armhand.cell.supervisor import Supervisor, start_simulated_cell
from armhand.client.cell import Cell
from armhand.client.connection import open_node


async def record_demo(recording: Path, label: str = "cube", timeout: float = 300.0) -> dict[str, Any]:
    """Run the pick of `label` with the monitor saving to `recording`; returns the final
    CoordState (a dict). Raises RuntimeError when the sequence does not end `done`."""
    prefix = f"armhand-pictures-{uuid.uuid4().hex[:8]}"
    supervisor = Supervisor(prefix, log_level="warning")
    cell: Cell | None = None
    try:
        await start_simulated_cell(supervisor, with_vision=True)
        await supervisor.spawn("monitor", "monitor", "--save", str(recording))
        await supervisor.wait_alive(["monitor"], timeout=60)
        cell = Cell(await open_node(prefix=prefix, connect=[supervisor.endpoint], multicast_scouting=False,
                                    mode="client", name="pictures"))  # fmt: skip
        await _wait_connected(cell)
        await cell.arm.cntl(True)
        await cell.arm.servo(True)
        accepted = await cell.coord.run(name=f"pick:{label}")
        final = await cell.coord.follow(accepted["sequence"], timeout=timeout)
        if final["state"] != "done":
            raise RuntimeError(f"the demo's sequence ended {final['state']}: {final.get('reason')}")
        return final
    finally:
        if cell is not None:
            cell.close()
        await supervisor.stop()  # the monitor flushes its file as it ends


async def _wait_connected(cell: Cell, timeout: float = 30.0) -> None:
    async with asyncio.timeout(timeout):
        while not (
            (await cell.arm.state(timeout)).get("connected") and (await cell.hand.state(timeout)).get("connected")
        ):
            await asyncio.sleep(0.1)


def step_middle_ns(final: dict[str, Any], step_name: str) -> int:
    """The moment halfway through the step `step_name`, as the recording's `time` timeline
    counts (UNIX ns): the state's own stamp `t` less its `elapsed_s` is the sequence's start."""
    start = final["t"] - final["elapsed_s"]
    for step in final.get("step_times", []):
        if step["name"] == step_name and step.get("started_s") is not None:
            return int((start + step["started_s"] + (step.get("measured_s") or 0.0) / 2.0) * 1e9)
    raise RuntimeError(f"the sequence has no started step {step_name!r}")
