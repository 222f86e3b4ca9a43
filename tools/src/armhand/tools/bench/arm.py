"""`armhand bench arm`: the arm server against the CR1 simulator over a real pty at 9600 8E2.

Measures (monotonic clock; simulator and server share one event loop, the client has its
own loop in another thread, as a client in another process would):

- ArmState publications per second, idle and during a move, next to the most the line
  physically allows for the polls the server made meanwhile (their requests' and answers'
  characters at the configured baud; during a move at least the manual's 100 ms between
  messages).
- Command latency with the line free (polling paused): Zenoh request to the command's
  first byte written on the line (the simulator's receive timestamps, taken where the pty
  hands it over, before the baud-rate pacing), to the answer read by the server, and to
  the reply at the client, next to the wire time of request and answer; the time spent off
  the line (Zenoh both ways plus the server) is what the server adds. And the same command
  with polling running, arriving at random moments, where it may wait for a poll exchange.

    uv run python -m armhand.tools.bench.arm
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import random
import socket
import statistics
import tempfile
from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from armhand.tools.bench.arm_client import ClientThread, RemoteMethods
from armhand.tools.bench.arm_simulator import ReceivedLine, TimedCR1Simulator

if TYPE_CHECKING:  # the client is imported only when the bench runs: armhand-arm does not depend on it
    from armhand.arm.server import ArmServer
    from armhand.client import Cell

__all__ = ["format_rows", "main", "run_arm_bench"]


def _closed(client: Cell):
    async def close() -> None:
        client.close()

    return close


# -- the measurements ---------------------------------------------------------------------------

PREFIX = "armhand-bench"
FAR_Q = [60.0, 30.0, 100.0, 0.0, 45.0, 0.0]
READY_Q = [0.0, 30.0, 100.0, 0.0, 45.0, 0.0]
_POLL_WORDS = ("DSTATE", "JPOSF", "PPOSF", "ERROR")
# Before each timed move the line and the server have been quiet this long (polling paused).
_IDLE_BEFORE_MOVE_S = 0.3
_QUERY_LINES = {"get_state": "1;1;DSTATE", "get_joints": "1;9;JPOSF"}  # the same lines the polls send


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q / 100 * (len(ordered) - 1))))]


@dataclass
class _Bench:
    sim: TimedCR1Simulator
    server: ArmServer
    client: Cell
    loop: asyncio.AbstractEventLoop
    client_thread: ClientThread
    answered: list[tuple[float, float]]  # per served query: reached the server, reply handed to Zenoh

    @property
    def arm(self) -> RemoteMethods:
        """The client's arm, its methods run on the client's loop."""
        return RemoteMethods(self.client.arm, self.client_thread)

    def answer_bytes(self, word: str) -> int:
        """Length (with CR) of the controller's latest answer to `word`."""
        for line, answer in reversed(self.sim.controller.history):
            if line.split(";", 2)[-1] == word:
                return len(answer) + 1
        raise RuntimeError(f"no {word} answer seen")

    def command_lines_since(self, mark: int) -> list[ReceivedLine]:
        return [r for r in list(self.sim.received)[mark:] if not r.text.split(";", 2)[-1].startswith(_POLL_WORDS)]

    def in_server_ms(self, lines: int) -> float:
        """The server's own time in the latest command, which sent `lines` lines, by the
        server's clock: from the query reaching its Zenoh callback to the first line handed
        to the port, from each answer read to the next line handed over, and from the last
        answer read to the reply handed to Zenoh. The rest is Zenoh (one side) and the port,
        the wire and the controller (the other)."""
        received, replied = self.answered[-1]
        answers = list(self.server.line.recent_answers)[-lines:]
        spans = [answers[0].sent_at - received, replied - answers[-1].received_at]
        spans += [later.sent_at - earlier.received_at for earlier, later in itertools.pairwise(answers)]
        return sum(spans) * 1000


