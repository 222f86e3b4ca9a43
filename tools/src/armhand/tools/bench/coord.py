"""`armhand bench coord`: start and end skew of synchronised arm+hand steps, as the
simulators saw them (both in one process, one clock). Goals: p99 start skew <= 5 ms,
end skew <= 50 ms."""

from __future__ import annotations

import asyncio

import numpy as np

from armhand.tools.sim_harness import SimulatedCellHarness

# Two reachable joint poses off the wrist singularity, and two hand shapes from cell.toml.
POSES = ([0.0, 30.0, 100.0, 0.0, 45.0, 0.0], [25.0, 20.0, 110.0, 10.0, 35.0, 20.0])
SHAPES = ("open", "power")


def synchronised_sequence(steps: int) -> dict:
    return {"name": "sync-bench", "steps": [
        {"name": f"sync {i + 1}", "arm": {"op": "mvj", "target": POSES[i % 2]}, "shape": SHAPES[i % 2]}
        for i in range(steps)
    ]}  # fmt: skip


async def measure_sync(cell: SimulatedCellHarness, steps: int) -> tuple[np.ndarray, np.ndarray]:
    client = cell.client
    await client.arm.cntl(True)
    await client.arm.servo(True)
    await client.arm.mvj(POSES[1])
    await client.arm.wait_stop()
    await client.hand.home()  # the simulated SSC-32 starts as just powered up: no servo position known
    await client.hand.wait_stop()
    await client.hand.move(np.array(client_shape("power")), ms=200)
    await client.hand.wait_stop()
    arm_before, hand_before = len(cell.arm_motions()), len(cell.hand_moves())
    accepted = await client.coord.run(sequence=synchronised_sequence(steps))
    final = await client.coord.follow(accepted["sequence"], timeout=120)
    if final["state"] != "done":
        raise RuntimeError(f"the benchmark sequence did not finish: {final.get('reason')}")
    arm = cell.arm_motions()[arm_before:]
    hand = cell.hand_moves()[hand_before:]
    if len(arm) != steps or len(hand) < steps:
        raise RuntimeError(f"expected {steps} arm and hand moves, saw {len(arm)} and {len(hand)}: {arm} {hand}")
    # Each arm motion against the hand move that started nearest to it.
    hand_starts = np.array([h[0] for h in hand])
    paired = [hand[int(np.argmin(np.abs(hand_starts - a[0])))] for a in arm]
    starts = np.array([h[0] - a[0] for a, h in zip(arm, paired, strict=True)])
    ends = np.array([h[1] - a[1] for a, h in zip(arm, paired, strict=True)])
    return starts, ends


def client_shape(name: str) -> list[list[float]]:
    from armhand.coordinator.cell_config import load_cell_config

    return load_cell_config().shape(name)


async def _bench(steps: int) -> list[dict]:
    async with SimulatedCellHarness(prefix="armhand-bench-coord") as cell:
        starts, ends = await measure_sync(cell, steps)
    rows = []
    for name, values, goal in (("start skew (hand - arm)", starts, 5.0), ("end skew (hand - arm)", ends, 50.0)):
        magnitude = np.abs(values) * 1e3
        rows.append({"measure": name, "n": len(values), "p50_ms": float(np.percentile(magnitude, 50)),
                     "p99_ms": float(np.percentile(magnitude, 99)), "max_ms": float(magnitude.max()),
                     "mean_signed_ms": float(values.mean() * 1e3), "goal_p99_ms": goal})
    return rows


def run_coord_bench(steps: int = 30) -> list[dict]:
    return asyncio.run(_bench(steps))


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'measure':<26} {'n':>4} {'|p50| ms':>9} {'|p99| ms':>9} {'|max| ms':>9} {'mean ms':>8} {'goal p99':>9}"]
    for r in rows:
        lines.append(f"{r['measure']:<26} {r['n']:>4} {r['p50_ms']:>9.2f} {r['p99_ms']:>9.2f} {r['max_ms']:>9.2f} "
                     f"{r['mean_signed_ms']:>8.2f} {r['goal_p99_ms']:>9.1f}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_coord_bench()))
