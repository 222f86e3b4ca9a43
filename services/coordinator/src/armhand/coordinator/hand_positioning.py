"""Whether a sequence would give hand servos that have no known position a timed move.

After power-up the SSC-32 does not know where a servo is and ignores the time of its first
move, so the hand server refuses a timed move of such a servo (`not_ready`). Met only at
that step, the refusal would come after the earlier steps had moved the arm; so the whole
plan is checked before step 1 against the servos the hand server reports unpositioned, and
refused with the hand server's own sentence, naming the step. The coordinator does not
position the hand on its own: a sequence that needs it starts with a `home` step (the
stored pick sequences do); a move without a time (ms 0) positions the servos it names too."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import msgspec

from armhand.coordinator.planning import MOTION_OPS, PlannedStep
from armhand.runtime import Node, NoService, Refused, RequestTimeout
from armhand.schemas import decode_plain, encode
from armhand.schemas.hand import HandServo, unpositioned_refusal

__all__ = ["check_hand_positioned", "unpositioned_servos"]

_MOVE_PULSES_DEFAULT_MS = 1000  # schemas.hand.MovePulses.ms


async def unpositioned_servos(node: Node, hand_cmd_key: str, timeout: float = 3.0) -> list[HandServo]:
    """The hand servos with no known position now, from the hand server's get_state."""
    try:
        reply = decode_plain(await node.request(hand_cmd_key, encode({"op": "get_state"}), timeout=timeout))
    except (NoService, RequestTimeout, Refused) as error:
        raise Refused("not_ready", f"the hand server did not give its state: {error}; nothing was moved") from None
    return msgspec.convert(reply.get("unpositioned_joints") or [], list[HandServo])


def check_hand_positioned(steps: Iterable[PlannedStep], unpositioned: Iterable[HandServo]) -> None:
    """Refuse (`not_ready`, naming the step and the servos) the first step that would move a
    servo with no known position with a time; `home` and untimed moves position servos."""
    unknown = {servo.channel: servo for servo in unpositioned}
    channel_of = {(servo.finger, servo.joint): servo.channel for servo in unknown.values()}
    for step in steps:
        hand = step.hand
        if hand is None:
            continue
        if hand["op"] == "home":
            if _starts_with_the_arm(step):
                raise Refused("bad_request", f"{_label(step)}: home moves the hand without a time, so it cannot "
                                             "start together with an arm move; give it a step of its own "
                                             "(or sync: false); nothing was moved")
            unknown.clear()
            continue
        channels = _channels(hand, channel_of)
        involved = sorted((unknown[channel] for channel in channels if channel in unknown),
                          key=lambda servo: (servo.finger, servo.joint))
        if not involved:
            continue
        if _timed(step):
            raise Refused("not_ready", f"{_label(step)}: {unpositioned_refusal(involved)}; nothing was moved")
        for channel in channels:
            unknown.pop(channel, None)


def _starts_with_the_arm(step: PlannedStep) -> bool:
    """The runner gives both commands one start time (as in runner.Runner._execute)."""
    return step.sync and step.arm is not None and step.arm["op"] in MOTION_OPS


def _timed(step: PlannedStep) -> bool:
    hand = step.hand or {}
    ms = hand.get("ms")
    if ms is None and hand.get("op") == "move_pulses":
        ms = _MOVE_PULSES_DEFAULT_MS
    return (ms or 0) > 0 or _starts_with_the_arm(step)


def _channels(hand: dict[str, Any], channel_of: dict[tuple[int, int], int]) -> set[int]:
    """The channels of the servos a hand move names that are in `channel_of` (move: the joints
    given in q; move_pulses: its channels)."""
    if hand["op"] == "move_pulses":
        return {int(channel) for channel in hand.get("pw", {})}
    if hand["op"] != "move":
        return set()
    channels = set()
    for row, values in enumerate(hand.get("q") or []):
        for column, value in enumerate(values):
            if value is not None and not math.isnan(value) and (column + 1, row + 1) in channel_of:
                channels.add(channel_of[(column + 1, row + 1)])
    return channels


def _label(step: PlannedStep) -> str:
    number = f"step {step.index + 1}"
    return number if step.name == number else f"{number} ({step.name})"
