"""The user at the hand during `armhand hand calibrate`: sees the fingers (the simulator's
pulses read through the hidden calibration the tool is not told) and types the keys."""

from __future__ import annotations

import asyncio
import math
import re

from armhand.hand.calibrate.marks import MARKS, ServoMarks
from armhand.hand.calibration import HandCalibration, JointCalibration
from armhand.hand.simulator import Ssc32Simulator
from tests.bringup.pty_terminal import PtyTerminal

MARK_KEY = {"lower": "[", "zero": "0", "ninety": "9", "upper": "]"}
OUT_OF_REACH_KEY = {"lower": "{", "upper": "}"}
STEP_KEYS = ((100, "3"), (10, "2"), (1, "1"))


def jog_keys(delta: int) -> str:
    """Coarse steps first, then finer ones, as a user closes in on a mark."""
    keys, sign = "", "+" if delta > 0 else "-"
    rest = abs(delta)
    for size, key in STEP_KEYS:
        count, rest = divmod(rest, size)
        if count:
            keys += key + sign * count
    return keys


def reachable_angles(joint: JointCalibration, hidden: JointCalibration) -> tuple[float, float]:
    """The joint's angles the servo's pulse range reaches, as the user would find them."""
    lo_pw, hi_pw = joint.pulse_range_us
    a, b = sorted((hidden.pulse_to_angle(lo_pw), hidden.pulse_to_angle(hi_pw)))
    return max(a, hidden.mechanical_deg[0]), min(b, hidden.mechanical_deg[1])


class HandUser:
    def __init__(self, term: PtyTerminal, sim: Ssc32Simulator, hidden: HandCalibration) -> None:
        self.term, self.sim, self.hidden = term, sim, hidden
        self.pulse = 0

    async def sees(self, channel: int, pulse: int, timeout: float = 20.0) -> None:
        """Until the finger is there (the servo's pulse, as the simulator drives it)."""
        async with asyncio.timeout(timeout):
            while round(self.sim.pulse(channel)) != pulse:
                await asyncio.sleep(0.01)

    async def go_to(self, joint: JointCalibration, pulse: int) -> None:
        if pulse != self.pulse:
            self.term.type(jog_keys(pulse - self.pulse))
            await self.term.expect(rf"\[ch {joint.channel}\] pulse {pulse} us")
            self.pulse = pulse
        await self.sees(joint.channel, pulse)

    async def calibrate(self, joint: JointCalibration, number: int, total: int) -> None:
        """Position, jog to every mark the servo reaches, mark it, accept."""
        name = re.escape(str(joint.id))
        await self.term.expect(rf"servo {number} of {total}: {name}, channel {joint.channel}\b")
        self.pulse = int((await self.term.expect(rf"\[ch {joint.channel}\] pulse (\d+) us")).group(1))
        hidden = self.hidden.joint(joint.finger, joint.joint)
        lo_pw, hi_pw = joint.pulse_range_us
        marks = ServoMarks(*joint.mechanical_deg)
        out_of_reach = []
        for kind in MARKS:
            if not marks.applies(kind):
                continue
            target = hidden.angle_to_pulse(marks.angle_of(kind))
            if not lo_pw <= target <= hi_pw:
                if kind.end:
                    self.term.type(OUT_OF_REACH_KEY[kind.key])
                    await self.term.expect(rf"{kind.label} of {name}: out of the servo's reach")
                    out_of_reach.append(kind.key)
                continue
            await self.go_to(joint, target)
            self.term.type(MARK_KEY[kind.key])
            await self.term.expect(rf"{kind.label} \({marks.angle_of(kind):g} deg\) of {name} at {target} us")
        # Where an end is out of reach: a round angle the user can read, near the servo's limit.
        lo_q, hi_q = reachable_angles(joint, hidden)
        for key in out_of_reach:
            angle = math.ceil(lo_q / 5) * 5 + 5 if key == "lower" else math.floor(hi_q / 5) * 5 - 5
            if angle in (0, 90):
                continue
            await self.go_to(joint, hidden.angle_to_pulse(angle))
            self.term.type(f"a{angle}\r")
            await self.term.expect(rf"{angle:g} deg of {name} at {self.pulse} us")
        self.term.type("\r")
        await self.term.expect(rf"{name}: -?\d+ us at 0 deg")
