"""Execute a planned sequence on the devices.

A synchronised step gives both commands the same `start_at` (a moment shortly ahead), so
each server prepares and holds its line and the two moves reach their controllers
together; the hand's duration is the arm move's predicted one, so both end together. A
step ends when both devices report stopped. Any refusal, timeout or lost device aborts the
sequence: both devices get `stop` before the abort is reported."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any

from armhand.coordinator.planning import MOTION_OPS, PlannedStep
from armhand.runtime import Node, NoService, Refused, RequestTimeout
from armhand.schemas import decode_plain, encode
from armhand.schemas.hand import HAND

# How far ahead a synchronised start is set: enough for the arm server to finish an
# in-flight JPOSF poll (~112 ms at 9600 baud) and write the move's pose variable (~70 ms).
SYNC_LEAD_S = 0.35
WAIT_MARGIN_S = 10.0
# The coordinator's motion-lease id: while a sequence runs it holds both devices' lease, so
# that if the coordinator dies (its token goes: P/lease/<identity>/coordinator, or
# P/lease/coordinator without an identity) both servers stop.
LEASE_CLIENT = "coordinator"
# The hand's ops that move it (the contract says which, `home` among them): each goes under
# the coordinator's lease and is waited for before the next step.
_HAND_MOTION_OPS = tuple(kind.op_name() for kind in HAND.motions)


class Aborted(Exception):
    def __init__(self, code: str, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


class Runner:
    """`identity`: the coordinator's own (certificate CN or user name); with one, the devices'
    commands go to P/<device>/cmd/as/<identity>, which the router lets only it use."""

    def __init__(self, node: Node, on_progress: Callable[[int], None], identity: str | None = None) -> None:
        self.node = node
        self.keys = keys = node.keys
        self.identity = identity
        self._on_progress = on_progress
        self.cmd_keys = {
            d: keys.cmd_as(d, identity) if identity else getattr(keys, f"{d}_cmd") for d in ("arm", "hand")
        }
        self.lease_token = keys.lease_of(identity, LEASE_CLIENT) if identity else keys.lease(LEASE_CLIENT)

    async def _call(self, device: str, command: dict[str, Any], timeout: float = 10.0) -> dict[str, Any]:
        key = self.cmd_keys[device]
        try:
            return decode_plain(await self.node.request(key, encode(command), timeout=timeout))
        except Refused as error:
            raise Aborted(error.code, f"the {device} refused {command['op']}: {error.message}") from None
        except NoService:
            raise Aborted("not_ready", f"the {device} server is not reachable") from None
        except RequestTimeout:
            raise Aborted("timeout", f"the {device} did not answer {command['op']} in {timeout} s") from None

    async def acquire_lease(self) -> None:
        """Both devices' motion lease, or Aborted (e.g. an operator holds it)."""
        for device in ("arm", "hand"):
            await self._call(device, {"op": "acquire", "client": LEASE_CLIENT}, timeout=5.0)

    async def release_lease(self) -> None:
        await asyncio.gather(*(self._call(device, {"op": "release", "client": LEASE_CLIENT}, timeout=3.0)
                               for device in ("arm", "hand")), return_exceptions=True)

    async def run(self, steps: list[PlannedStep]) -> None:
        for step in steps:
            self._on_progress(step.index)
            await self._execute(step)

    async def _execute(self, step: PlannedStep) -> None:
        arm, hand = step.arm, step.hand
        arm_moves = arm is not None and arm["op"] in MOTION_OPS
        if arm_moves:
            arm = {**arm, "client": LEASE_CLIENT}
        if hand is not None and hand["op"] in _HAND_MOTION_OPS:
            hand = {**hand, "client": LEASE_CLIENT}
        if arm is not None and hand is not None and step.sync and arm_moves:
            start_at = time.time() + SYNC_LEAD_S
            await asyncio.gather(
                self._call("arm", {**arm, "start_at": start_at}),
                self._call("hand", {**hand, "start_at": start_at}),
            )
        else:
            if arm is not None:
                await self._call("arm", arm)
            if hand is not None:
                await self._call("hand", hand)
        waits = []
        if arm_moves:
            waits.append(self._call("arm", {"op": "wait_stop", "timeout_s": step.arm_seconds + WAIT_MARGIN_S},
                                    timeout=step.arm_seconds + 2 * WAIT_MARGIN_S))
        if hand is not None and hand["op"] in _HAND_MOTION_OPS:
            seconds = (step.hand_ms or 0) / 1000.0
            waits.append(self._call("hand", {"op": "wait_stop", "timeout_s": seconds + WAIT_MARGIN_S},
                                    timeout=seconds + 2 * WAIT_MARGIN_S))
        if waits:
            await asyncio.gather(*waits)
        if step.settle_ms:
            await asyncio.sleep(step.settle_ms / 1000.0)

    async def stop_devices(self) -> list[str]:
        """Stop both devices, each whatever the other does; returns what could not be stopped."""
        results = await asyncio.gather(
            self._call("arm", {"op": "stop"}, timeout=3.0), self._call("hand", {"op": "stop"}, timeout=3.0),
            return_exceptions=True,
        )
        return [
            f"{device}: {result.reason}"
            for device, result in zip(("arm", "hand"), results, strict=True)
            if isinstance(result, Aborted)
        ]
