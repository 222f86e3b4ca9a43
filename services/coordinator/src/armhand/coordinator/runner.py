"""Execute a planned sequence on the devices, without dead time between steps.

Steps run in order and keep their meaning: no step starts before the moves of the earlier
steps it could disturb have ended (and the settle time after them has passed). What
"ended" may rest on differs by device:

- an arm move's end is known only from the arm server, which sees the controller's RUN
  bit clear (it times a DSTATE for the motion model's predicted end); a model can be wrong
  for a real arm, so nothing else acts on the predicted end of an arm move;
- a hand move's end is the SSC-32's own clock (its `T`, or the server's fixed travel time
  for `home`): known when the move is accepted, so the coordinator may count on it.

Hence the rule, per step:

1. an arm-only motion step right after an arm-only motion step (no settle time) is handed
   to the arm server at once with mode `wait`: the server sends it the moment its
   controller can take it (the CR1 refuses motion statements during RUN, 5640, so a move
   cannot be accepted earlier; the server writes its variable while the previous one runs);
2. a motion step may be handed over before the earlier moves have ended, with `start_at`
   = their latest predicted end plus the settle time after it, or at least plus the
   margin the device needs to see its own end and react (`mode: wait` on each device that
   is still moving), when every such move has a predicted end and:
   - if an arm move is among them, the step is an arm move alone (the arm server starts
     it only once it has seen that end: a late arm merely starts it late; nothing else,
     not even a hand part synchronised with it, may start on the model's word);
   - if a hand move is among them and the step has an arm part, that part is clear of the
     envelope with the hand open and fully flexed (what the arm server checks it against
     while a hand move runs) or is queued behind an arm move (checked again at its turn).
   A server refuses a start_at it can no longer make (`timeout`, nothing sent); an arm
   move alone then goes at once, a synchronised part aborts the sequence;
3. everything else (a hand move or a synchronised step after an arm move, an arm setting
   such as TOOL, a move whose end the device does not predict) waits until the coordinator
   has seen the earlier moves end (`wait_stop`), then their settle time; an arm setting
   waits for the arm only (the controller refuses it during RUN; it cannot disturb the
   hand). Right after the arm was seen ending a move its server keeps the line short
   (sync_start.ARM_QUIET_AFTER_END_S), so a step sent then needs a shorter lead.

A synchronised step (both devices, `sync`) gives both commands the same `start_at`, at
least the lines' lead ahead (runtime.sync_start: the longer of the devices' leads); the
hand's duration is the arm move's predicted one, so both end together. An arm move that
waits out a settle time is sent during it with `start_at`, so the arm server writes the
move's variable meanwhile.

A check step (where vision sees an object) waits as in rule 3 for every earlier move to end
and its settle time to pass, then for a detection from an image taken after that; a miss
aborts the sequence (`check_failed`), as a refusal does.

Any refusal, timeout or lost device aborts the sequence: both devices get `stop` before
the abort is reported (the coordinator's abort); moves queued on the servers (mode `wait`,
or held for their `start_at`) are dropped by that STOP."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable
from typing import Any

from armhand.coordinator.planning import MOTION_OPS, PlannedStep
from armhand.coordinator.step_ends import Moving, after_end_s, lead_s, predicted_s
from armhand.runtime import Node, NoService, Refused, RequestTimeout
from armhand.runtime.sync_start import (
    ARM_QUIET_AFTER_END_S,
    ARM_START_LEAD_AFTER_END_S,
    ARM_START_LEAD_S,
    HAND_START_LEAD_S,
    LATE_START,
    synchronised_lead_s,
)
from armhand.schemas import decode_plain, encode
from armhand.schemas.coord import CheckResult, StepTime
from armhand.schemas.hand import HAND

# Arm and hand started together: the longer of the two lines' leads.
SYNC_LEAD_S = synchronised_lead_s(ARM_START_LEAD_S, HAND_START_LEAD_S)
# A move sent to a free CR1 line reaches it in about this long: its variable and its
# statement at 9600 baud (~100 ms), the hop and the path check.
ARM_SEND_S = 0.13
WAIT_MARGIN_S = 10.0
# The arm's quiet time after an end is counted from the coordinator's sight of the end,
# which lags the server's by a hop: this much of it is not counted on.
QUIET_MARGIN_S = 0.05
# start_at may be at most this far ahead (runtime.sync_start accepts up to 10 s).
MAX_AHEAD_S = 9.0
# A step handed over early goes to the servers at most this long before its start_at: a
# server holds its line (no polls) from when its device is free until then, and the arm
# server needs ~0.25 s to write the move's variable ahead (sync_start.ARM_START_LEAD_S).
HANDOVER_AHEAD_S = 0.5
# A reply this long after the start_at it was held for still means the move began then
# (the reply follows the controller's QoK and a Zenoh hop).
LATE_REPLY_S = 0.05
# The coordinator's motion-lease id: while a sequence runs it holds both devices' lease, so
# that if the coordinator dies (its token goes: P/lease/<identity>/coordinator, or
# P/lease/coordinator without an identity) both servers stop.
LEASE_CLIENT = "coordinator"
# The hand's ops that move it (the contract says which, `home` among them): each goes under
# the coordinator's lease and is waited for before a step that depends on it.
_HAND_MOTION_OPS = tuple(kind.op_name() for kind in HAND.motions)
DEVICES = ("arm", "hand")


class Aborted(Exception):
    def __init__(self, code: str, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


# A check step's verdict: (its step, when the moves before it ended) -> the result.
Verify = Callable[[PlannedStep, float], Awaitable[CheckResult]]


class Runner:
    """`identity`: the coordinator's own (certificate CN or user name); with one, the devices'
    commands go to P/<device>/cmd/as/<identity>, which the router lets only it use.
    `verify` judges check steps (without it, a check step aborts the sequence)."""

    def __init__(self, node: Node, on_progress: Callable[[int], None], identity: str | None = None,
                 verify: Verify | None = None) -> None:
        self.node = node
        self.keys = keys = node.keys
        self.identity = identity
        self._on_progress = on_progress
        self.cmd_keys = {
            d: keys.cmd_as(d, identity) if identity else getattr(keys, f"{d}_cmd") for d in DEVICES
        }
        self.lease_token = keys.lease_of(identity, LEASE_CLIENT) if identity else keys.lease(LEASE_CLIENT)
        self.step_times: list[StepTime] = []
        self.checks: list[CheckResult] = []
        self._verify = verify
        self._origin = 0.0  # time.time() of the sequence's start
        self._moving: dict[str, Moving] = {}
        self._free_at = 0.0  # time.time() before which a step that waited may not start (settle times)
        # Per device, how late after its predicted end a move was seen ended, at most, so far.
        self._late_s = dict.fromkeys(DEVICES, 0.0)
        self._arm_quiet_until = 0.0  # time.time() until which the arm server polls no JPOSF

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
        for device in DEVICES:
            await self._call(device, {"op": "acquire", "client": LEASE_CLIENT}, timeout=5.0)

    async def release_lease(self) -> None:
        await asyncio.gather(*(self._call(device, {"op": "release", "client": LEASE_CLIENT}, timeout=3.0)
                               for device in DEVICES), return_exceptions=True)

    # -- the sequence -------------------------------------------------------------------

    async def run(self, steps: list[PlannedStep]) -> None:
        self.step_times = [StepTime(name=s.name, predicted_s=round(s.seconds, 4)) for s in steps]
        self.checks = []
        self._origin = time.time()
        self._moving = {}
        self._free_at = 0.0
        self._late_s = dict.fromkeys(DEVICES, 0.0)
        self._arm_quiet_until = 0.0
        try:
            previous: PlannedStep | None = None
            for step in steps:
                await self._execute(step, previous)
                previous = step
            await self._wait_moves(DEVICES)
            await _sleep_until(self._free_at)
        finally:
            for moving in self._moving.values():
                moving.ended.cancel()

    def _since_origin(self, at: float) -> float:
        return round(at - self._origin, 4)

    async def _execute(self, step: PlannedStep, previous: PlannedStep | None) -> None:
        arm, hand = step.arm, step.hand
        arm_moves = arm is not None and arm["op"] in MOTION_OPS
        hand_moves = hand is not None and hand["op"] in _HAND_MOTION_OPS
        if arm_moves:
            arm = {**arm, "client": LEASE_CLIENT}
        if hand_moves:
            hand = {**hand, "client": LEASE_CLIENT}
        self._reap()
        start_at: float | None = None
        queued_on = [device for device in DEVICES if device in self._moving]
        if self._queues_on_arm(step, previous):
            assert arm is not None
            arm = {**arm, "mode": "wait"}
        elif self._hands_over(step, arm_moves, hand_moves):
            start_at = self._handover_start(arm is not None, hand is not None)
            # A server holds its line for a start_at; hand the step over only shortly before.
            await _sleep_until(start_at - HANDOVER_AHEAD_S)
            if "arm" in queued_on:
                arm = {**arm, "mode": "wait"}  # type: ignore[dict-item]
            if "hand" in queued_on and hand is not None:
                hand = {**hand, "mode": "wait"}
        else:
            queued_on = []
            await self._wait_moves(("arm",) if arm is not None and hand is None and not arm_moves else DEVICES)
            start_at = await self._start_after_waiting(arm_moves, hand is not None and step.sync)
        self._on_progress(step.index)
        timing = self.step_times[step.index]
        if step.check is not None:
            await self._check(step)
            return
        if start_at is not None:
            timing.started_s = self._since_origin(start_at)
        parts: list[Awaitable[dict[str, Any]]] = []
        # A queued or held move is answered once the moves before it have ended, at its start.
        queued_s = (previous.seconds if previous is not None and queued_on else 0.0) + max(
            0.0, (start_at or 0.0) - time.time())
        if arm is not None:
            parts.append(self._at("arm", arm, start_at, 10.0 + queued_s, may_be_late=hand is None))
        if hand is not None:
            synchronised = start_at is not None and hand_moves and hand["op"] == "move"
            parts.append(self._at("hand", hand, start_at if synchronised else None, 10.0 + queued_s,
                                  may_be_late=False))
        replies = await asyncio.gather(*parts)
        accepted_at = time.time()
        if timing.started_s is None:
            timing.started_s = self._since_origin(accepted_at)
        arm_reply = replies[0] if arm is not None else None
        hand_reply = replies[-1] if hand is not None else None
        timing.predicted_s = round(predicted_s(step, arm_reply if arm_moves else None,
                                              hand_reply if hand_moves else None), 4)
        for device in queued_on:
            # The server sent this step's move once the device had ended the previous one.
            if (device == "arm" and arm is not None) or (device == "hand" and hand is not None):
                moving = self._moving.pop(device)
                self._ended_now(moving, moving.seen_at or accepted_at)
        # A start later than asked for (the server refused a late start_at, or took the
        # move late) moves the predicted ends on: never count on an end sooner than it can be.
        begun = start_at if start_at is not None and accepted_at <= start_at + LATE_REPLY_S else accepted_at
        if arm_moves and arm_reply is not None:
            self._watch("arm", step, arm_reply.get("predicted_s"), begun)
        if hand_moves and hand_reply is not None:
            ms = hand_reply.get("ms", step.hand_ms)
            self._watch("hand", step, None if ms is None else ms / 1000.0, begun)
        if not arm_moves and not hand_moves:
            self._step_ended(step.index, accepted_at)

    async def _at(self, device: str, command: dict[str, Any], start_at: float | None, timeout: float, *,
                  may_be_late: bool) -> dict[str, Any]:
        """`command` held for `start_at`. A server refuses a start_at it can no longer make
        (`timeout`, nothing sent: its device ended the previous move later than predicted, or
        it was slow to act). A move that `may_be_late` (one device alone: nothing to keep in
        step with) then goes at once: what it waited for has ended (its server saw its own
        device's end; the hand's end is its own clock's, and start_at has passed). A
        synchronised part aborts the sequence instead."""
        if start_at is None:
            return await self._call(device, command, timeout=timeout)
        try:
            return await self._call(device, {**command, "start_at": start_at}, timeout=timeout)
        except Aborted as error:
            if not may_be_late or error.code != "timeout" or LATE_START not in error.reason or time.time() < start_at:
                raise
            return await self._call(device, {k: v for k, v in command.items() if k != "mode"}, timeout=timeout)

    async def _check(self, step: PlannedStep) -> None:
        if self._verify is None:
            raise Aborted("bad_request", f"step {step.index + 1} ({step.name}): this coordinator has no vision "
                                         "to check with")
        since = time.time()
        self.step_times[step.index].started_s = self._since_origin(since)
        result = await self._verify(step, since)
        self.checks.append(result)
        self._step_ended(step.index, time.time())
        if not result.ok:
            raise Aborted("check_failed", f"step {step.index + 1} ({step.name}): {result.message}")

    # -- when a step may go -------------------------------------------------------------

    def _queues_on_arm(self, step: PlannedStep, previous: PlannedStep | None) -> bool:
        """Rule 1: an arm move straight after an arm move."""
        return (_arm_move_only(step) and previous is not None and _arm_move_only(previous)
                and previous.settle_ms == 0 and set(self._moving) == {"arm"})

    def _hands_over(self, step: PlannedStep, arm_moves: bool, hand_moves: bool) -> bool:
        """Rule 2: the step may go to the servers before the earlier moves have ended."""
        if not self._moving or not (arm_moves or hand_moves):
            return False
        if step.arm is not None and not arm_moves:
            return False  # an arm setting: the controller refuses it during RUN
        if step.hand is not None and (step.hand["op"] != "move"):
            return False  # only a timed move can be held for a start_at
        if "arm" in self._moving and (not arm_moves or step.hand is not None):
            # Only the arm server sees the arm's end: a hand part (even one synchronised with
            # the arm's next move) would start on the model's word.
            return False
        if "hand" in self._moving and step.arm is not None and "arm" not in self._moving \
                and not step.arm_clear_of_any_hand:
            # The arm server checks a move's path against the envelope with the hand as it
            # is when the move arrives: during a hand move, that is both the open and the
            # fully flexed hand. Only a move queued behind an arm move is checked again
            # when its turn comes (see the arm server's motions).
            return False
        ends = [moving.predicted_end for moving in self._moving.values()]
        return all(end is not None for end in ends) and self._handover_start(True, True) - time.time() < MAX_AHEAD_S

    def _handover_start(self, with_arm: bool, with_hand: bool) -> float:
        latest = max(self._free_at, *(
            moving.predicted_end + after_end_s(device, moving, self._late_s[device])  # type: ignore[operator]
            for device, moving in self._moving.items()
        ))
        return max(latest, time.time() + lead_s(with_arm, with_hand))

    async def _start_after_waiting(self, arm_moves: bool, synchronised: bool) -> float | None:
        """Rule 3, after the earlier moves were seen ended: the start_at for this step (None:
        send it when this returns)."""
        not_before = self._free_at
        now = time.time()
        # Right after the arm was seen ending a move, its server polls nothing long.
        arm_lead = ARM_START_LEAD_AFTER_END_S if now < self._arm_quiet_until else ARM_START_LEAD_S
        if arm_moves and synchronised:
            return max(now + synchronised_lead_s(arm_lead, HAND_START_LEAD_S), not_before)
        if arm_moves and not_before + ARM_SEND_S >= now + arm_lead:
            # Sent during the settle, its variable goes out meanwhile: it starts sooner after
            # the settle than a move sent once the settle is over.
            return max(not_before, now + arm_lead)
        await _sleep_until(not_before)
        return None

    # -- ends ---------------------------------------------------------------------------

    def _watch(self, device: str, step: PlannedStep, duration_s: float | None, begun: float) -> None:
        wait_s = (duration_s or step.seconds) + max(0.0, begun - time.time()) + WAIT_MARGIN_S
        ended = asyncio.ensure_future(
            self._call(device, {"op": "wait_stop", "timeout_s": wait_s}, timeout=wait_s + WAIT_MARGIN_S)
        )
        predicted_end = None if duration_s is None else begun + duration_s
        self._moving[device] = Moving(device, step.index, ended, predicted_end, step.settle_ms / 1000.0)

    def _reap(self) -> None:
        """Moves whose device has already answered that they ended."""
        for device, moving in list(self._moving.items()):
            if moving.ended.done() and moving.seen_at is not None:
                del self._moving[device]
                self._ended_now(moving, moving.seen_at)

    async def _wait_moves(self, devices: tuple[str, ...]) -> None:
        for device in devices:
            moving = self._moving.get(device)
            if moving is None:
                continue
            await moving.ended
            if self._moving.get(device) is moving:
                del self._moving[device]
                self._ended_now(moving, moving.seen_at or time.time())

    def _ended_now(self, moving: Moving, at: float) -> None:
        if not moving.ended.done():
            moving.ended.cancel()
        if moving.device == "arm" and moving.seen_at is not None:
            # The server saw the end before this answer came: its quiet time runs from then.
            self._arm_quiet_until = moving.seen_at + ARM_QUIET_AFTER_END_S - QUIET_MARGIN_S
        if moving.seen_at is not None and moving.predicted_end is not None:
            device = moving.device
            self._late_s[device] = max(self._late_s[device], moving.seen_at - moving.predicted_end)
        if any(other.step == moving.step for other in self._moving.values()):
            return  # the step's other device still moves
        self._step_ended(moving.step, at, moving.settle_s)

    def _step_ended(self, index: int, at: float, settle_s: float = 0.0) -> None:
        timing = self.step_times[index]
        end = at + settle_s
        self._free_at = max(self._free_at, end)
        if timing.started_s is not None:
            timing.measured_s = round(end - self._origin - timing.started_s, 4)

    async def stop_devices(self) -> list[str]:
        """Stop both devices, each whatever the other does; returns what could not be stopped."""
        results = await asyncio.gather(
            self._call("arm", {"op": "stop"}, timeout=3.0), self._call("hand", {"op": "stop"}, timeout=3.0),
            return_exceptions=True,
        )
        return [
            f"{device}: {result.reason}"
            for device, result in zip(DEVICES, results, strict=True)
            if isinstance(result, Aborted)
        ]


def _arm_move_only(step: PlannedStep) -> bool:
    return step.hand is None and step.arm is not None and step.arm["op"] in MOTION_OPS


async def _sleep_until(at: float) -> None:
    delay = at - time.time()
    if delay > 0:
        await asyncio.sleep(delay)
