"""Steps the cell tests share: make the arm ready, a slow synchronised sequence, wait
until both devices move."""

from __future__ import annotations

import asyncio

from armhand.tools.bench.coord import POSES
from armhand.tools.sim_harness import SimulatedCellHarness

SLOW = [[-20.0, 40.0, 90.0, 0.0, 45.0, 0.0], [30.0, 20.0, 110.0, 20.0, 30.0, 30.0]]


async def ready(cell: SimulatedCellHarness, jovrd: int = 100) -> None:
    arm = cell.client.arm
    await arm.cntl(True)
    await arm.servo(True)
    await arm.jovrd(jovrd)
    await arm.mvj(POSES[0])
    await arm.wait_stop()


def slow_sequence(name: str, steps: int = 4) -> dict:
    return {"name": name, "steps": [
        {"name": f"leg {i + 1}", "arm": {"op": "mvj", "target": SLOW[i % 2]}, "shape": ("power", "open")[i % 2]}
        for i in range(steps)
    ]}  # fmt: skip


async def wait_moving(cell: SimulatedCellHarness) -> None:
    async with asyncio.timeout(10):
        while not (cell.cr1.snapshot().moving and cell.ssc32.moving):
            await asyncio.sleep(0.01)


async def wait_still(cell: SimulatedCellHarness, device: str, timeout: float) -> float:
    """Seconds until `device` ('arm' or 'hand') stands still, as its simulator sees it."""
    loop = asyncio.get_running_loop()
    started = loop.time()
    async with asyncio.timeout(timeout):
        while cell.cr1.snapshot().moving if device == "arm" else cell.ssc32.moving:
            await asyncio.sleep(0.01)
    return loop.time() - started
