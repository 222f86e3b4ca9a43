"""`armhand bench load`: the cell on simulators under load.

The cell comes up as `armhand up --sim` brings it up: CR1 and SSC-32 simulators on ptys,
the arm, hand, kinematics and coordinator services, each its own process, joined by a
router; here the router is its own process too (`armhand router`), so the memory of every
process of the cell can be read from /proc apart from this one's, and the simulated camera
is left out (nothing in the mix uses vision). Then N subscribers
(separate processes, `armhand.tools.load.subscriber`) count every state and event by
its stamps, while M commanding clients (each its own Zenoh session, in this process) send
the mix of `load_commanders` for the given time. The report (load_report) has the state
rates delivered against published, drops and `seq` gaps per subscriber, the event gaps,
each op's latency and refusals, whether every request got exactly one reply, and each
service's RSS at the start, middle and end of the run.

    uv run armhand bench load --duration 60
    uv run python -m armhand.tools.load.run 60
"""

from __future__ import annotations

import asyncio
import json
import os
import sys
import time

from armhand.cell.supervisor import Supervisor, start_simulated_cell
from armhand.client.cell import Cell
from armhand.client.connection import open_node
from armhand.tools.load.commanders import READY_Q, run_commander
from armhand.tools.load.process_memory import MemorySampler
from armhand.tools.load.report import build_report, format_rows

PREFIX = "armhand-load"
READY_TIMEOUT_S = 60.0


async def _spawn_subscriber(prefix: str, endpoint: str) -> asyncio.subprocess.Process:
    return await asyncio.create_subprocess_exec(
        sys.executable, "-m", "armhand.tools.load.subscriber", "--prefix", prefix, "--connect", endpoint,
        stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
    )  # fmt: skip


async def _wait_ready(subscriber: asyncio.subprocess.Process) -> None:
    line = await subscriber.stdout.readline()
    if line.strip() != b"ready":
        error = (await subscriber.stderr.read()).decode(errors="replace")
        raise RuntimeError(f"a load subscriber did not start: {line!r} {error[-2000:]}")


async def _read_report(subscriber: asyncio.subprocess.Process) -> dict:
    out, err = await subscriber.communicate()
    lines = out.decode().strip().splitlines()
    if subscriber.returncode != 0 or not lines:
        raise RuntimeError(
            f"a load subscriber failed ({subscriber.returncode}): {err.decode(errors='replace')[-2000:]}"
        )
    return json.loads(lines[-1])


async def _prepare_arm(cell: Cell, timeout: float = 60.0) -> None:
    """Both devices on the line, the arm enabled and at the pose the mix moves around, the
    hand's servos positioned (the simulated SSC-32 starts as just powered up)."""
    async with asyncio.timeout(timeout):
        while not (
            (await cell.arm.state(timeout)).get("connected") and (await cell.hand.state(timeout)).get("connected")
        ):
            await asyncio.sleep(0.1)
        await cell.arm.cntl(True)
        await cell.arm.servo(True)
        await cell.arm.mvj(list(READY_Q))
        await cell.hand.home()
        await cell.arm.wait_stop(timeout_s=30)
        await cell.hand.wait_stop(timeout_s=30)


async def _load(duration_s: float, subscribers: int, commanders: int, prefix: str) -> dict:
    began = time.monotonic()
    supervisor = Supervisor(prefix, log_level="warning")
    endpoint = supervisor.endpoint
    processes: list[asyncio.subprocess.Process] = []
    setup: Cell | None = None
    # The subscribers start with the cell (they wait for its router): start-up is CPU-bound
    # on a small machine, and this keeps the whole test within its time.
    cell_up = asyncio.ensure_future(start_simulated_cell(supervisor, router_process=True))
    try:
        processes = list(await asyncio.gather(*(_spawn_subscriber(prefix, endpoint) for _ in range(subscribers))))
        await cell_up
        cell_up_s = time.monotonic() - began
        setup = Cell(
            await open_node(
                prefix=prefix, connect=[endpoint], multicast_scouting=False, mode="client", name="load-setup"
            )
        )
        await _prepare_arm(setup)
        async with asyncio.timeout(READY_TIMEOUT_S):
            await asyncio.gather(*(_wait_ready(p) for p in processes))
        bring_up_s = time.monotonic() - began
        sampler = MemorySampler({child.name: child.process.pid for child in supervisor.children})
        for process in processes:
            process.stdin.write(b"go\n")
            await process.stdin.drain()
        started = time.monotonic()
        until = started + duration_s
        clients = (run_commander(prefix, endpoint, seed, until) for seed in range(commanders))
        _, *timed = await asyncio.gather(sampler.run(until), *clients)
        load_s = time.monotonic() - started
        for process in processes:
            process.stdin.close()
        reports = await asyncio.gather(*(_read_report(p) for p in processes))
        crashed = [f"{c.name} (exit {c.process.returncode})" for c in supervisor.crashed()]
    finally:
        if not cell_up.done():
            cell_up.cancel()
        for process in processes:
            if process.returncode is None:
                process.kill()
                await process.wait()
        if setup is not None:
            setup.close()
        await supervisor.stop()
    torn_down_s = time.monotonic() - began - bring_up_s - load_s
    return build_report(prefix=prefix, duration_s=load_s, bring_up_s=bring_up_s, cell_up_s=cell_up_s,
                        torn_down_s=torn_down_s, commanders=commanders, subscriber_reports=reports,
                        timed=[t for client in timed for t in client],
                        memory=sampler.summary(), crashed=crashed)  # fmt: skip


def run_load_bench(duration_s: float = 60.0, subscribers: int = 10, commanders: int = 5, prefix: str = PREFIX) -> dict:
    return asyncio.run(_load(duration_s, subscribers, commanders, prefix))


__all__ = ["format_rows", "run_load_bench"]

if __name__ == "__main__":
    print(format_rows(run_load_bench(float(sys.argv[1]) if len(sys.argv) > 1 else 60.0)))
