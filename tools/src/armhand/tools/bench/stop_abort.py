"""`armhand bench stop` (second table): the coordinator's abort, from its cause being seen to
both STOPs on the wires, while a synchronised sequence runs.

The cell: both simulators in this process (their ptys' receive taps stamp the STOP bytes,
before the baud-rate pacing), the arm, hand and coordinator services as processes, one
router (tools.sim_harness). Two causes, each at a random moment of a running sequence:

- a STOP sent to the coordinator: from the request leaving this process;
- a device fault (a collision alarm raised on the CR1): from the arm's first `error` or
  `alarm` event arriving here, as it arrives at the coordinator.

Goals as for a STOP sent straight to each device (`bench stop`, first table): the hand's
p99 <= 5 ms and the arm's <= one JPOSF exchange's wire time + 5 ms, both counted from the
cause. The reference rows send the STOPs straight to both servers in the same cell (through
the router, as the coordinator's go): the difference is the coordinator's share, its hop
and its dispatch."""

from __future__ import annotations

import asyncio
import random
import time
from collections.abc import Callable
from typing import Any

from armhand.tools.bench.stop import ARM_MARGIN_MS, HAND_GOAL_MS, format_rows, jposf_exchange_s, latency_row

__all__ = ["format_rows", "run_abort_bench"]

STEPS = 40  # longer than any abort waits for


class _Taps:
    """When bytes of a STOP reached each simulator's pty."""

    def __init__(self, cell: Any) -> None:
        self.arm: list[float] = []
        self.hand: list[float] = []
        cell.cr1.pty.input_tap = lambda data, t: self.arm.append(t) if b"STOP" in data else None
        cell.ssc32.pty.input_tap = lambda data, t: self.hand.append(t) if b"STOP" in data else None

    def marks(self) -> tuple[int, int]:
        return len(self.arm), len(self.hand)


async def _until(predicate: Callable[[], Any], timeout: float = 10.0) -> Any:
    async with asyncio.timeout(timeout):
        while not (value := predicate()):
            await asyncio.sleep(0.002)
        return value


async def _moving(client: Any) -> None:
    async with asyncio.timeout(30):
        while not (await client.arm.state()).get("moving"):
            await asyncio.sleep(0.01)


async def _abort_once(cell: Any, taps: _Taps, cause: str, events: list[tuple[float, str]]) -> tuple[float, float]:
    """One sequence aborted by `cause` (for "direct", stopped by STOPs to the servers first):
    (cause -> arm STOP bytes, cause -> hand STOP bytes), s."""
    from armhand.tools.bench.coord import synchronised_sequence

    client = cell.client
    accepted = await client.coord.run(sequence=synchronised_sequence(STEPS))
    await _moving(client)
    await asyncio.sleep(random.uniform(0.05, 0.8))  # any moment of a step
    arm_mark, hand_mark = taps.marks()
    if cause == "direct":  # the reference: STOPs sent straight to both servers, then the abort
        seen = time.monotonic()
        await asyncio.gather(client.arm.stop(), client.hand.stop())
        await client.coord.stop()
    elif cause == "stop":
        seen = time.monotonic()
        await client.coord.stop()
    else:
        events.clear()
        await cell.cr1.inject("alarm")
        seen = await _until(lambda: next((t for t, kind in events if kind in ("error", "alarm")), None))
    arm_at = await _until(lambda: taps.arm[arm_mark] if len(taps.arm) > arm_mark else None)
    hand_at = await _until(lambda: taps.hand[hand_mark] if len(taps.hand) > hand_mark else None)
    final = await client.coord.follow(accepted["sequence"], timeout=30)
    if final.get("state") != "aborted":
        raise RuntimeError(f"the sequence was not aborted: {final}")
    if cause != "stop":
        await client.arm.reset()
        await client.arm.servo(True)
    await client.arm.wait_stop(timeout_s=30)
    await client.hand.wait_stop(timeout_s=30)
    return arm_at - seen, hand_at - seen


async def _bench(n: int) -> list[dict]:
    from armhand.schemas import decode_plain
    from armhand.tools.bench.coord import POSES, client_shape
    from armhand.tools.sim_harness import SimulatedCellHarness

    async with SimulatedCellHarness(prefix="armhand-bench-abort") as cell:
        client = cell.client
        taps = _Taps(cell)
        events: list[tuple[float, str]] = []
        client.node.subscribe(client.node.keys.arm_event,
                              lambda _key, payload: events.append((time.monotonic(), decode_plain(payload)["kind"])))
        await client.arm.cntl(True)
        await client.arm.servo(True)
        await client.arm.mvj(POSES[1])
        await client.arm.wait_stop()
        await client.hand.move(client_shape("power"), ms=0)  # positioned: the sequence's moves take their time
        await client.hand.wait_stop()
        measured = []
        for cause, what in (("direct", "reference: STOP to each server"), ("stop", "STOP to the coordinator"),
                            ("alarm", "CR1 alarm seen")):
            measured.append((what, [await _abort_once(cell, taps, cause, events) for _ in range(n)]))
        arm_goal = jposf_exchange_s(cell.cr1) * 1e3 + ARM_MARGIN_MS
    rows = []
    for what, samples in measured:
        rows += [
            latency_row(f"abort ({what}) -> hand STOP bytes", [s[1] for s in samples], HAND_GOAL_MS,
                        "goal p99, as a direct STOP"),
            latency_row(f"abort ({what}) -> arm STOP bytes", [s[0] for s in samples], arm_goal,
                        f"goal p99: JPOSF exchange + {ARM_MARGIN_MS:g} ms, as a direct STOP"),
            latency_row(f"abort ({what}) -> both STOPs", [max(s) for s in samples], arm_goal, "the later of the two"),
        ]
    return rows


def run_abort_bench(aborts: int = 15) -> list[dict]:
    """`aborts` sequences aborted by each cause."""
    return asyncio.run(_bench(aborts))


if __name__ == "__main__":
    print(format_rows(run_abort_bench()))