@contextlib.asynccontextmanager
async def _bench_cell() -> AsyncIterator[_Bench]:
    from armhand.arm.server import ArmServer
    from armhand.client import Cell
    from armhand.runtime import Node
    from armhand.runtime.zenoh_config import build_config
    from armhand.schemas import KeySpace

    with tempfile.TemporaryDirectory() as tmp:
        port = str(Path(tmp) / "cr1")
        sim = TimedCR1Simulator(link_path=port, initial_q=READY_Q)
        await sim.start()
        endpoint = f"tcp/127.0.0.1:{_free_port()}"
        node = await Node.open(build_config(listen=[endpoint], multicast_scouting=False), KeySpace(PREFIX), "arm")
        answered: list[tuple[float, float]] = []
        node.answer_clock = lambda received, replied: answered.append((received, replied))
        server = ArmServer(node, port)
        stop = asyncio.Event()
        task = asyncio.create_task(server.run(stop))
        client_thread = ClientThread()
        client = await client_thread.call(
            lambda: Cell.open(prefix=PREFIX, connect=[endpoint], multicast_scouting=False)
        )
        try:
            async with asyncio.timeout(30):
                while not server.line.connected:
                    await asyncio.sleep(0.02)
            await asyncio.sleep(0.5)
            yield _Bench(sim, server, client, asyncio.get_running_loop(), client_thread, answered)
        finally:
            await client_thread.call(_closed(client))
            client_thread.close()
            stop.set()
            await task
            node.close()
            await sim.stop()


async def _state_rate(bench: _Bench, seconds: float, *, moving: bool) -> tuple[int, float, float]:
    """States received (with `moving` as asked), the seconds they took, and the most the
    line allows for the polls the server made meanwhile (states a second): each poll
    exchange occupies the line for its request and answer at the baud, or, while a move
    runs, at least the manual's spacing between messages."""
    times: list[float] = []

    def on_state(state: dict) -> None:
        if state.get("moving") == moving and state.get("connected"):
            times.append(bench.loop.time())

    subscription = bench.client.arm.subscribe(on_state)
    await asyncio.sleep(seconds)
    subscription.undeclare()
    if len(times) < 2:
        return len(times), seconds, float("nan")
    framing, gap = bench.server.framing, bench.server.line.move_gap_s if moving else 0.0
    busy, cycles = 0.0, 0
    for line in list(bench.sim.received):
        # A state goes out after its cycle: count the cycles whose lines reached the controller
        # between the first and the last state received.
        if not times[0] <= line.complete_at < times[-1]:
            continue
        word = line.text.split(";", 2)[-1]
        if word in ("DSTATE", "JPOSF"):
            cycles += word == "DSTATE"
            busy += max(gap, framing.wire_time_s(len(line.text) + 1 + bench.answer_bytes(word)))
    return len(times) - 1, times[-1] - times[0], cycles / busy if busy else float("nan")


@dataclass
class _Latencies:
    to_first_byte: list[float]  # ms, request -> the command's first byte written on the line
    to_reply: list[float]  # ms, request -> reply at the client
    on_the_line: list[float]  # ms, first byte written -> the answer's CR read by the server
    off_the_line: list[float]  # ms, to_first_byte + (answer read by the server -> reply at the client)
    in_server: list[float]  # ms, see _Bench.in_server_ms
    request_bytes: int
    answer_bytes: int


async def _latency(bench: _Bench, op: str, fields: dict, n: int, *, spread_s: float = 0.0) -> _Latencies:
    """`n` commands; with `spread_s`, each after a random pause so it meets the polls at any phase.
    A query op (its line is the same as a poll's) is timed with polling paused only."""
    result = _Latencies([], [], [], [], [], 0, 0)
    for _ in range(n):
        if spread_s:
            await asyncio.sleep(random.uniform(0.0, spread_s))
        mark = len(bench.sim.received)
        _, started, replied = await bench.client_thread.timed(lambda: bench.client.arm.command(op, **fields))
        answer = bench.server.line.last_answer  # the command's (a poll may follow only after the reply)
        sent = _QUERY_LINES.get(op)
        since = list(bench.sim.received)[mark:]
        line = (bench.command_lines_since(mark) if sent is None else [r for r in since if r.text == sent])[-1]
        result.request_bytes, result.answer_bytes = len(line.text) + 1, len(answer.reply.raw)
        first = (line.written_at - started) * 1000
        result.to_first_byte.append(first)
        result.to_reply.append((replied - started) * 1000)
        if sent is not None or spread_s == 0.0:
            result.on_the_line.append((answer.received_at - line.written_at) * 1000)
            result.off_the_line.append(first + (replied - answer.received_at) * 1000)
            result.in_server.append(bench.in_server_ms(1))
    return result


