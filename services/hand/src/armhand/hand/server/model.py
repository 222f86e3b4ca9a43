"""What the hand server knows of the hand between two polls: the pulses read back, the
targets it commanded, and whether a move runs (with the `done` / `error` that end one).

A joint's reported angle is its commanded target once QP (10 us resolution) agrees with it,
and the QP value otherwise, so a finished move reads back exactly what was asked."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Mapping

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
        self.moving = False
        self.stop_generation = 0  # +1 on every stop: moves queued with mode 'wait' see it
        self.last_move_sent = 0.0  # event-loop clock; a Q asked before this says nothing of the move
        self._moving_op: str | None = None
        self.idle = asyncio.Event()
        self.idle.set()

    # -- what the controller said ---------------------------------------------------------

    def connected(self, version: str, moving: bool, pulses: dict[int, int]) -> None:
        """The handshake's reading: what the servos hold now is the target until someone
        commands otherwise."""
        self.version = version
        self.pulses = pulses
        self.targets = {ch: pw for ch, pw in pulses.items() if pw > 0}
        self._set_moving(moving, None)

    def polled(self, asked_at: float, moving: bool, pulses: dict[int, int]) -> None:
        self.pulses = pulses
        if asked_at > self.last_move_sent:
            self._set_moving(moving, self._moving_op)

    def link_lost(self, reason: str) -> None:
        if self.moving:
            op = self._moving_op
            self._emit("error", f"the link went away during {op or 'a move'} ({reason}); "
                                "whether the hand finished it is unknown", level="error", op=op)
        self._set_moving(False, None, announce=False)

    # -- what the server did --------------------------------------------------------------

    def move_sent(self, op: str, pulses: Mapping[int, int], moving: bool, at: float) -> None:
        self.last_move_sent = at
        self.targets.update(pulses)
        self._set_moving(moving, op, announce=False)  # the move that was running has not ended: it was replaced

    def stopped(self, at: float) -> bool:
        """The board took a STOP on every channel; whether a move was running."""
        self.last_move_sent = at
        self.targets.clear()  # the servos hold wherever they stopped
        was_moving = self.moving
        self._set_moving(False, None, announce=False)
        return was_moving

    def _set_moving(self, moving: bool, op: str | None, *, announce: bool = True) -> None:
        if announce and self.moving and not moving:
            self._emit("done", f"hand {self._moving_op or 'move'} finished", op=self._moving_op or "move")
        self.moving = moving
        self._moving_op = op if moving else None
        (self.idle.clear if moving else self.idle.set)()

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
        return msg.HandState(
            connected=connected,
            moving=self.moving,
            q=self.joint_angles().tolist(),
            pw={str(ch): int(pw) for ch, pw in self.pulses.items()},
            fault=fault,
        )
