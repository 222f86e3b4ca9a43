"""`armhand bench hand`: the hand server against the SSC-32 simulator on a real pty.

Line and latency rows are measured in one process (simulator, server and client share one
event loop, so every number includes that contention): HandState rate next to the
polling's physical maximum at the baud, while a move runs (every poll reads every servo)
and at rest (a poll reads one servo and Q, see the hand server's poll_plan); a move's
request to its first byte on the line, at the cell's state rate and polling as fast as
the line allows,
both as handed to the port and as it starts on the simulated wire (behind whatever the
server had written before), next to a Zenoh echo answered from the server's loop in the
same run; request to reply; the lead a synchronised start needs. CPU at rest is measured
on the processes a cell runs (`armhand sim ssc32`, `armhand serve hand`) at their own
state rate. Each row carries its goal (None: for reference) and the figure of this run."""

from __future__ import annotations

import asyncio
import math
import os
import socket
import tempfile
import time
from collections import deque
from pathlib import Path

import numpy as np

from armhand.client import Refused
from armhand.client.cell import Cell
from armhand.hand.calibration_file import default_calibration
from armhand.hand.protocol import GroupMove, QueryMoving, encode
from armhand.hand.server import HandServer
from armhand.hand.simulator import Ssc32Simulator
from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace

PREFIX = "armhand-bench"
STATE_HZ = 1000.0  # as fast as the line allows
CELL_STATE_HZ = 100.0  # what a cell runs (the server's default)
FIRST_BYTE_GOAL_MS = 1.5
RATE_GOAL = 0.9  # of the link maximum
CPU_GOAL_PERCENT = 2.0
SYNC_LEADS_MS = (6, 10, 15, 20, 30, 50)
SYNC_LATE_TOLERANCE_MS = 1.0  # later than the longest lead's lateness by this: the lead was short