async def _measure(idle_s: float, n: int, moves: int, moving_s: float) -> list[dict]:
    rows: list[dict] = []
    async with _bench_cell() as bench:
        framing = bench.server.framing
        gap = bench.server.line.move_gap_s
        count, seconds, limit = await _state_rate(bench, idle_s, moving=False)
        rows.append({"what": "ArmState / s, idle (DSTATE; JPOSF once a second)", "n": count,
                     "measured": count / seconds, "reference": limit, "unit": "1/s",
                     "note": f"line max for these polls at {framing}"})

        arm = bench.arm
        await arm.cntl(True)
        await arm.servo(True)
        if moving_s > 0:
            await arm.jovrd(10)
            await arm.mvj(FAR_Q)  # 60 deg of J1 at 15 deg/s: about 4 s
            await asyncio.sleep(0.3)
            count, seconds, limit = await _state_rate(bench, moving_s, moving=True)
            rows.append({"what": f"ArmState / s, moving (DSTATE + JPOSF, {gap * 1000:.0f} ms apart)", "n": count,
                         "measured": count / seconds, "reference": limit, "unit": "1/s",
                         "note": "line max with the manual's spacing while a move runs"})
            await arm.wait_stop(timeout_s=30)
            await arm.jovrd(100)

        ops = (("ovrd", {"value": 100}, "EXECOVRD 100"), ("get_state", {}, "DSTATE"), ("get_joints", {}, "JPOSF"))
        bench.server.poller.pause()
        await asyncio.sleep(0.3)  # the poll in flight ends
        for op, fields, sent in ops:
            await _latency(bench, op, fields, 3)  # warm up
            m = await _latency(bench, op, fields, n)
            wire = framing.wire_time_s(m.request_bytes + m.answer_bytes) * 1000
            rows += [
                {"what": f"{op} ({sent}), line free: request -> first byte", "n": n, **_stats(m.to_first_byte),
                 "reference": 0.0, "unit": "ms", "note": "nothing on the wire yet: Zenoh + server"},
                {"what": f"{op} ({sent}), line free: request -> reply", "n": n, **_stats(m.to_reply),
                 "reference": wire, "unit": "ms",
                 "note": f"reference: wire time of {m.request_bytes} + {m.answer_bytes} characters"},
                {"what": f"{op} ({sent}), line free: first byte -> answer read", "n": n, **_stats(m.on_the_line),
                 "reference": wire, "unit": "ms", "note": "the simulated line and controller (paced at the baud)"},
                {"what": f"{op} ({sent}), line free: Zenoh + server", "n": n, **_stats(m.off_the_line),
                 "reference": 0.0, "unit": "ms", "note": "request -> first byte, plus answer read -> reply"},
                {"what": f"{op} ({sent}), line free: in the server", "n": n, **_stats(m.in_server),
                 "reference": 2.0, "unit": "ms", "note": "query in -> line to the port, answer read -> reply to Zenoh"},
            ]  # fmt: skip
        idle = f"after {_IDLE_BEFORE_MOVE_S:g} s idle"
        for pause, when, count in ((0.0, "back to back", 3 * n), (_IDLE_BEFORE_MOVE_S, idle, n)):
            floor = await _echo_floor(bench, count, pause)
            rows.append({"what": f"Zenoh echo through the server's loop, {when}", "n": count, **_stats(floor),
                         "reference": 0.0, "unit": "ms", "note": "the transport both ways, no server work"})
        rows += await _move_latency(bench, moves)
        bench.server.poller.resume()
        await asyncio.sleep(0.3)
        for op, fields, sent in ops[:1]:
            m = await _latency(bench, op, fields, n, spread_s=0.2)
            wire = framing.wire_time_s(m.request_bytes + m.answer_bytes) * 1000
            rows.append({"what": f"{op} ({sent}), polling on: request -> reply", "n": n, **_stats(m.to_reply),
                         "reference": wire, "unit": "ms", "note": "waits for the poll exchange on the line, if any"})
    return rows


async def _move_latency(bench: _Bench, n: int) -> list[dict]:
    """Moves of each kind to a literal target, so each one is a temporary variable and the
    statement back to back: mvj (checked against the limits, duration from the model, on the
    server's loop), mov to a pose (IK in every posture, on the loop), mvs (the line followed
    through IK, in a worker thread). Polling is paused; it runs between the moves so that
    each one's end is seen, and the line is idle for a while before each move."""
    pose = (await bench.arm.get_position())["pose"]
    near = [pose[0] + 10.0, *pose[1:]]  # 10 mm along X and back, in the same posture
    kinds = (
        ("mvj", "JAH1 + MOV JAH1", lambda i: {"target": [1.0 if i % 2 == 0 else 0.0, *READY_Q[1:]]}),
        ("mov", "PAH1 + MOV PAH1", lambda i: {"target": near if i % 2 == 0 else pose}),
        ("mvs", "PAH1 + MVS PAH1", lambda i: {"target": near if i % 2 == 0 else pose}),
    )
    rows = []
    for op, lines, fields in kinds:
        rows += await _move_rows(bench, op, lines, fields, n)
    return rows


