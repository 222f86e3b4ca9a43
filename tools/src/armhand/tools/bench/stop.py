"""`armhand bench stop`: how soon a STOP reaches the device's line while the server polls a
moving device, and (stop_abort) how soon the coordinator's abort puts both STOPs there.

Request to STOP bytes: from the client's request (its own thread and event loop, as a client
in another process) to the STOP's first byte reaching the simulator's pty (the simulator's
receive tap, before its baud-rate pacing), each STOP at a random moment of a move, so that it
meets the polls at every phase. The STOP never waits for a queued exchange. On the hand it
is written right behind the line of the exchange on the wire (the SSC-32 answers in order);
on the arm it waits for that exchange's answer (a DSTATE or a JPOSF) and for the manual's
100 ms between messages while the arm moves. Goals: the hand's p99 <= 5 ms; the
arm's p99 <= the longest poll exchange's wire time + 5 ms.

Simulator and server share one event loop, as in `bench arm` and `bench hand`."""

from __future__ import annotations

import asyncio
import contextlib
import random
import socket
import tempfile
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from typing import Any

import numpy as np

from armhand.tools.bench.arm_client import ClientThread, RemoteMethods

__all__ = ["format_rows", "jposf_exchange_s", "latency_row", "run_stop_bench"]

PREFIX = "armhand-bench-stop"
HAND_GOAL_MS = 5.0
ARM_MARGIN_MS = 5.0
# J1 swings between these, 80 deg a move at JOVRD 10 (about 5 s): a STOP always meets a move.
ARM_SWING_Q = ([60.0, 30.0, 100.0, 0.0, 45.0, 0.0], [-20.0, 30.0, 100.0, 0.0, 45.0, 0.0])
HAND_MOVE_MS = 1500


def latency_row(what: str, seconds: list[float], goal_ms: float, goal_is: str) -> dict[str, Any]:
    ms = np.array(seconds) * 1e3
    return {"what": what, "n": len(ms), "p50_ms": float(np.percentile(ms, 50)), "p99_ms": float(np.percentile(ms, 99)),
            "max_ms": float(ms.max()), "goal_ms": goal_ms, "goal_is": goal_is}


def _endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


@contextlib.asynccontextmanager
async def _served(sim: Any, server: Any, node: Any, endpoint: str) -> AsyncIterator[tuple[Any, ClientThread]]:
    """`server` running against the started `sim`; a client Cell on its own thread."""
    from armhand.client import Cell

    stop = asyncio.Event()
    task = asyncio.create_task(server.run(stop))
    thread = ClientThread()
    client = await thread.call(lambda: Cell.open(prefix=PREFIX, connect=[endpoint], multicast_scouting=False))
    try:
        async with asyncio.timeout(30):
            while not server.link.connected:
                await asyncio.sleep(0.02)
        yield client, thread
    finally:
        async def close() -> None:
            client.close()

        await thread.call(close)
        thread.close()
        stop.set()
        await task
        node.close()
        await sim.stop()


async def _until(predicate: Callable[[], Any], timeout: float = 10.0) -> Any:
    async with asyncio.timeout(timeout):
        while not (value := predicate()):
            await asyncio.sleep(0.002)
        return value


async def _arm_stops(n: int) -> tuple[list[float], list[float], float]:
    """Request -> STOP bytes for `n` STOPs of a moving arm, the part of it from the request
    reaching the server's process, and the longest poll exchange's wire time."""
    from armhand.arm.server import ArmServer
    from armhand.runtime import Node
    from armhand.runtime.zenoh_config import build_config
    from armhand.schemas import KeySpace
    from armhand.tools.bench.arm_simulator import TimedCR1Simulator

    with tempfile.TemporaryDirectory() as tmp:
        port = str(Path(tmp) / "cr1")
        sim = TimedCR1Simulator(link_path=port, initial_q=ARM_SWING_Q[1])
        await sim.start()
        endpoint = _endpoint()
        node = await Node.open(build_config(listen=[endpoint], multicast_scouting=False), KeySpace(PREFIX), "arm")
        answered: list[float] = []
        node.answer_clock = lambda received, _replied: answered.append(received)
        server = ArmServer(node, port)
        async with _served(sim, server, node, endpoint) as (client, thread):
            arm = RemoteMethods(client.arm, thread)
            await arm.cntl(True)
            await arm.servo(True)
            await arm.jovrd(10)
            latencies: list[float] = []
            in_server: list[float] = []
            for i in range(n):
                await arm.mvj(ARM_SWING_Q[i % 2])
                await asyncio.sleep(random.uniform(0.3, 1.5))  # somewhere in the move's polling
                mark = len(sim.received)
                reply, started, _ = await thread.timed(lambda: client.arm.stop())
                line = await _until(lambda mark=mark: _stop_line(sim.received, mark))
                if reply.was_moving:
                    latencies.append(line.written_at - started)
                    in_server.append(line.written_at - answered[-1])
                await arm.wait_stop(timeout_s=30)
            longest = jposf_exchange_s(sim)
    return latencies, in_server, longest


