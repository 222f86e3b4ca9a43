"""The arm jog pendant on a terminal: keys step one joint (MVJ) or one tool-frame axis (MVT on a
line) at a time, at the chosen step and speed, and teach the current pose under a name.

Each jog is one small move: the server checks it like any other (joint limits, reach, the
cell's envelope) and a refusal is shown, with nothing moved. Jog keys typed while a jog runs
add up into the next one. Space stops the arm at once (an urgent key: it does not wait for
the jog in progress). Before every jog the arm's published state must show the operation
right and servo power on, or the jog is refused with what to do."""

from __future__ import annotations

import asyncio
import contextlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from armhand.client.cell import Cell
from armhand.client.cli.pose_file import NAME, PoseFileError, save_pose
from armhand.runtime import NoService, Refused, RequestTimeout
from armhand.runtime.terminal import Keyboard, Screen

__all__ = ["JOINT_STEPS_DEG", "SPEEDS", "TOOL_STEPS_MM", "JogSession"]

JOINT_STEPS_DEG = (0.1, 0.5, 1.0, 5.0, 10.0, 30.0)
TOOL_STEPS_MM = (0.1, 0.5, 1.0, 5.0, 10.0, 50.0)
SPEEDS = (1, 2, 5, 10, 25, 50, 100)  # OVRD, %
JOINTS = ("J1", "J2", "J3", "J4", "J5", "J6")
TOOL_AXES = ("X", "Y", "Z", "A", "B", "C")  # along / about the tool frame's axes
_ERRORS = (Refused, NoService, RequestTimeout)

KEYS_HELP = """keys:
  j   t                 jog joints (MVJ) / the tool frame (X Y Z mm, A B C deg, on a line)
  1 .. 6                which joint (J1..J6) or tool axis (X Y Z A B C)
  - / +  or left/right  one step down / up (repeat: the steps add up)
  down / up             smaller / larger step
  <   >                 slower / faster (OVRD)
  p                     save the current pose under a name in the cell file's [poses]
  space                 STOP the arm at once
  q                     quit
  ?                     these keys"""


@dataclass
class JogSettings:
    step_deg: float = 1.0
    step_mm: float = 1.0
    speed: int = 10