async def _move_rows(bench: _Bench, op: str, lines: str, fields, n: int) -> list[dict]:
    framing = bench.server.framing
    reply, off, inside, wire = [], [], [], []
    for i in range(n):
        mark = len(bench.sim.received)
        _, started, replied = await bench.client_thread.timed(lambda i=i: bench.client.arm.command(op, **fields(i)))
        answer = bench.server.line.last_answer
        setup, move = bench.command_lines_since(mark)[-2:]
        reply.append((replied - started) * 1000)
        off.append((setup.written_at - started + replied - answer.received_at) * 1000)
        inside.append(bench.in_server_ms(2))
        wire.append(framing.wire_time_s(len(setup.text) + len(move.text) + 2 + 2 * len(b"QoK\r")) * 1000)
        bench.server.poller.resume()
        await bench.arm.wait_stop(timeout_s=10)
        bench.server.poller.pause()
        await asyncio.sleep(_IDLE_BEFORE_MOVE_S)  # the poll in flight ends
    return [
        {"what": f"{op} ({lines}), line free: request -> reply", "n": n, **_stats(reply),
         "reference": statistics.median(wire), "unit": "ms", "note": "reference: wire time of both lines and answers"},
        {"what": f"{op} ({lines}), line free: Zenoh + server", "n": n, **_stats(off),
         "reference": 0.0, "unit": "ms", "note": "request -> first byte, plus last answer read -> reply"},
        {"what": f"{op}, line free: in the server", "n": n, **_stats(inside), "reference": 2.0, "unit": "ms",
         "note": "query in -> line, answer -> next line, answer -> reply; goal <= 2 ms"},
    ]


async def _echo_floor(bench: _Bench, n: int, pause_s: float) -> list[float]:
    """Round trips (ms) of an empty query answered from the server's event loop, each after
    `pause_s` of quiet: what any command pays for Zenoh and the hop onto the loop before the
    server does anything. On this VM a round trip after a quiet spell costs more than one
    of a quick succession (threads and vCPUs asleep), so the moves' is measured like them."""
    import zenoh

    loop = bench.loop
    key = bench.server.node.keys.prefix + "/bench/echo"

    def on_query(query: zenoh.Query) -> None:  # Zenoh thread -> the server's loop, as commands go
        def answer() -> None:
            query.reply(query.key_expr, b"\x80")
            query.drop()
        loop.call_soon_threadsafe(answer)

    queryable = bench.server.node.session.declare_queryable(key, zenoh.handlers.Callback(on_query))
    try:
        await asyncio.sleep(0.3)  # the client learns the queryable
        times = []
        for _ in range(n + 5):
            await asyncio.sleep(pause_s)
            _, started, replied = await bench.client_thread.timed(
                lambda: bench.client.node.request(key, b"\x80", timeout=5.0)
            )
            times.append((replied - started) * 1000)
        return times[5:]
    finally:
        queryable.undeclare()


def _stats(values: list[float]) -> dict:
    return {"measured": statistics.median(values), "p90": _percentile(values, 90)}


def run_arm_bench(idle_s: float = 5.0, n: int = 20, moves: int = 10, moving_s: float = 3.0) -> list[dict]:
    """States for `idle_s` at rest and `moving_s` during a move (0: no move), `n` commands
    of each one-line op, `moves` moves of each kind."""
    return asyncio.run(_measure(idle_s, n, moves, moving_s))


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'measurement':<56} {'n':>4} {'measured':>9} {'p90':>8} {'reference':>9} {'unit':>4}  note"]
    for r in rows:
        p90 = f"{r['p90']:8.1f}" if "p90" in r else " " * 8
        lines.append(f"{r['what']:<56} {r['n']:>4} {r['measured']:>9.2f} {p90} {r['reference']:>9.2f} {r['unit']:>4}"
                     f"  {r['note']}")
    return "\n".join(lines)


def main() -> None:
    print(format_rows(run_arm_bench()))


if __name__ == "__main__":
    main()
