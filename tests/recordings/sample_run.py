"""A short recorded run of the cell's traffic (SyntheticCell through the recorder over real
Zenoh): arm and hand moving, move events with a target, a refusal, an alarm, coordinator
progress and a detection. The tests replay and export it."""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from armhand.kinematics import ArmHand, matrix_to_xyzabc
from armhand.schemas.arm import ArmState
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState
from tests.monitor.monitor_harness import PREFIX, monitored, wait_until
from tests.monitor.trajectories import arm_trajectory, hand_trajectory

ARM_STATES = 30
HAND_STATES = 60
BASE = [100.0, -50.0, 20.0, 0.0, 0.0, 30.0]
CAMERA = "cam0"
CAMERA_FLAG = f"{CAMERA}=350,0,800,180,0,0"
CELL = ArmHand()


@dataclass
class SampleRun:
    path: Path
    prefix: str = PREFIX
    arm: list[ArmState] = field(default_factory=list)
    hand: list[HandState] = field(default_factory=list)
    events: list[tuple[str, Event]] = field(default_factory=list)  # (publisher, event)
    messages: int = 0  # every message published


async def record_sample_run(directory: Path, endpoint: str) -> SampleRun:
    """`directory` must exist; the recording is written in it."""
    target_T, _ = CELL.arm.fk(arm_trajectory(ARM_STATES)[-1], tool=CELL.tool, base=BASE)
    async with monitored(directory, endpoint, "--camera", CAMERA_FLAG) as m:
        cell = m.publisher
        cell.base = BASE
        run = SampleRun(m.path)
        arm_decode, hand_decode, event_decode = (msgspec.msgpack.Decoder(k) for k in (ArmState, HandState, Event))

        def event(device: str, *args, **kwargs) -> None:
            run.events.append((device, event_decode.decode(cell.publish_event(device, *args, **kwargs))))

        vision = cell.node.publisher(cell.node.keys.vision_objects(CAMERA))
        cell._vision[CAMERA] = vision
        await wait_until(lambda: vision._publisher.matching_status.matching)
        event("arm", "accepted", "mov to P1", op="mov", data={"target_pose": matrix_to_xyzabc(target_T).tolist()})
        cell.publish_coord("running", 1, 3, elapsed_s=0.1)
        arm_q, hand_q = arm_trajectory(ARM_STATES), hand_trajectory(HAND_STATES)
        for i in range(HAND_STATES):
            if i % 2 == 0:
                run.arm.append(arm_decode.decode(cell.publish_arm(arm_q[i // 2])))
            run.hand.append(hand_decode.decode(cell.publish_hand(hand_q[i])))
            await asyncio.sleep(0.005)
        event("arm", "refused", "J3 = 300 deg is outside 50..170 deg", level="warning", op="mvj",
              data={"code": "out_of_range"})  # fmt: skip
        event("arm", "alarm", "alarm 1300: servo off", level="error")
        event("hand", "done", "hand move finished", op="move")
        cell.publish_coord("done", 3, 3, elapsed_s=2.0)
        cell.publish_vision(CAMERA, [("o1", "cube", [10.0, 20.0, 700.0, 0.0, 0.0, 90.0])], image_t=time.time())
        run.messages = ARM_STATES + HAND_STATES + len(run.events) + 3
        await wait_until(lambda: m.pipeline.inbox.received >= run.messages)
    return run