def jposf_exchange_s(sim: Any) -> float:
    """The wire time of the longest poll exchange the CR1 simulator answered: `1;9;JPOSF`
    and its longest answer, at the simulator's framing."""
    answers = [answer for line, answer in sim.controller.history if line.endswith("JPOSF")]
    return float(sim.framing.wire_time_s(len("1;9;JPOSF\r") + max(len(a) for a in answers) + 1))


def _stop_line(received, mark: int):
    return next((r for r in list(received)[mark:] if r.text == "1;1;STOP"), None)


async def _hand_stops(n: int) -> tuple[list[float], list[float]]:
    """Request -> STOP bytes for `n` STOPs of a moving hand, and of that, the part from the
    request reaching the server's process to the bytes."""
    from armhand.hand.calibration_file import default_calibration
    from armhand.hand.server import HandServer
    from armhand.hand.simulator import Ssc32Simulator
    from armhand.runtime import Node
    from armhand.runtime.zenoh_config import build_config
    from armhand.schemas import KeySpace

    cal = default_calibration()
    with tempfile.TemporaryDirectory() as tmp:
        port = str(Path(tmp) / "ssc32")
        # The servos' pulses known from the start (positioned), as after a first `home`.
        sim = Ssc32Simulator(link_path=port, initial_pulses=dict.fromkeys(cal.channels, 1500))
        await sim.start()
        stops: list[float] = []  # when bytes of a STOP line reached the pty
        sim.pty.input_tap = lambda data, t: stops.append(t) if b"STOP" in data else None
        endpoint = _endpoint()
        node = await Node.open(build_config(listen=[endpoint], multicast_scouting=False), KeySpace(PREFIX), "hand")
        answered: list[float] = []
        node.answer_clock = lambda received, _replied: answered.append(received)
        server = HandServer(node, port, cal)
        poses = [cal.usable_lo + f * (cal.usable_hi - cal.usable_lo) for f in (0.2, 0.8)]
        for q in poses:
            q[0, :4] = 0.0
        async with _served(sim, server, node, endpoint) as (client, thread):
            hand = RemoteMethods(client.hand, thread)
            await hand.move(poses[1], ms=0)  # positioned; every later move takes its time
            await hand.wait_stop(timeout_s=10)
            latencies: list[float] = []
            in_server: list[float] = []
            for i in range(n):
                await hand.move(poses[i % 2], ms=HAND_MOVE_MS)
                await asyncio.sleep(random.uniform(0.02, 0.5))
                mark = len(stops)
                reply, started, _ = await thread.timed(lambda: client.hand.stop())
                arrived = await _until(lambda mark=mark: stops[mark] if len(stops) > mark else None)
                if reply.was_moving:
                    latencies.append(arrived - started)
                    in_server.append(arrived - answered[-1])
    return latencies, in_server


def run_stop_bench(arm_stops: int = 30, hand_stops: int = 100) -> list[dict]:
    """`hand_stops` and `arm_stops` STOPs, each at a random moment of a move."""
    hand, hand_in_server = asyncio.run(_hand_stops(hand_stops))
    arm, arm_in_server, longest_s = asyncio.run(_arm_stops(arm_stops))
    arm_goal = longest_s * 1e3 + ARM_MARGIN_MS
    return [
        latency_row("hand: STOP request -> STOP bytes, moving + polling", hand, HAND_GOAL_MS, "goal p99"),
        latency_row("hand: of which request in the server -> STOP bytes", hand_in_server, HAND_GOAL_MS,
                    "dispatch, and the STOP written right behind the exchange on the wire"),
        latency_row("arm: STOP request -> STOP bytes, moving + polling", arm, arm_goal,
                    f"goal p99: JPOSF exchange wire time ({longest_s * 1e3:.1f} ms) + {ARM_MARGIN_MS:g} ms"),
        latency_row("arm: of which request in the server -> STOP bytes", arm_in_server, arm_goal,
                    "the exchange in flight, the 100 ms spacing while moving, the write"),
    ]


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'measure':<58} {'n':>4} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} {'goal ms':>8}  goal is"]
    for r in rows:
        lines.append(f"{r['what']:<58} {r['n']:>4} {r['p50_ms']:>8.2f} {r['p99_ms']:>8.2f} {r['max_ms']:>8.2f} "
                     f"{r['goal_ms']:>8.1f}  {r['goal_is']}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_stop_bench()))
