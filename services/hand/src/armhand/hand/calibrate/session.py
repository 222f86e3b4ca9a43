"""The interactive calibration, servo after servo: position it, jog it from the keyboard,
take the user's marks, fit its line.

Moves: a servo is first positioned with a move without a time (after power-up the SSC-32
does not know where it is and would ignore a time anyway; the hand server refuses a timed
move of such a servo), then every jog is a short timed move at the jog rate, so a finger
creeps towards its stop instead of slamming into it. Jog keys typed while a jog runs are
added up into the next one. Space stops the hand at once (an urgent key: it does not wait
for the jog in progress)."""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Sequence
from dataclasses import dataclass

from armhand.hand.calibrate.calibration_writer import Calibrated
from armhand.hand.calibrate.hand_link import HandLink
from armhand.hand.calibrate.marks import MARKS, WARN_OFF_DEG, FitError, ServoMarks, fit_line
from armhand.hand.calibrate.texts import KEYS_HELP, MARK_KEYS, UNREACHABLE_KEYS, heading, status
from armhand.hand.calibration import JointCalibration
from armhand.hand.joint_matrix import JointId
from armhand.runtime import NoService, Refused, RequestTimeout
from armhand.runtime.terminal import Keyboard, Screen

__all__ = ["STEPS_US", "CalibrationSession", "Outcome"]

STEPS_US = (1, 10, 100)
MIN_JOG_MS = 20
_BY_KIND = {kind.key: kind for kind in MARKS}
_JOG_DOWN = ("-", "left")
_JOG_UP = ("+", "=", "right")


@dataclass
class Outcome:
    write: bool
    results: dict[JointId, Calibrated]


