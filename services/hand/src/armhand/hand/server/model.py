"""What the hand server knows of the hand between two polls: the pulses read back, the
targets it commanded, which servos have a known position, and whether a move runs (with
the `done` / `error` that end one).

A joint's reported angle is its commanded target once QP (10 us resolution) agrees with it,
and the QP value otherwise, so a finished move reads back exactly what was asked.

At rest a poll reads one servo (see poll_plan): the others show their last reading, which
the open-loop board cannot have changed without a command from this server or a reset
(which that poll would have seen).

A servo has no known position while the SSC-32 answers QP 0 for it: never commanded since
power-up, or switched off with P0. The board then ignores the time of the servo's next
move and the servo jumps. The set is read from QP at the handshake and at every poll (a
board power-cycled under a live connection reads 0 again); while the link is down nothing
is known. A move the board took gives its servos a known position at once: the board
outputs the commanded pulse from then on."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable, Iterable, Mapping

import numpy as np

from armhand.hand.calibration import HandCalibration
from armhand.schemas import hand as msg

__all__ = ["QP_RESOLUTION_US", "HandModel"]

QP_RESOLUTION_US = 10
Emit = Callable[..., None]


class HandModel:
    def __init__(self, calibration: HandCalibration, emit: Emit) -> None:
        self.cal = calibration
        self.channels = tuple(sorted(calibration.channels))
        self._emit = emit
        self.version = ""
        self.pulses: dict[int, int] = {}
        self.targets: dict[int, int] = {}
        self.unpositioned: set[int] = set(self.channels)  # nothing is known before the handshake's QP
        self.moving = False
        self.stop_generation = 0  # +1 on every stop: moves queued with mode 'wait' see it
        self.last_move_sent = 0.0  # event-loop clock; a Q asked before this says nothing of the move
        self._moving_op: str | None = None
        # An untimed move (home): the board's Q says little of servos that jump, so `moving`
        # holds until their travel time at full speed has passed and QP reads the targets.
        self._hold_until = 0.0
        self._settling: dict[int, int] = {}
        self.idle = asyncio.Event()
        self.idle.set()
        self._state_key: tuple[object, ...] | None = None
        self._state: msg.HandState | None = None

    # -- what the controller said ---------------------------------------------------------

    def connected(self, version: str, moving: bool, pulses: dict[int, int]) -> None:
        """The handshake's reading: what the servos hold now is the target until someone
        commands otherwise."""
        self.version = version
        self.pulses = pulses
        self.targets = {ch: pw for ch, pw in pulses.items() if pw > 0}
        self.unpositioned = {ch for ch in self.channels if pulses.get(ch, 0) <= 0}
        self._hold_until = 0.0
        self._settling.clear()
        self._set_moving(moving, None)

    def polled(self, asked_at: float, moving: bool, pulses: dict[int, int], *, superseded: bool = False) -> None:
        """A poll's reading of some or all channels (the others keep their last reading, see
        poll_plan); `superseded`: a move or STOP went out after it was asked (its
        acknowledgement may not be in the model yet), so its Q says nothing of that."""
        self.pulses = {**self.pulses, **pulses}
        fresh = asked_at > self.last_move_sent and not superseded
        for channel, pulse in pulses.items():
            if pulse > 0:
                self.unpositioned.discard(channel)
            elif fresh and channel in self.channels:
                # QP 0 asked after our last move: the board lost it (power cycle, or P0).
                self.unpositioned.add(channel)
        if fresh:
            self._set_moving(moving or asked_at < self._hold_until or not self._settled(pulses), self._moving_op)

    def link_lost(self, reason: str) -> None:
        self.unpositioned = set(self.channels)  # whatever happened to the board meanwhile is unknown
        if self.moving:
            op = self._moving_op
            self._emit("error", f"the link went away during {op or 'a move'} ({reason}); "
                                "whether the hand finished it is unknown", level="error", op=op)
        self._set_moving(False, None, announce=False)

    def _settled(self, pulses: Mapping[int, int]) -> bool:
        """QP agrees with every target of the held move (a servo reading 0 is unpositioned again
        and has nothing to agree with)."""
        return all(abs(pulses[ch] - target) <= QP_RESOLUTION_US for ch, target in self._settling.items()
                   if pulses.get(ch, 0) > 0)

    # -- what the server did --------------------------------------------------------------

    def move_sent(self, op: str, pulses: Mapping[int, int], moving: bool, at: float, *, hold_ms: int = 0) -> None:
        """The board took a move; `hold_ms` > 0 keeps `moving` until that long after `at` and
        until QP reads the targets (a move without a time)."""
        self.last_move_sent = at
        self.targets.update(pulses)
        self.unpositioned.difference_update(ch for ch, pw in pulses.items() if pw > 0)
        self._hold_until = at + hold_ms / 1000.0
        self._settling = dict(pulses) if hold_ms > 0 else {}
        # The move that was running has not ended: it was replaced.
        self._set_moving(moving or hold_ms > 0, op, announce=False)

    def stopped(self, at: float) -> bool:
        """The board took a STOP on every channel; whether a move was running."""
        self.last_move_sent = at
        self.targets.clear()  # the servos hold wherever they stopped
        self._hold_until = at
        self._settling.clear()
        was_moving = self.moving
        self._set_moving(False, None, announce=False)
        return was_moving

    def _set_moving(self, moving: bool, op: str | None, *, announce: bool = True) -> None:
        if announce and self.moving and not moving:
            self._emit("done", f"hand {self._moving_op or 'move'} finished", op=self._moving_op or "move")
        if not moving:
            self._settling.clear()
        self.moving = moving
        self._moving_op = op if moving else None
        (self.idle.clear if moving else self.idle.set)()

    # -- what the servos would do ---------------------------------------------------------

    def travel_ms(self, pulses: Mapping[int, int]) -> int:
        """The longest any servo takes to reach its pulse at its own full speed: from the
        pulse QP last read, or across its whole pulse range when its position is unknown."""
        longest = 0.0
        for channel, target in pulses.items():
            joint_id = self.cal.joint_of(channel)
            if joint_id is None:
                continue
            joint = self.cal.joint(joint_id.finger, joint_id.joint)
            lo, hi = joint.pulse_range_us
            here = self.pulses.get(channel, 0)
            distance = float(hi - lo) if channel in self.unpositioned or here <= 0 else abs(target - here)
            longest = max(longest, distance / joint.servo.speed_us_per_s)
        return math.ceil(longest * 1000.0)

    def servos(self, channels: Iterable[int]) -> list[msg.HandServo]:
        """The hand servos on `channels` (channels not wired to the hand left out), finger by finger."""
        servos = []
        for channel in set(channels):
            joint_id = self.cal.joint_of(channel)
            if joint_id is not None:
                servos.append(msg.HandServo(finger=joint_id.finger, joint=joint_id.joint, channel=channel,
                                            name=str(joint_id)))
        return sorted(servos, key=lambda servo: (servo.finger, servo.joint))

    # -- the state ------------------------------------------------------------------------

    def joint_angles(self) -> np.ndarray:
        shown = {}
        for channel, pulse in self.pulses.items():
            target = self.targets.get(channel)
            if pulse <= 0:
                continue  # servo off or never commanded: no angle
            shown[channel] = target if target is not None and abs(pulse - target) <= QP_RESOLUTION_US else pulse
        angles = self.cal.pulses_by_channel_to_angles(shown)
        angles[0, :4] = 0.0  # fingers 1-4 have no abduction joint: always 0
        return angles

    def to_state(self, *, connected: bool, fault: str | None) -> msg.HandState:
        """The state as published; at rest the same reading comes 100 times a second, so
        the last state is reused while nothing it shows has changed (the publisher stamps
        it afresh each time)."""
        key = (connected, self.moving, fault, tuple(self.pulses.items()), tuple(self.targets.items()),
               tuple(self.unpositioned))
        if key != self._state_key or self._state is None:
            self._state_key, self._state = key, self._build_state(connected, fault)
        return self._state

    def _build_state(self, connected: bool, fault: str | None) -> msg.HandState:
        unpositioned = sorted(self.unpositioned)
        return msg.HandState(
            connected=connected,
            moving=self.moving,
            q=self.joint_angles().tolist(),
            pw={str(ch): int(pw) for ch, pw in self.pulses.items()},
            fault=fault,
            unpositioned=unpositioned,
            unpositioned_joints=self.servos(unpositioned),
        )
