"""`armhand bench rest`: what the cell costs when nobody asks it for anything.

The cell comes up as `armhand up --sim` brings it up (CR1 and SSC-32 simulators on ptys,
the arm, hand, kinematics and coordinator services, the simulated camera), except that the
router runs as its own process (`armhand router`) so that this process's own work (the
subscriber counting states) is not charged to any of them. Once every service is alive and
both devices are connected, and start-up work has finished (kernels may load in the
background after "alive": no process above SETTLED_BELOW of a core over a second), each
process's CPU (utime + stime of all its threads, /proc/<pid>/stat) is read over the window
together with the arm's and the hand's state rates as a subscriber receives them.

The goal (issue: CPU at rest) is at most 2 % of one core for each process, at the state
rates the devices keep anyway (the rates are printed next to it: a server that publishes
less would look cheaper for the wrong reason).

Two stand-ins run in the same window (rest_floor): a bare asyncio process that polls a
stand-in line (`cat`) and publishes at the hand server's state rate, and one following the
hand's states with a callback that does nothing. They are what this machine charges for
waking and for Zenoh at those rates before any armhand code runs: the floor under the hand
server's figure and under a follower's.
"""

from __future__ import annotations

import asyncio
import os
import sys
import time

from armhand.cell.supervisor import Supervisor, start_simulated_cell
from armhand.client.cell import Cell
from armhand.client.connection import open_node

PREFIX = "armhand-bench-rest"
WINDOW_S = 10.0
# Start-up work that ends soon after "alive" (connecting the devices, the first states,
# kernels loaded after the liveliness token) is not rest: let it pass before measuring.
SETTLE_S = 3.0
# Kernels may load in the background after a service is alive (seconds of CPU): the window
# starts once no process has used more than this share of a core over a second, or after
# SETTLE_LIMIT_S in all (then the start-up still running shows in the figures).
SETTLED_BELOW = 0.10
SETTLE_LIMIT_S = 60.0
GOAL_CPU_PERCENT = 2.0
FLOOR_RATE_HZ = 100.0  # the hand server's default state rate
_TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """utime + stime of process `pid` (all its threads), in seconds."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _TICKS_PER_S


async def _wait_connected(cell: Cell, timeout: float = 60.0) -> None:
    async with asyncio.timeout(timeout):
        for device in (cell.arm, cell.hand):
            while not (await device.state(timeout)).get("connected"):
                await asyncio.sleep(0.1)


async def _measure(window_s: float, settle_s: float, prefix: str) -> dict:
    supervisor = Supervisor(prefix, log_level="warning")
    client: Cell | None = None
    floors: dict[str, asyncio.subprocess.Process] = {}
    try:
        await start_simulated_cell(supervisor, with_vision=True, router_process=True)
        node = await open_node(prefix=prefix, connect=[supervisor.endpoint], multicast_scouting=False,
                               mode="client", name="bench-rest")  # fmt: skip
        client = Cell(node)
        await _wait_connected(client)
        counts = {"arm": 0, "hand": 0}
        counting = False

        def count(device: str):
            def on_state(_key: str, _payload: bytes) -> None:
                if counting:
                    counts[device] += 1

            return on_state

        for device in counts:
            node.subscribe(node.keys.device_key(device, "state"), count(device))
        pids = {child.name: child.process.pid for child in supervisor.children if child.process is not None}
        floors = await _start_floors(supervisor.endpoint, prefix)
        pids.update({name: process.pid for name, process in floors.items()})
        settle_s = await _settle(pids, settle_s)
        counting = True
        before = {name: cpu_seconds(pid) for name, pid in pids.items()}
        started = time.monotonic()
        await asyncio.sleep(window_s)
        after = {name: cpu_seconds(pid) for name, pid in pids.items()}
        elapsed = time.monotonic() - started
        counting = False
        crashed = [child.name for child in supervisor.crashed()]
    finally:
        if client is not None:
            client.close()
        for process in floors.values():
            process.terminate()
            await process.wait()
        await supervisor.stop()
    rates = {device: n / elapsed for device, n in counts.items()}
    rows = []
    for name, pid in pids.items():
        floor = name in floors
        rate_of = "arm" if name in ("arm", "sim cr1") else "hand" if name in ("hand", "sim ssc32") else None
        percent = 100.0 * (after[name] - before[name]) / elapsed
        rows.append({"process": name, "pid": pid, "cpu_percent": percent,
                     "goal_percent": None if floor else GOAL_CPU_PERCENT,
                     "met": None if floor else percent <= GOAL_CPU_PERCENT,
                     "states_per_s": FLOOR_RATE_HZ if name == _PUBLISH_FLOOR else rates[rate_of] if rate_of else None,
                     "rate_of": "puts" if name == _PUBLISH_FLOOR else "hand" if floor else rate_of,
                     "floor": floor})  # fmt: skip
    return {"window_s": elapsed, "settle_s": settle_s, "cpu_tick_s": 1.0 / _TICKS_PER_S,
            "load_average": os.getloadavg(), "crashed": crashed, "rows": rows}  # fmt: skip


_PUBLISH_FLOOR = "floor: publisher"
_SUBSCRIBE_FLOOR = "floor: follower"


async def _start_floors(endpoint: str, prefix: str) -> dict[str, asyncio.subprocess.Process]:
    """The two stand-ins of rest_floor, connected to the cell's router."""
    common = ("--connect", endpoint)
    roles = {
        _PUBLISH_FLOOR: ("publish", "--key", f"{prefix}/bench/floor", "--rate", str(FLOOR_RATE_HZ), *common),
        _SUBSCRIBE_FLOOR: ("subscribe", "--key", f"{prefix}/hand/state", *common),
    }
    return {name: await asyncio.create_subprocess_exec(sys.executable, "-m", "armhand.tools.bench.rest_floor", *args)
            for name, args in roles.items()}