class CalibrationSession:
    def __init__(self, link: HandLink, joints: Sequence[JointCalibration], screen: Screen, *,
                 step_us: int = 10, jog_rate_us_per_s: float = 1000.0) -> None:
        self.link, self.joints = link, list(joints)
        self.screen = screen
        self.step = step_us
        self.jog_rate = jog_rate_us_per_s
        self.marks = {joint.id: ServoMarks(*joint.mechanical_deg) for joint in self.joints}
        self.results: dict[JointId, Calibrated] = {}
        self.index = 0
        self.pulse: int | None = None  # what this servo was last sent, us
        self._pending_us = 0
        self._rest: list[str] = []  # keys of the batch being handled
        self._confirm_quit = False
        self._stopping: asyncio.Task[None] | None = None

    @property
    def joint(self) -> JointCalibration:
        return self.joints[self.index]

    # -- the loop -------------------------------------------------------------------------

    async def run(self, keyboard: Keyboard) -> Outcome:
        """Until every servo is done, `w` or `q`; the keyboard's urgent space calls stop_now."""
        self.keyboard = keyboard
        self.screen.say(KEYS_HELP)
        await self._select(0)
        while True:
            self._rest = await keyboard.next()
            await self._after_stop()
            while self._rest:
                outcome = await self._key(self._rest.pop(0))
                if outcome is not None:
                    return outcome
            await self._flush_jog()
            await self._after_stop()
            self._draw()

    async def _read_line(self, prompt: str) -> str | None:
        """A typed line; the keys after it in the same batch are handled after it."""
        self.keyboard.push_back(self._rest)
        self._rest = []
        return await self.keyboard.read_line(self.screen, prompt)

    def stop_now(self) -> None:
        """The urgent stop key: the STOP goes out now, whatever the loop is waiting for."""
        if self._stopping is None or self._stopping.done():
            self._stopping = asyncio.get_running_loop().create_task(self._stop())

    async def _stop(self) -> None:
        try:
            await self.link.stop()
            self.screen.say("STOPPED: the hand holds where it is")
        except (Refused, NoService, RequestTimeout) as error:
            self.screen.say(f"the stop was not confirmed: {error}; switch the servo power off if anything moves")

    # -- keys -----------------------------------------------------------------------------

    async def _key(self, key: str) -> Outcome | None:
        if self._confirm_quit:
            self._confirm_quit = False
            if key in ("y", "Y"):
                return Outcome(False, self.results)
            self.screen.say("not quitting")
            return None
        if key in _JOG_DOWN or key in _JOG_UP:
            self._pending_us += self.step if key in _JOG_UP else -self.step
            return None
        if key in ("1", "2", "3"):  # the jogs so far are counted in us: a new step needs no flush
            self.step = STEPS_US[int(key) - 1]
            return None
        if key in ("up", "down"):
            at = STEPS_US.index(self.step) if self.step in STEPS_US else 1
            self.step = STEPS_US[min(max(at + (1 if key == "up" else -1), 0), len(STEPS_US) - 1)]
            return None
        await self._flush_jog()
        if key in MARK_KEYS:
            self._mark(MARK_KEYS[key])
        elif key == "a":
            await self._mark_typed()
        elif key in UNREACHABLE_KEYS:
            kind = _BY_KIND[UNREACHABLE_KEYS[key]]
            self.marks[self.joint.id].unreachable(kind)
            self.screen.say(f"{kind.label} of {self.joint.id}: out of the servo's reach")
        elif key == "c":
            self.marks[self.joint.id].clear()
            self.screen.say(f"marks of {self.joint.id} cleared")
        elif key in ("enter", "n"):
            return await self._accept()
        elif key == "s":
            self.results.pop(self.joint.id, None)
            self.screen.say(f"{self.joint.id} skipped: the file keeps its values")
            return await self._next()
        elif key == "b":
            if self.index > 0:
                await self._select(self.index - 1)
        elif key == "p":
            await self._position(self.pulse if self.pulse is not None else self._start_pulse(None))
        elif key == "w":
            return Outcome(True, self.results)
        elif key == "q":
            self._confirm_quit = True
            self.screen.say("quit without writing the file? y: quit, any other key: go on")
        elif key == "?":
            self.screen.say(KEYS_HELP)
        return None

    def _mark(self, key: str) -> None:
        kind, marks = _BY_KIND[key], self.marks[self.joint.id]
        if not marks.applies(kind):
            self.screen.say(f"{kind.label} is not in the mechanical range of {self.joint.id} "
                            f"({marks.lo_deg:g}..{marks.hi_deg:g} deg): nothing marked")
        elif self.pulse is None:
            self.screen.say("the servo has not been positioned yet: press p first")
        else:
            marks.mark(kind, self.pulse)
            self.screen.say(f"{kind.label} ({marks.angle_of(kind):g} deg) of {self.joint.id} at {self.pulse} us")

    async def _mark_typed(self) -> None:
        if self.pulse is None:
            self.screen.say("the servo has not been positioned yet: press p first")
            return
        marks, pulse = self.marks[self.joint.id], self.pulse
        text = await self._read_line(f"angle of {self.joint.id} at {pulse} us, deg (Enter; Esc cancels): ")
        if text is None or not text.strip():
            self.screen.say("no angle: nothing marked")
            return
        try:
            angle = float(text)
        except ValueError:
            angle = math.nan
        if not math.isfinite(angle):
            self.screen.say(f"not marked: {text.strip()!r} is not an angle in degrees")
            return
        try:
            kind = marks.mark_angle(angle, pulse)
        except ValueError as error:
            self.screen.say(f"not marked: {error}")
            return
        named = f" ({kind.label})" if kind is not None else ""
        self.screen.say(f"{angle:g} deg{named} of {self.joint.id} at {pulse} us")

    async def _accept(self) -> Outcome | None:
        marks = self.marks[self.joint.id]
        try:
            line = fit_line(marks)
        except FitError as error:
            self.screen.say(f"{self.joint.id}: {error}")
            return None
        self.results[self.joint.id] = Calibrated(line, marks.describe())
        warning = (f"; WARNING: a mark is {line.worst_off_deg:.1f} deg off the line (servo not linear, or a mark "
                   "misplaced: c and mark again if in doubt)") if line.worst_off_deg > WARN_OFF_DEG else ""
        self.screen.say(f"{self.joint.id}: {line.pulse_at_0_us:.0f} us at 0 deg, {line.pulse_at_90_us:.0f} us at "
                        f"90 deg (marks within {line.worst_off_deg:.1f} deg of the line){warning}")
        return await self._next()

    async def _next(self) -> Outcome | None:
        if self.index + 1 >= len(self.joints):
            self.screen.say("every servo done")
            return Outcome(True, self.results)
        await self._select(self.index + 1)
        return None

    # -- moves ----------------------------------------------------------------------------

    async def _select(self, index: int) -> None:
        self.index, self._pending_us = index, 0
        joint = self.joint
        self.screen.say(heading(index + 1, len(self.joints), joint, self.marks[joint.id]))
        known = None
        with contextlib.suppress(Refused, NoService, RequestTimeout):
            state = await self.link.state()
            pulse = state.pw.get(str(joint.channel), 0)
            unpositioned = getattr(state, "unpositioned", [])
            known = pulse if pulse > 0 and joint.channel not in unpositioned else None
        self.pulse = None
        await self._position(self._start_pulse(known), known is None)
        self._draw()

    def _start_pulse(self, known: int | None) -> int:
        """Where the servo goes first: where it is when known (read back to 10 us), else the
        middle of its usable range by the file's calibration, away from both stops."""
        lo, hi = self.joint.pulse_range_us
        if known is not None:
            return min(max(known, lo), hi)
        usable_lo, usable_hi = self.joint.usable_deg
        return min(max(self.joint.angle_to_pulse((usable_lo + usable_hi) / 2.0), lo), hi)

    async def _position(self, pulse: int, unknown: bool = False) -> None:
        try:
            await self.link.move_pulse(self.joint.channel, pulse, ms=0)
            await self.link.wait_stop(10.0)
        except (Refused, NoService, RequestTimeout) as error:
            self.screen.say(f"positioning {self.joint.id} at {pulse} us failed: {error}")
            return
        self.pulse = pulse
        how = ("it had no known position, so it jumped there at its own speed" if unknown
               else "without a time, from where it was")
        self.screen.say(f"  {self.joint.id} positioned at {pulse} us ({how})")

    async def _flush_jog(self) -> None:
        delta, self._pending_us = self._pending_us, 0
        if delta == 0:
            return
        if self.pulse is None:
            self.screen.say("the servo has no known position: press p to position it first")
            return
        lo, hi = self.joint.pulse_range_us
        target = min(max(self.pulse + delta, lo), hi)
        if target != self.pulse + delta:
            self.screen.say(f"at the end of the servo's pulse range ({lo}..{hi} us): {target} us")
        if target == self.pulse:
            return
        ms = max(MIN_JOG_MS, math.ceil(abs(target - self.pulse) / self.jog_rate * 1000.0))
        try:
            await self.link.move_pulse(self.joint.channel, target, ms)
        except Refused as error:
            hint = "; press p to position it without a time" if error.code == "not_ready" else ""
            self.screen.say(f"jog refused ({error.code}): {error.message}{hint}")
            return
        except (NoService, RequestTimeout) as error:
            self.screen.say(f"jog not confirmed: {error}")
            return
        self.pulse = target
        with contextlib.suppress(Refused, NoService, RequestTimeout):
            await self.link.wait_stop(ms / 1000.0 + 10.0)

    async def _after_stop(self) -> None:
        """A stop may have left the servo short of the last jog: go on from where it is."""
        if self._stopping is None or not self._stopping.done():
            return
        self._stopping = None
        with contextlib.suppress(Refused, NoService, RequestTimeout):
            state = await self.link.state()
            pulse = state.pw.get(str(self.joint.channel), 0)
            if pulse > 0:
                self.pulse = pulse

    def _draw(self) -> None:
        self.screen.status(status(self.joint, self.pulse, self.step, self.marks[self.joint.id]))
