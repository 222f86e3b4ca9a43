"""`armhand bench coord`: start and end skew of synchronised arm+hand steps, as the
simulators saw them (both in one process, one clock). Goals: p99 start skew <= 5 ms,
end skew <= 50 ms.

Second table (`run_sequence_bench`): the demo's pick-and-place on the simulators (the
simulated camera as a process, as `armhand demo` runs it), per step the time predicted
(as the devices predicted it on acceptance, settle included), the time the coordinator
measured (coord/state's step_times) and the time the simulators executed (their own
records: each step's moves from the first start to the last end, plus its settle), then
the whole sequence's wall time over its prediction (goal <= 1.15x) and the largest gap
between a step's prediction and what the simulators did (goal <= 10 %; untimed hand moves,
`home`, are left out: the servos jump and the server waits a fixed travel time)."""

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


WALL_GOAL = 1.15
PREDICTION_GOAL = 0.10


async def measure_pick(cell: SimulatedCellHarness, label: str = "cube") -> dict:
    """One pick-and-place as `armhand demo` runs it: coord/state's final report and the
    simulators' records of the moves it made."""
    client = cell.client
    await cell.supervisor.spawn("vision", "sim", "vision")
    await cell.supervisor.wait_alive(["vision-cam0"])
    await client.arm.cntl(True)
    await client.arm.servo(True)
    arm_before, hand_before = len(cell.arm_motions()), len(cell.hand_moves())
    accepted = await client.coord.run(name=f"pick:{label}")
    final = await client.coord.follow(accepted["sequence"], timeout=120)
    if final["state"] != "done":
        raise RuntimeError(f"the pick-and-place did not finish: {final.get('reason')}")
    plan = cell_sequence_parts(label)
    return {"final": final, "plan": plan, "arm": cell.arm_motions()[arm_before:],
            "hand": [(start, start + d, d > 0) for start, d in list(cell.ssc32.model.move_history)[hand_before:]]}


def cell_sequence_parts(label: str) -> list[dict]:
    """Per step of the stored pick sequence: whether it moves the arm, the hand (timed or
    not), and its settle time."""
    from armhand.coordinator.cell_config import load_cell_config
    from armhand.coordinator.sequences import pick_and_place

    parts = []
    for step in pick_and_place(load_cell_config(), label).steps:
        arm_op = step.arm.op_name() if step.arm is not None else ("mov" if step.pose or step.vision else None)
        if step.vision is not None:
            arm_op = step.vision.op
        hand_op = step.hand.op_name() if step.hand is not None else ("move" if step.shape else None)
        parts.append({"arm": arm_op in ("mov", "mvs", "mvj"), "hand": hand_op is not None,
                      "timed_hand": hand_op == "move", "settle_s": step.settle_ms / 1000.0})
    return parts


def sequence_rows(measured: dict) -> list[dict]:
    final, plan = measured["final"], measured["plan"]
    arm, hand = list(measured["arm"]), list(measured["hand"])
    rows = []
    for timing, part in zip(final["step_times"], plan, strict=True):
        spans = []
        if part["arm"] and arm:
            spans.append(arm.pop(0))
        timed = True
        if part["hand"] and hand:
            start, end, timed = hand.pop(0)
            spans.append((start, end))
        simulated = (max(e for _, e in spans) - min(s for s, _ in spans) + part["settle_s"]) if spans else None
        predicted = timing["predicted_s"]
        rows.append({"step": timing["name"], "predicted_s": predicted, "measured_s": timing.get("measured_s"),
                     "simulated_s": simulated, "timed": timed and simulated is not None})
    predicted_total = final.get("predicted_s") or sum(r["predicted_s"] for r in rows)
    errors = [abs(r["predicted_s"] - r["simulated_s"]) / r["simulated_s"]
              for r in rows if r["timed"] and r["simulated_s"]]
    rows.append({"step": "whole sequence: wall / predicted", "predicted_s": predicted_total,
                 "measured_s": final["elapsed_s"], "simulated_s": None, "goal": WALL_GOAL})
    rows.append({"step": "largest |predicted - simulated| / simulated", "predicted_s": None, "measured_s": None,
                 "simulated_s": None, "error": max(errors) if errors else None, "goal": PREDICTION_GOAL})
    return rows


async def _sequence_bench(label: str) -> list[dict]:
    async with SimulatedCellHarness(prefix="armhand-bench-seq") as cell:
        measured = await measure_pick(cell, label)
    return sequence_rows(measured)


def run_sequence_bench(label: str = "cube") -> list[dict]:
    return asyncio.run(_sequence_bench(label))


def format_sequence_rows(rows: list[dict]) -> str:
    def cell(value: float | None, digits: int = 3) -> str:
        return "-" if value is None else f"{value:.{digits}f}"

    header = (f"{'step':<44} {'predicted s':>11} {'measured s':>10} {'ratio':>6} {'simulated s':>11} "
              f"{'pred err':>8} {'goal':>6}")
    lines = [header]
    for r in rows:
        ratio = r["measured_s"] / r["predicted_s"] if r["measured_s"] is not None and r["predicted_s"] else None
        error = r.get("error")
        if error is None and r.get("simulated_s") and r.get("timed"):
            error = abs(r["predicted_s"] - r["simulated_s"]) / r["simulated_s"]
        goal = r.get("goal")
        goal_text = "-" if goal is None else (f"<={goal:.2f}x" if goal > 1 else f"<={goal:.0%}")
        lines.append(f"{r['step']:<44} {cell(r['predicted_s']):>11} {cell(r['measured_s']):>10} {cell(ratio, 2):>6} "
                     f"{cell(r.get('simulated_s')):>11} {'-' if error is None else f'{error:.1%}':>8} {goal_text:>6}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_coord_bench()))
    print(format_sequence_rows(run_sequence_bench()))
