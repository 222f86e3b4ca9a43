"""The commanding clients of the load test: each its own Zenoh session, issuing a mix a
lab would send while the cell runs, one request at a time with a short pause between.

The mix respects what the devices are: the arm is on a 9600-baud line where every query
is an exchange with the controller (so arm queries are a small share), and its moves are
small joint moves in mode 'wait' (legal while it moves: they queue behind the running
one), so that five clients commanding the same arm get few `busy` refusals by design;
hand moves use mode 'now' (a new target replaces the running one, as teleoperation does);
kinematics and coordinator status queries are stateless and cheap."""

from __future__ import annotations

import asyncio
import random
import time
import tomllib
from dataclasses import dataclass
from importlib.resources import files

from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace, encode
from armhand.tools.load.counted_request import Answer, counted_request

# Where the arm's moves stay: the `ready` pose of cell.toml, off the wrist singularity.
READY_Q = (0.0, 30.0, 100.0, 0.0, 45.0, 0.0)
ARM_STEP_DEG = 3.0
HAND_MOVE_MS = 150
REQUEST_TIMEOUT_S = 10.0
# A move in mode 'wait' may queue behind the others' moves: give it the time they take.
WAIT_MOVE_TIMEOUT_S = 60.0
PAUSE_S = (0.05, 0.15)  # between one client's requests: about 10 requests/s per client

# op name -> weight in the mix. Arm ops are a small share: each takes the serial line.
MIX: dict[str, float] = {
    "kin fk": 6, "kin ik": 6, "coord status": 2,
    "hand move (now)": 4, "hand get_state": 2,
    "arm get_state": 1, "arm get_joints": 0.5, "arm get_position": 0.5, "arm mvj (wait)": 0.6,
}  # fmt: skip
# Ops whose reply may wait behind other moves: their latency includes the queue, so they are
# kept out of the headline command latency.
QUEUED_OPS = frozenset({"arm mvj (wait)"})


@dataclass(frozen=True)
class Timed:
    op: str
    answer: Answer
    at: float  # monotonic time the request was sent


def hand_shapes() -> dict[str, list[list[float]]]:
    """The named hand shapes of the packaged cell.toml. Read here rather than through
    cell_config, which loads the kinematics kernels: seconds of CPU this process needs
    for the clients while the cell starts."""
    with (files("armhand.coordinator") / "data" / "cell.toml").open("rb") as f:
        return tomllib.load(f)["shapes"]


class RequestMix:
    """Random requests of the mix, reproducible from a seed."""

    def __init__(self, keys: KeySpace, seed: int) -> None:
        self.keys = keys
        self.rng = random.Random(seed)
        shapes = hand_shapes()
        self._open, self._power = shapes["open"], shapes["power"]
        self._ops, self._weights = list(MIX), list(MIX.values())

    def next(self) -> tuple[str, str, dict, float]:
        """(op name, key, body, timeout)"""
        op = self.rng.choices(self._ops, self._weights)[0]
        k, rng = self.keys, self.rng
        if op == "kin fk":
            return op, k.kin("arm/fk"), {"q": [v + rng.uniform(-20, 20) for v in READY_Q]}, REQUEST_TIMEOUT_S
        if op == "kin ik":
            target = [300 + rng.uniform(-50, 50), rng.uniform(-100, 100), 400 + rng.uniform(-50, 50), 180.0, 0.0, 180.0]
            return op, k.kin("arm/ik"), {"target": target}, REQUEST_TIMEOUT_S
        if op == "coord status":
            return op, k.coord_cmd, {"op": "status"}, REQUEST_TIMEOUT_S
        if op == "hand move (now)":
            f = rng.random()  # a shape between open and power: inside every joint's range
            q = [
                [a + f * (b - a) for a, b in zip(ra, rb, strict=True)]
                for ra, rb in zip(self._open, self._power, strict=True)
            ]
            return op, k.hand_cmd, {"op": "move", "q": q, "ms": HAND_MOVE_MS, "mode": "now"}, REQUEST_TIMEOUT_S
        if op == "hand get_state":
            return op, k.hand_cmd, {"op": "get_state"}, REQUEST_TIMEOUT_S
        if op == "arm mvj (wait)":
            target = [v + rng.uniform(-ARM_STEP_DEG, ARM_STEP_DEG) for v in READY_Q]
            return op, k.arm_cmd, {"op": "mvj", "target": target, "mode": "wait"}, WAIT_MOVE_TIMEOUT_S
        return op, k.arm_cmd, {"op": op.removeprefix("arm ")}, REQUEST_TIMEOUT_S


async def run_commander(prefix: str, endpoint: str, seed: int, until: float) -> list[Timed]:
    """One client: requests of the mix until the monotonic time `until`, each awaited."""
    keys = KeySpace(prefix)
    node = await Node.open(
        build_config(connect=[endpoint], multicast_scouting=False, mode="client"), keys, f"commander-{seed}"
    )
    mix = RequestMix(keys, seed)
    done: list[Timed] = []
    try:
        while time.monotonic() < until:
            op, key, body, timeout = mix.next()
            sent = time.monotonic()
            done.append(Timed(op, await counted_request(node.session, key, encode(body), timeout), sent))
            await asyncio.sleep(mix.rng.uniform(*PAUSE_S))
    finally:
        node.close()
    return done
