"""A stand-in publisher of the cell's traffic, for `armhand bench monitor` and the monitor's
tests: ArmState and HandState at the devices' rates along smooth joint trajectories (the
pose is FK of the joints, as the controller reports it), move events with their targets,
and optionally coordinator progress and vision objects. It publishes through real Zenoh
publishers with the contract's stamp (StampedPublisher), exactly like the servers do.

    python -m armhand.tools.synthetic_cell --connect tcp/127.0.0.1:7447 --duration 5
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import signal

import numpy as np

from armhand.kinematics import ArmHand, matrix_to_xyzabc
from armhand.runtime import Node
from armhand.runtime.zenoh_config import add_arguments as add_zenoh_arguments
from armhand.runtime.zenoh_config import config_from_args, keys_from_args
from armhand.schemas.arm import ArmState
from armhand.schemas.coord import CoordState
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState
from armhand.schemas.vision import VisionObject, VisionObjects

HOME_Q = np.array([0.0, 30.0, 100.0, 0.0, 45.0, 0.0])
ARM_SWING_DEG = np.array([40.0, 15.0, 20.0, 30.0, 25.0, 60.0])
ARM_PERIOD_S = np.array([6.0, 5.0, 7.0, 4.0, 5.5, 3.0])


class SyntheticCell:
    def __init__(self, node: Node, *, tool: list[float] | None = None, base: list[float] | None = None) -> None:
        self.node = node
        self.cell = ArmHand()
        keys = node.keys
        self.tool = list(tool) if tool is not None else matrix_to_xyzabc(self.cell.tool).tolist()
        self.base = list(base) if base is not None else [0.0] * 6
        self.arm_pub = node.publisher(keys.arm_state)
        self.hand_pub = node.publisher(keys.hand_state)
        self.arm_events = node.publisher(keys.arm_event, reliable=True)
        self.hand_events = node.publisher(keys.hand_event, reliable=True)
        self.coord_pub = node.publisher(keys.coord_state)
        self.coord_events = node.publisher(keys.coord_event, reliable=True)
        self._vision: dict[str, object] = {}
        lo, hi = self.cell.hand.lower, self.cell.hand.upper
        self._hand_mid, self._hand_swing = (lo + hi) / 2.0, (hi - lo) * 0.35

    async def wait_for_subscribers(self, timeout: float = 30.0) -> None:
        """Until every state and event publisher reaches a subscriber (messages published
        before that would be lost: Zenoh does not queue for subscribers it has not met)."""
        publishers = [self.arm_pub, self.hand_pub, self.arm_events, self.hand_events, self.coord_pub, self.coord_events]
        async with asyncio.timeout(timeout):
            while not all(_matched(p) for p in publishers):
                await asyncio.sleep(0.01)

    # -- single messages --------------------------------------------------------------------

    def arm_joints_at(self, t: float) -> np.ndarray:
        return HOME_Q + ARM_SWING_DEG * np.sin(2.0 * math.pi * t / ARM_PERIOD_S)

    def hand_joints_at(self, t: float) -> np.ndarray:
        phase = np.arange(20).reshape(4, 5) * 0.4
        return self._hand_mid + self._hand_swing * np.sin(2.0 * math.pi * t / 2.0 + phase)

    def arm_state(self, q: np.ndarray, *, moving: bool = True) -> ArmState:
        T, flag = self.cell.arm.fk(q, tool=self.tool, base=self.base)
        return ArmState(connected=True, control=True, servo=True, moving=moving, q=[float(v) for v in q],
                        pose=matrix_to_xyzabc(T).tolist(), flag=int(flag), ovrd=50, jovrd=80, spd=120.0,
                        accel=[100, 100], tool=self.tool, base=self.base)  # fmt: skip

    def publish_arm(self, q: np.ndarray, *, moving: bool = True) -> bytes:
        return self.arm_pub.publish(self.arm_state(q, moving=moving))

    def publish_hand(self, J: np.ndarray, *, moving: bool = True) -> bytes:
        pw = {str(ch): 1500 for ch in (7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 28, 29, 30, 31)}
        return self.hand_pub.publish(
            HandState(connected=True, moving=moving, q=np.asarray(J, dtype=float).tolist(), pw=pw)
        )

    def publish_event(self, device: str, kind: str, message: str, *, level: str = "info", op: str | None = None,
                      data: dict | None = None) -> bytes:
        publisher = {"arm": self.arm_events, "hand": self.hand_events, "coord": self.coord_events}[device]
        return publisher.publish(Event(kind=kind, level=level, message=message, op=op, data=data or {}))  # type: ignore[arg-type]

    def publish_coord(
        self, state: str, step: int, steps: int, *, sequence: str = "pick", elapsed_s: float = 0.0
    ) -> bytes:
        return self.coord_pub.publish(
            CoordState(state=state, sequence=sequence, step=step, steps=steps, elapsed_s=elapsed_s)
        )

    def publish_vision(self, camera: str, objects: list[tuple[str, str, list[float]]], image_t: float) -> bytes:
        publisher = self._vision.get(camera)
        if publisher is None:
            publisher = self._vision[camera] = self.node.publisher(self.node.keys.vision_objects(camera))
        message = VisionObjects(camera=camera, image_t=image_t,
                                objects=[VisionObject(id=i, label=label, pose=pose) for i, label, pose in objects])
        return publisher.publish(message)  # type: ignore[attr-defined]

    # -- the stream -----------------------------------------------------------------------------

    async def run(self, duration: float | None, *, arm_hz: float = 10.0, hand_hz: float = 100.0,
                  move_every_s: float = 2.0, stop: asyncio.Event | None = None) -> dict[str, int]:
        """Publish at the given rates until `duration` or `stop`; returns messages per stream."""
        loop = asyncio.get_running_loop()
        stop = stop or asyncio.Event()
        counts = {"arm_state": 0, "hand_state": 0, "arm_event": 0}
        self.cell.arm.fk(HOME_Q, tool=self.tool, base=self.base)  # load the kernels before the clock starts
        start = loop.time()
        next_arm = next_hand = next_move = start
        while not stop.is_set():
            now = loop.time()
            if duration is not None and now - start >= duration:
                break
            t = now - start
            if now >= next_arm:
                self.publish_arm(self.arm_joints_at(t))
                counts["arm_state"] += 1
                next_arm = _next_tick(next_arm, 1.0 / arm_hz, now)
            if now >= next_hand:
                self.publish_hand(self.hand_joints_at(t))
                counts["hand_state"] += 1
                next_hand = _next_tick(next_hand, 1.0 / hand_hz, now)
            if now >= next_move:
                target_q = self.arm_joints_at(t + move_every_s)
                T, _ = self.cell.arm.fk(target_q, tool=self.tool, base=self.base)
                self.publish_event("arm", "accepted", "mov to the next waypoint", op="mov",
                                   data={"target_pose": matrix_to_xyzabc(T).tolist(), "final_q": target_q.tolist()})
                counts["arm_event"] += 1
                next_move += move_every_s
            await asyncio.sleep(max(0.0, min(next_arm, next_hand, next_move) - loop.time()))
        return counts


def _next_tick(tick: float, period: float, now: float) -> float:
    """The next publishing time; after a stall, one period from now (a device skips the
    samples it missed, it does not send them all at once)."""
    tick += period
    return tick if tick > now else now + period


def _matched(publisher) -> bool:
    """Whether a StampedPublisher reaches a subscriber (it does not expose Zenoh's matching
    status itself, so this reads its Zenoh publisher)."""
    return publisher._publisher.matching_status.matching


async def _main(args: argparse.Namespace) -> dict[str, int]:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for signum in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(signum, stop.set)
    node = await Node.open(config_from_args(args), keys_from_args(args), "synthetic-cell")
    try:
        cell = SyntheticCell(node)
        await cell.wait_for_subscribers(args.wait)
        return await cell.run(args.duration, arm_hz=args.arm_hz, hand_hz=args.hand_hz, stop=stop)
    finally:
        node.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--arm-hz", type=float, default=10.0)
    parser.add_argument("--hand-hz", type=float, default=100.0)
    parser.add_argument("--wait", type=float, default=30.0, help="seconds to wait for the subscribers (the monitor)")
    add_zenoh_arguments(parser)
    print(json.dumps(asyncio.run(_main(parser.parse_args()))), flush=True)


if __name__ == "__main__":
    main()