def _endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _p(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    # A refused start counts as infinitely late: take a sample rather than interpolate with it.
    method = "higher" if any(math.isinf(v) for v in values) else "linear"
    return float(np.nanpercentile(values, q, method=method))


def _row(measure: str, value: float, unit: str, goal: str | None, met: bool | None = None,
         reference: float | None = None, reference_is: str = "") -> dict:
    return {"measure": measure, "value": value, "unit": unit, "goal": goal, "met": met,
            "reference": reference, "reference_is": reference_is}


class _InProcess:
    """Simulator, server and a client on this loop."""

    def __init__(self, baud: int) -> None:
        self.cal = default_calibration()
        self.endpoint = _endpoint()
        folder = Path(tempfile.mkdtemp(prefix="armhand-bench-"))
        self.port = str(folder / "ssc32")
        self.sim = Ssc32Simulator(baud=baud, link_path=self.port,
                                  initial_pulses=dict.fromkeys(self.cal.channels, 1500))
        self.baud = baud

    async def __aenter__(self) -> _InProcess:
        await self.sim.start()
        self.node = await Node.open(build_config(listen=[self.endpoint], multicast_scouting=False),
                                    KeySpace(PREFIX), "hand")
        self.server = HandServer(self.node, self.port, self.cal, baud=self.baud, state_hz=STATE_HZ)
        self._stop = asyncio.Event()
        self._task = asyncio.create_task(self.server.run(self._stop))
        self.cell = Cell(await Node.open(build_config(connect=[self.endpoint], multicast_scouting=False),
                                         KeySpace(PREFIX), "bench"))
        async with asyncio.timeout(20):
            while not self.server.link.connected:
                await asyncio.sleep(0.02)
        await asyncio.sleep(0.5)
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.cell.close()
        self._stop.set()
        await self._task
        self.node.close()
        await self.sim.stop()


async def _state_rate(bench: _InProcess, seconds: float, *, moving: bool) -> float:
    """HandState/s over `seconds`, at rest or while one long move runs throughout."""
    count = 0

    def on_state(_key: str, _payload: bytes) -> None:
        nonlocal count
        count += 1

    subscriber = bench.cell.node.subscribe(bench.node.keys.hand_state, on_state)
    try:
        if moving:
            poses = _poses(bench)
            await bench.cell.hand.move(poses[0], ms=0, mode="now")
            await bench.cell.hand.move(poses[1], ms=int((seconds + 1.0) * 1000), mode="now")
        await asyncio.sleep(0.3)
        count = 0
        await asyncio.sleep(seconds)
        return count / seconds
    finally:
        subscriber.undeclare()
        if moving:
            await bench.cell.hand.stop()


async def _echo(bench: _InProcess, n: int) -> list[float]:
    """Round trips (s) of an empty query answered from the server's event loop."""
    import zenoh

    loop = asyncio.get_running_loop()
    key = bench.node.keys.prefix + "/bench/echo"

    def on_query(query: zenoh.Query) -> None:  # Zenoh thread -> the server's loop, as commands go
        def answer() -> None:
            query.reply(query.key_expr, b"\x80")
            query.drop()

        loop.call_soon_threadsafe(answer)

    queryable = bench.node.session.declare_queryable(key, zenoh.handlers.Callback(on_query))
    try:
        await asyncio.sleep(0.3)
        times = []
        for _ in range(n + 5):
            await asyncio.sleep(0.005)
            start = time.monotonic()
            await bench.cell.node.request(key, b"\x80", timeout=5.0)
            times.append(time.monotonic() - start)
        return times[5:]
    finally:
        queryable.undeclare()


def _full_poll_s(bench: _InProcess) -> float:
    return bench.server.poller.plan.cycle_chars(full=True) * bench.server.framing.char_time_s


def _phase(bench: _InProcess, i: int) -> float:
    """A pause before request `i` that lands it anywhere in the poll cycle after a reply."""
    cycle_s = max(_full_poll_s(bench), bench.server.poller.period_s) + 0.003
    return 0.002 + cycle_s * ((i * 0.618034) % 1.0)


def _poses(bench: _InProcess) -> list[np.ndarray]:
    lo, hi = bench.cal.usable_lo, bench.cal.usable_hi
    poses = [lo + f * (hi - lo) for f in (0.3, 0.6)]
    for q in poses:
        q[0, :4] = 0.0
    return poses


async def _moves(bench: _InProcess, n: int) -> tuple[list[float], list[float], list[float]]:
    """Per move (s): request -> handed to the port, -> first byte started on the wire, -> reply."""
    written: list[float] = []
    bench.sim.pty.input_tap = lambda data, t: written.append(t) if data.startswith(b"#") else None
    poses = _poses(bench)
    to_port, to_wire, to_reply = [], [], []
    try:
        for i in range(n):
            written.clear()
            mark = len(bench.sim.line_starts)
            await asyncio.sleep(_phase(bench, i))
            start = time.monotonic()
            await bench.cell.hand.move(poses[i % 2], ms=0, mode="now")
            to_reply.append(time.monotonic() - start)
            to_port.append(written[0] - start if written else float("nan"))
            starts = [s.at for s in list(bench.sim.line_starts)[mark:] if s.first == ord("#")]
            to_wire.append(starts[0] - start if starts else float("nan"))
    finally:
        bench.sim.pty.input_tap = None
    return to_port, to_wire, to_reply


async def _sync_lateness(bench: _InProcess, lead_s: float, n: int) -> list[float]:
    """Per synchronised move with `start_at` `lead_s` ahead of the request: how late (s)
    its line ended on the wire after start_at (negative: early; inf: refused as already past)."""
    poses = _poses(bench)
    loop = asyncio.get_running_loop()
    char = bench.sim.framing.char_time_s
    late = []
    for i in range(n):
        await asyncio.sleep(_phase(bench, i))
        mark = len(bench.sim.line_starts)
        q = poses[i % 2]
        line = encode(GroupMove.from_pulses(bench.cal.check_joints(q).pulses, time_ms=0))
        start_at = time.time() + lead_s
        try:
            await bench.cell.hand.command("move", q=q.tolist(), ms=0, mode="now", start_at=start_at)
        except Refused:  # already past when it reached the server (a loaded machine): never on time
            late.append(math.inf)
            continue
        wall_minus_loop = time.time() - loop.time()
        starts = [s.at for s in list(bench.sim.line_starts)[mark:] if s.first == ord("#")]
        if starts:
            late.append(starts[0] + len(line) * char + wall_minus_loop - start_at)
    return late


async def _in_process(baud: int, moves: int, state_seconds: float, sync_moves: int) -> list[dict]:
    async with _InProcess(baud) as bench:
        rate_moving = await _state_rate(bench, state_seconds, moving=True)
        rate_rest = await _state_rate(bench, state_seconds, moving=False)
        echo = await _echo(bench, moves)
        bench.sim.line_starts = deque()  # unbounded while timed: positions in it stay valid
        bench.server.poller.period_s = 1.0 / CELL_STATE_HZ
        cell_port, cell_wire, _ = await _moves(bench, moves)
        bench.server.poller.period_s = 1.0 / STATE_HZ
        to_port, to_wire, to_reply = await _moves(bench, moves)
        leads = SYNC_LEADS_MS if sync_moves else ()
        sync = {lead: await _sync_lateness(bench, lead / 1e3, sync_moves) for lead in leads}
        framing = bench.server.framing
        plan = bench.server.poller.plan
        full, light = plan.full_request, plan.light_request
        # Polled as fast as the line allows, each poll goes out right behind the one before
        # while that one's answer comes back: the out-going bytes alone set the pace.
        full_max = 1 / framing.wire_time_s(full.total_bytes)
        light_max = 1 / framing.wire_time_s(light.total_bytes)
        move_line = encode(GroupMove.from_pulses(bench.cal.check_joints(_poses(bench)[0]).pulses, time_ms=0))

    move_wire_s = framing.wire_time_s(len(move_line) + len(encode(QueryMoving())) + 1)
    ms = 1e3
    cell = f"state {CELL_STATE_HZ:g}/s"
    rows = [
        _row("HandState rate", rate_moving, "msg/s", f">= {RATE_GOAL:.0%} of the link maximum",
             rate_moving >= RATE_GOAL * full_max, full_max,
             f"link maximum while a move runs: {full.pieces} QP lines of 2 servos + Q ({full.total_bytes} bytes out, "
             f"{len(plan.channels) + 1} back) at {framing}, polls back to back, each answer back while the "
             f"requests go out (the out-going bytes set the pace); measured {rate_moving / full_max:.0%}"),
        _row("HandState rate at rest", rate_rest, "msg/s", None, None, light_max,
             f"link maximum at rest: QP of one servo + Q ({light.total_bytes} bytes out, 2 back) at {framing}, "
             "back to back"),
        _row("Zenoh echo from the server's loop (p50)", _p(echo, 50) * ms, "ms", None),
        _row("Zenoh echo from the server's loop (p99)", _p(echo, 99) * ms, "ms", None),
        _row(f"move, {cell}: request -> handed to the port (p50)", _p(cell_port, 50) * ms, "ms", None),
        _row(f"move, {cell}: request -> first byte on the line (p50)", _p(cell_wire, 50) * ms, "ms", None,
             reference=_p(echo, 50) * ms, reference_is="Zenoh echo p50, same run"),
        _row(f"move, {cell}: request -> first byte on the line (p99)", _p(cell_wire, 99) * ms, "ms",
             f"<= {FIRST_BYTE_GOAL_MS} ms", _p(cell_wire, 99) * ms <= FIRST_BYTE_GOAL_MS,
             _p(echo, 99) * ms, "Zenoh echo p99, same run"),
        _row("move: request -> handed to the port (p50)", _p(to_port, 50) * ms, "ms", None),
        _row("move: request -> handed to the port (p99)", _p(to_port, 99) * ms, "ms", None),
        _row("move: request -> first byte on the line (p50)", _p(to_wire, 50) * ms, "ms", None,
             reference=_p(echo, 50) * ms, reference_is="Zenoh echo p50, same run (polling as fast as the line allows)"),
        _row("move: request -> first byte on the line (p99)", _p(to_wire, 99) * ms, "ms",
             f"<= {FIRST_BYTE_GOAL_MS} ms", _p(to_wire, 99) * ms <= FIRST_BYTE_GOAL_MS,
             _p(echo, 99) * ms, "Zenoh echo p99, same run"),
        _row("move: request -> reply (p50)", _p(to_reply, 50) * ms, "ms", None, None, move_wire_s * ms,
             f"wire time of a 16-servo move + Q at {framing}"),
        _row("move: request -> reply (p99)", _p(to_reply, 99) * ms, "ms", None, None, move_wire_s * ms, "same"),
    ]
    if sync:
        # Late by the loop's timer accuracy at any lead: the lead a start needs is the least
        # one whose lateness is within the tolerance of that floor (the longest lead's).
        floor = _p(sync[max(sync)], 50) * ms
        needed = next((lead for lead, late in sync.items()
                       if _p(late, 50) * ms <= floor + SYNC_LATE_TOLERANCE_MS), None)
        for lead, late in sync.items():
            rows.append(_row(f"synchronised start, {lead} ms lead: move line end - start_at (p99)",
                             _p(late, 99) * ms, "ms", None, None, _p(late, 50) * ms, "p50"))
        rows.append(_row("synchronised start: least lead the hand needs", float(needed or "nan"), "ms",
                         None, None, move_wire_s * ms,
                         f"wire time of the move + Q; needed: p50 late within {SYNC_LATE_TOLERANCE_MS:g} ms "
                         f"of the {max(sync)} ms lead's ({floor:.2f} ms)"))
    return rows


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def _at_rest(seconds: float) -> list[dict]:
    """The simulator and the hand server as a cell runs them (own processes, default state
    rate): CPU over `seconds` at rest, with the state rate seen by a subscriber."""
    from armhand.cell.supervisor import Supervisor

    supervisor = Supervisor(PREFIX + "-rest", log_level="warning")
    port = str(supervisor.workdir / "ssc32")
    count = 0

    def on_state(_key: str, _payload: bytes) -> None:
        nonlocal count
        count += 1

    try:
        router = await supervisor.start_router()
        sim = await supervisor.spawn("sim ssc32", "sim", "ssc32", "--link", port, "--initial-pulse", "1500",
                                     ready_word="simulator on", network=False)
        hand = await supervisor.spawn("hand", "serve", "hand", "--port", port)
        await supervisor.wait_alive(["hand"])
        router.subscribe(router.keys.hand_state, on_state)
        await asyncio.sleep(2.0)  # start-up's CPU is not rest
        assert sim.process is not None and hand.process is not None
        pids = {"SSC-32 simulator": sim.process.pid, "hand server": hand.process.pid}
        before = {name: _cpu_seconds(pid) for name, pid in pids.items()}
        count, started = 0, time.monotonic()
        await asyncio.sleep(seconds)
        elapsed = time.monotonic() - started
        used = {name: _cpu_seconds(pid) - before[name] for name, pid in pids.items()}
        rate = count / elapsed
    finally:
        await supervisor.stop()
    return [
        _row(f"CPU at rest: {name}", 100 * cpu / elapsed, "% core", f"<= {CPU_GOAL_PERCENT:g} %",
             100 * cpu / elapsed <= CPU_GOAL_PERCENT, rate, f"HandState/s over {elapsed:.0f} s (own processes)")
        for name, cpu in used.items()
    ]


def run_hand_bench(baud: int = 115200, moves: int = 200, state_seconds: float = 3.0, rest_seconds: float = 10.0,
                   sync_moves: int = 40) -> list[dict]:
    rows = asyncio.run(_in_process(baud, moves, state_seconds, sync_moves))
    if rest_seconds > 0:
        rows += asyncio.run(_at_rest(rest_seconds))
    return rows


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'measure':<66} {'value':>9}  {'unit':<6} {'goal':<36} {'reference':>9}  reference is"]
    for r in rows:
        ref = f"{r['reference']:.2f}" if r["reference"] is not None else "-"
        goal = "-" if r["goal"] is None else f"{r['goal']} ({'met' if r['met'] else 'NOT met'})"
        lines.append(f"{r['measure']:<66} {r['value']:>9.2f}  {r['unit']:<6} {goal:<36} {ref:>9}  {r['reference_is']}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_hand_bench()))