class JogSession:
    def __init__(self, cell: Cell, screen: Screen, settings: JogSettings, cell_file: Path | None) -> None:
        self.cell, self.arm, self.screen = cell, cell.arm, screen
        self.settings = settings
        self.cell_file = cell_file
        self.tool_mode = False
        self.axis = 0
        self.q: list[float] | None = None
        self._pending = 0  # steps typed, not yet sent
        self._rest: list[str] = []
        self._stopping: asyncio.Task[None] | None = None

    # -- the loop -------------------------------------------------------------------------

    async def run(self, keyboard: Keyboard) -> None:
        self.keyboard = keyboard
        self.screen.say(KEYS_HELP)
        await self._set_speed(self.settings.speed)
        await self._read_joints()
        self._draw()
        while True:
            self._rest = await keyboard.next()
            while self._rest:
                if await self._key(self._rest.pop(0)):
                    return
            await self._flush()
            self._draw()

    def stop_now(self) -> None:
        """The urgent stop key: STOP goes out now, whatever the loop is waiting for."""
        if self._stopping is None or self._stopping.done():
            self._stopping = asyncio.get_running_loop().create_task(self._stop())

    async def _stop(self) -> None:
        try:
            await self.arm.stop()
            self.screen.say("STOPPED")
        except _ERRORS as error:
            self.screen.say(f"the stop was not confirmed: {error}; use the emergency stop if the arm moves")

    # -- keys -----------------------------------------------------------------------------

    async def _key(self, key: str) -> bool:
        """Handle one key; True to quit."""
        if key in ("-", "left", "+", "=", "right"):
            self._pending += -1 if key in ("-", "left") else 1
            return False
        await self._flush()
        if key in ("j", "t"):
            self.tool_mode = key == "t"
        elif key in "123456" and len(key) == 1:
            self.axis = int(key) - 1
        elif key in ("up", "down"):
            self._change_step(1 if key == "up" else -1)
        elif key in ("<", ">"):
            at = min(range(len(SPEEDS)), key=lambda i: abs(SPEEDS[i] - self.settings.speed))
            await self._set_speed(SPEEDS[min(max(at + (1 if key == ">" else -1), 0), len(SPEEDS) - 1)])
        elif key == "p":
            await self._save()
        elif key == "q":
            return True
        elif key == "?":
            self.screen.say(KEYS_HELP)
        return False

    def _change_step(self, by: int) -> None:
        mm = self.tool_mode and self.axis < 3
        steps = TOOL_STEPS_MM if mm else JOINT_STEPS_DEG
        now = self.settings.step_mm if mm else self.settings.step_deg
        at = min(range(len(steps)), key=lambda i: abs(steps[i] - now))
        chosen = steps[min(max(at + by, 0), len(steps) - 1)]
        if mm:
            self.settings.step_mm = chosen
        else:
            self.settings.step_deg = chosen

    async def _set_speed(self, speed: int) -> None:
        try:
            await self.arm.ovrd(speed)
            self.settings.speed = speed
        except _ERRORS as error:
            self.screen.say(f"speed not set: {error}")

    # -- moves ----------------------------------------------------------------------------

    @property
    def _axis_name(self) -> str:
        return (TOOL_AXES if self.tool_mode else JOINTS)[self.axis]

    @property
    def _step(self) -> float:
        return self.settings.step_mm if self.tool_mode and self.axis < 3 else self.settings.step_deg

    async def _ready(self) -> str | None:
        """Why the arm may not be jogged now (None: it may)."""
        try:
            state: dict[str, Any] = await self.arm.state()
        except TimeoutError:
            return "no arm state arrives: is the arm server running?"
        if not state.get("connected"):
            return "the arm server has no controller on its line"
        missing = [what for what, flag in (("the operation right (`armhand arm cntl on`)", "control"),
                                           ("servo power (`armhand arm servo on`)", "servo")) if not state.get(flag)]
        return f"turn on {' and '.join(missing)} first" if missing else None

    async def _flush(self) -> None:
        steps, self._pending = self._pending, 0
        if steps == 0:
            return
        why = await self._ready()
        if why is not None:
            self.screen.say(f"jog refused: {why}; nothing moved")
            return
        amount = steps * self._step
        try:
            if self.tool_mode:
                offset = [0.0] * 6
                offset[self.axis] = amount
                await self.arm.mvt(offset, straight=True)
            else:
                if self.q is None:
                    await self._read_joints()
                if self.q is None:
                    return
                target = list(self.q)
                target[self.axis] += amount
                await self.arm.mvj(target)
        except Refused as error:
            self.screen.say(f"jog {self._axis_name} {amount:+g} refused ({error.code}): {error.message}")
            return
        except (NoService, RequestTimeout) as error:
            self.screen.say(f"jog {self._axis_name} {amount:+g} not confirmed: {error}")
            return
        with contextlib.suppress(*_ERRORS):
            await self.arm.wait_stop(timeout_s=120.0)
        await self._read_joints()

    async def _read_joints(self) -> None:
        try:
            self.q = list(await self.arm.get_joints())
        except _ERRORS as error:
            self.q = None
            self.screen.say(f"the joints could not be read: {error}")

    # -- teaching -------------------------------------------------------------------------

    async def _save(self) -> None:
        if self.cell_file is None:
            self.screen.say("no cell file to save into: start the jog with --cell FILE (the coordinator's cell "
                            "TOML, as `armhand serve coord --cell FILE` reads it)")
            return
        self.keyboard.push_back(self._rest)
        self._rest = []
        name = await self.keyboard.read_line(self.screen, "save the current pose as (Enter; Esc cancels): ")
        if not name:
            self.screen.say("not saved")
            return
        if not NAME.match(name):
            self.screen.say(f"not saved: {name!r} is not a pose name (letters, digits, _ and -)")
            return
        try:
            q = list(await self.arm.get_joints())
            position = await self.arm.get_position()
        except _ERRORS as error:
            self.screen.say(f"not saved: the pose could not be read: {error}")
            return
        try:
            tool = (await self.arm.state()).get("tool")
        except TimeoutError:
            tool = None
        pose = ", ".join(f"{v:.1f}" for v in position.pose)
        note = f"taught by jog: pose [{pose}] FL1 {position.flag}" + (f" with TOOL {tool}" if tool else "")
        try:
            outcome = save_pose(self.cell_file, name, q, note)
        except (PoseFileError, OSError) as error:
            self.screen.say(f"not saved: {error}")
            return
        self.q = q
        self.screen.say(f"pose {name!r} {outcome} in {self.cell_file}: q = [{_joints(q)}]")

    def _draw(self) -> None:
        unit = "mm" if self.tool_mode and self.axis < 3 else "deg"
        mode = "tool" if self.tool_mode else "joint"
        q = "?" if self.q is None else _joints(self.q)
        self.screen.status(f"[{mode} {self._axis_name}] step {self._step:g} {unit}, speed {self.settings.speed} % "
                           f"| q [{q}]")


def _joints(q: list[float]) -> str:
    return ", ".join(f"{v:.2f}" for v in q)