async def _settle(pids: dict[str, int], at_least_s: float) -> float:
    """Seconds waited until start-up work is over (see SETTLED_BELOW)."""
    began = time.monotonic()
    await asyncio.sleep(at_least_s)
    while time.monotonic() - began < SETTLE_LIMIT_S:
        before, started = {name: cpu_seconds(pid) for name, pid in pids.items()}, time.monotonic()
        await asyncio.sleep(1.0)
        elapsed = time.monotonic() - started
        if all(cpu_seconds(pid) - before[name] <= SETTLED_BELOW * elapsed for name, pid in pids.items()):
            break
    return time.monotonic() - began


def run_rest_bench(window_s: float = WINDOW_S, settle_s: float = SETTLE_S, prefix: str = PREFIX) -> dict:
    return asyncio.run(_measure(window_s, settle_s, prefix))


def format_rows(report: dict) -> str:
    tick_percent = 100.0 * report["cpu_tick_s"] / report["window_s"]
    lines = [
        (
            f"cell at rest (armhand up --sim, router as its own process), CPU over {report['window_s']:.1f} s "
            f"after {report['settle_s']:.1f} s of settling; resolution {tick_percent:.2f} % (one clock tick)"
        ),
        f"{'process':<18} {'CPU % core':>10} {'goal':>7}  {'met':<4} {'states/s':>9}  state rate of",
    ]
    for r in report["rows"]:
        rate = f"{r['states_per_s']:.1f}" if r["states_per_s"] is not None else "-"
        goal = "-" if r["goal_percent"] is None else "<= " + format(r["goal_percent"], "g")
        met = "-" if r["met"] is None else "yes" if r["met"] else "NO"
        lines.append(f"{r['process']:<18} {r['cpu_percent']:>10.2f} {goal:>7}  {met:<4} {rate:>9}  "
                     f"{r['rate_of'] or '-'}")
    lines.append("floor: bare asyncio + Zenoh stand-ins, no armhand code (publisher: a poll through a pipe to "
                 "`cat` and a put, at the hand's state rate; follower: receives the hand's states, callback does "
                 "nothing)")
    if report["crashed"]:
        lines.append("crashed during the run: " + ", ".join(report["crashed"]))
    return "\n".join(lines)


__all__ = ["cpu_seconds", "format_rows", "run_rest_bench"]

if __name__ == "__main__":
    print(format_rows(run_rest_bench()))
