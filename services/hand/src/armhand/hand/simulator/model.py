"""What an SSC-32 does with a command: servo pulse ramps in time, and the reply bytes.

Sans-I/O: every call takes `now` (seconds, any monotonic clock), so tests can drive it
with made-up times and the pty front end (`ssc32_simulator`) passes the loop's clock.

Behaviour modelled (the SSC-32's documented command set):
- A group move starts every servo in it at once and ends them together. Its duration is
  the longest of: T, and each servo's distance / its rate, where the rate is its S if
  given, else (when the line has no T either) the servo's own speed. The servo's own
  speed is its datasheet speed converted with the nominal 2000 µs per 180 deg (~11.1
  µs/deg): SG90 60 deg / 0.14 s -> ~4762 µs/s, HS-225BB 60 deg / 0.12 s -> ~5556 µs/s.
  (The real controller would jump the pulse at once and let the servo lag; ramping at
  the servo's speed is what the hand would actually do, and what QP then approximates.)
- Pulses ramp linearly in real time. A move that arrives while another runs starts each
  of its servos from its current interpolated pulse (as the SSC-32 does); servos not
  named in the new line carry on with their own ramps.
- A servo with no known position (after power-up, or after P0) jumps to its target.
- Firmware clamping: P1..499 -> 500, P2501..3000 -> 2500; P0 switches the pulse off.
- `STOP <ch>` freezes that servo at its current pulse.
- `Q` -> `.` idle / `+` moving; each `QP<ch>` -> one byte, pulse / 10 rounded (0 when off);
  `VER` -> the version string and CR.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

from armhand.hand.simulator.parser import (
    SimCommand,
    SimGroupMove,
    SimQueryMoving,
    SimQueryPulses,
    SimStop,
    SimVersion,
)

__all__ = ["DEFAULT_VERSION", "SG90_OWN_SPEED_US_PER_S", "Ssc32Model", "firmware_clamp"]

DEFAULT_VERSION = "SSC32-V2.50USB"
NOMINAL_US_PER_DEG = 2000.0 / 180.0
SG90_OWN_SPEED_US_PER_S = 60.0 / 0.14 * NOMINAL_US_PER_DEG  # for channels with no servo data
PULSE_MIN_US = 500
PULSE_MAX_US = 2500


def firmware_clamp(pulse_us: int) -> int:
    """The firmware's treatment of a P value: 0 stays 0 (off), the rest into 500..2500."""
    if pulse_us == 0:
        return 0
    return min(max(pulse_us, PULSE_MIN_US), PULSE_MAX_US)


@dataclass(frozen=True)
class _Ramp:
    """A linear pulse ramp from `start_us` at `start_s` to `target_us` at `end_s`."""

    start_us: float
    target_us: float
    start_s: float
    end_s: float

    def pulse_at(self, now: float) -> float:
        if now >= self.end_s or self.end_s <= self.start_s:
            return self.target_us
        if now <= self.start_s:
            return self.start_us
        fraction = (now - self.start_s) / (self.end_s - self.start_s)
        return self.start_us + (self.target_us - self.start_us) * fraction

    def moving_at(self, now: float) -> bool:
        return now < self.end_s and self.target_us != self.start_us


class Ssc32Model:
    """State of the 32 channels of a simulated SSC-32."""

    def __init__(self, own_speed_us_per_s: Mapping[int, float] | None = None, *,
                 default_own_speed_us_per_s: float = SG90_OWN_SPEED_US_PER_S,
                 initial_pulses: Mapping[int, int] | None = None,
                 version: str = DEFAULT_VERSION) -> None:
        self._own_speed = dict(own_speed_us_per_s or {})
        self._default_own_speed = default_own_speed_us_per_s
        self.version = version
        # Channel -> ramp; a channel absent here has its pulse off (position unknown).
        self._ramps: dict[int, _Ramp] = {}
        for channel, pulse in (initial_pulses or {}).items():
            pulse = firmware_clamp(int(pulse))
            if pulse:
                self._ramps[channel] = _Ramp(pulse, pulse, 0.0, 0.0)
        self.last_move_duration_s: float | None = None  # for tests and logs
        # (start time, duration) of recent group moves, on the model's clock: benchmarks
        # measure arm/hand start and end skew from it.
        self.move_history: deque[tuple[float, float]] = deque(maxlen=1000)

    # -- state ----------------------------------------------------------------------------

    def pulse(self, channel: int, now: float) -> float:
        """Current (interpolated, unrounded) pulse of `channel`; 0 when off."""
        ramp = self._ramps.get(channel)
        return 0.0 if ramp is None else ramp.pulse_at(now)

    def pulses(self, now: float) -> dict[int, int]:
        """Channel -> current pulse (rounded) for every channel whose pulse is on."""
        return {channel: int(ramp.pulse_at(now) + 0.5) for channel, ramp in sorted(self._ramps.items())}

    def targets(self) -> dict[int, int]:
        """Channel -> pulse each channel is heading to (or holds)."""
        return {channel: int(ramp.target_us + 0.5) for channel, ramp in sorted(self._ramps.items())}

    def is_moving(self, now: float) -> bool:
        return any(ramp.moving_at(now) for ramp in self._ramps.values())

    def moving_channels(self, now: float) -> list[int]:
        return sorted(channel for channel, ramp in self._ramps.items() if ramp.moving_at(now))

    def moves_end_at(self) -> float | None:
        """When the last running ramp ends (None when nothing was ever moved)."""
        return max((ramp.end_s for ramp in self._ramps.values()), default=None)

    def own_speed_us_per_s(self, channel: int) -> float:
        return self._own_speed.get(channel, self._default_own_speed)

    # -- commands -------------------------------------------------------------------------

    def execute(self, command: SimCommand, now: float) -> bytes:
        """Apply `command` at time `now`; returns the reply bytes (often none)."""
        if isinstance(command, SimGroupMove):
            self._group_move(command, now)
            return b""
        if isinstance(command, SimQueryMoving):
            return b"+" if self.is_moving(now) else b"."
        if isinstance(command, SimQueryPulses):
            return bytes(min(255, int(self.pulse(channel, now) / 10 + 0.5))
                         for channel in command.channels)
        if isinstance(command, SimVersion):
            return self.version.encode("ascii") + b"\r"
        if isinstance(command, SimStop):
            ramp = self._ramps.get(command.channel)
            if ramp is not None:
                here = ramp.pulse_at(now)
                self._ramps[command.channel] = _Ramp(here, here, now, now)
            return b""
        return b""

    def _group_move(self, move: SimGroupMove, now: float) -> None:
        # Last one wins if a channel appears twice, as a character-stream parser would do.
        targets = {servo.channel: servo for servo in move.servos}
        duration = (move.time_ms or 0) / 1000.0
        ramping: dict[int, tuple[float, float]] = {}
        for channel, servo in targets.items():
            target = firmware_clamp(servo.pulse_us)
            if target == 0:
                self._ramps.pop(channel, None)  # pulse off: the servo goes limp, position lost
                continue
            if channel not in self._ramps:
                self._ramps[channel] = _Ramp(target, target, now, now)  # unknown start: jump
                continue
            start = self._ramps[channel].pulse_at(now)
            ramping[channel] = (start, target)
            # S = 0 is treated as "no speed given".
            rate = servo.speed_us_per_s or (None if move.time_ms is not None
                                            else self.own_speed_us_per_s(channel))
            if rate:
                duration = max(duration, abs(target - start) / rate)
        for channel, (start, target) in ramping.items():
            self._ramps[channel] = _Ramp(start, target, now, now + duration)
        self.last_move_duration_s = duration
        self.move_history.append((now, duration))
