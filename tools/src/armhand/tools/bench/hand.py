"""`armhand bench hand`: the hand server against the SSC-32 simulator on a real pty.

Measured in one process (simulator, server and client share one event loop, so every
number includes that contention): HandState rate next to the polling's physical maximum
at the baud, and command latency from the Zenoh request to the first byte on the line
and to the reply, next to the wire time of a 16-servo group move."""

from __future__ import annotations

import asyncio
import socket
import tempfile
import time
from pathlib import Path

import numpy as np

from armhand.client.cell import Cell
from armhand.hand.calibration_file import default_calibration
from armhand.hand.protocol import GroupMove, QueryMoving, QueryPulses, encode
from armhand.hand.server import HandServer
from armhand.hand.server.poller import POLL_CHUNK
from armhand.hand.simulator import Ssc32Simulator
from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace

PREFIX = "armhand-bench"
STATE_HZ = 1000.0


def _endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


async def _bench(baud: int, moves: int, state_seconds: float) -> list[dict]:
    cal = default_calibration()
    endpoint = _endpoint()
    folder = Path(tempfile.mkdtemp(prefix="armhand-bench-"))
    sim = Ssc32Simulator(baud=baud, link_path=str(folder / "ssc32"), initial_pulses=dict.fromkeys(cal.channels, 1500))
    await sim.start()
    node = await Node.open(build_config(listen=[endpoint], multicast_scouting=False), KeySpace(PREFIX), "hand")
    server = HandServer(node, str(folder / "ssc32"), cal, baud=baud, state_hz=STATE_HZ)
    stop = asyncio.Event()
    task = asyncio.create_task(server.run(stop))
    cell = Cell(await Node.open(build_config(connect=[endpoint], multicast_scouting=False), KeySpace(PREFIX), "bench"))
    arrivals: list[float] = []
    sim.pty.input_tap = lambda data, t: arrivals.append(t) if data.startswith(b"#") else None
    try:
        async with asyncio.timeout(20):
            while not server.link.connected:
                await asyncio.sleep(0.02)
        await asyncio.sleep(0.5)

        count = 0

        def on_state(_key: str, _payload: bytes) -> None:
            nonlocal count
            count += 1

        cell.node.subscribe(node.keys.hand_state, on_state)
        await asyncio.sleep(0.3)
        count = 0
        await asyncio.sleep(state_seconds)
        state_rate = count / state_seconds

        lo, hi = cal.usable_lo, cal.usable_hi
        poses = [lo + f * (hi - lo) for f in (0.3, 0.6)]
        for q in poses:
            q[0, :4] = 0.0
        to_first_byte, to_reply = [], []
        for i in range(moves):
            arrivals.clear()
            start = time.monotonic()
            await cell.hand.move(poses[i % 2], ms=0, mode="now")
            end = time.monotonic()
            to_reply.append(end - start)
            to_first_byte.append(arrivals[0] - start if arrivals else float("nan"))
    finally:
        cell.close()
        stop.set()
        await task
        node.close()
        await sim.stop()

    framing = server.framing
    channels = tuple(sorted(cal.channels))
    chunks = [channels[i : i + POLL_CHUNK] for i in range(0, len(channels), POLL_CHUNK)]
    poll_chars = 2 + 1 + sum(len(encode(QueryPulses(c))) + len(c) for c in chunks)  # Q + its answer, QPs + answers
    poll_cycle_s = framing.wire_time_s(poll_chars)
    move_line = encode(GroupMove.from_pulses(cal.check_joints(poses[0]).pulses, time_ms=0)) + encode(QueryMoving())
    move_wire_s = framing.wire_time_s(len(move_line) + 1)
    ms = lambda values: float(np.nanpercentile(values, 50) * 1e3)  # noqa: E731
    p99 = lambda values: float(np.nanpercentile(values, 99) * 1e3)  # noqa: E731
    return [
        {"measure": "HandState rate", "value": state_rate, "unit": "msg/s",
         "reference": 1 / poll_cycle_s,
         "reference_is": f"link maximum for Q + {len(chunks)} QP exchanges at {framing}"},
        {"measure": "move: request -> first byte on the line (p50)", "value": ms(to_first_byte), "unit": "ms",
         "reference": None, "reference_is": ""},
        {"measure": "move: request -> first byte on the line (p99)", "value": p99(to_first_byte), "unit": "ms",
         "reference": None, "reference_is": ""},
        {"measure": "move: request -> reply (p50)", "value": ms(to_reply), "unit": "ms",
         "reference": move_wire_s * 1e3, "reference_is": f"wire time of a 16-servo move + Q at {framing}"},
        {"measure": "move: request -> reply (p99)", "value": p99(to_reply), "unit": "ms",
         "reference": move_wire_s * 1e3, "reference_is": "same"},
    ]  # fmt: skip


def run_hand_bench(baud: int = 115200, moves: int = 200, state_seconds: float = 3.0) -> list[dict]:
    return asyncio.run(_bench(baud, moves, state_seconds))


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'measure':<48} {'value':>10}  {'unit':<6} {'reference':>10}  reference is"]
    for r in rows:
        ref = f"{r['reference']:.2f}" if r["reference"] is not None else "-"
        lines.append(f"{r['measure']:<48} {r['value']:>10.2f}  {r['unit']:<6} {ref:>10}  {r['reference_is']}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_hand_bench()))
