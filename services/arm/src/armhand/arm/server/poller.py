"""Polling the CR1 for the state, as fast as the line allows, commands first.

A cycle is DSTATE (running, servo, operation right, pending alarm), plus JPOSF (joints,
OVRD) while a move runs (or has just ended) and otherwise once a second; one ArmState goes
out after each cycle. Near a move's predicted end (the motion model's duration from its
QoK) the poller asks DSTATE alone, timed so that one reaches the controller just after
that end, then one every 100 ms (the manual's spacing) until the end is seen; a JPOSF
(~125 ms on the wire) would push that DSTATE back. When the end is seen and a move waits
(mode 'wait') to go next, the poller leaves it the line before reading the final joints.
The joints cannot change while DSTATE shows no move (the servo holds
them, or the brakes do), so an idle arm costs the line 24 characters a state (about 33
states/s at 9600 8E2, and a command waits at most one 30 ms DSTATE for the line); a moving
one 24 + ~92 (about 145 ms, stretched to about 215 ms by the manual's 100 ms between
messages while a move runs). The pose is never polled: it follows from the joints through
FK. An alarm costs one ERROR (and the first time its number is seen, one ERRORMES).

The handshake on connect asks DSTATE, JPOSF and PPOSF: a port with nothing (or something
else) behind it never counts as connected, and a PPOSF that disagrees with FK of JPOSF
under the assumed TOOL/BASE is reported (the controller's TOOL/BASE cannot be read)."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable

import numpy as np

from armhand.arm.protocol import (
    AlarmReport,
    ControllerState,
    JointsReport,
    QueryAlarm,
    QueryJoints,
    QueryPosition,
    QueryState,
)
from armhand.arm.server.line import Answer, ControllerLine, GarbledAnswer
from armhand.arm.server.model import ArmModel
from armhand.arm.server.motion_tracker import MotionTracker
from armhand.kinematics import xyzabc_to_matrix
from armhand.runtime.device_link import NotConnected
from armhand.runtime.logs import EventLog
from armhand.runtime.serial_link import SerialLink, SerialTimeout
from armhand.runtime.sync_start import ARM_QUIET_AFTER_END_S
from armhand.schemas import arm as msg

__all__ = ["ArmPoller", "alarm_of"]

Emit = Callable[..., None]
# How far PPOSF may lie from FK of JPOSF (2-decimal joints) before TOOL/BASE are suspect.
_POSE_MISMATCH_MM = 1.0
_POSE_MISMATCH_DEG = 0.5
_ALARM_LEVELS = {"L": 1, "H": 2}  # ERROR reports a level letter; the schema carries a number
# Joints are read this often when the arm stands still (the teaching pendant could jog it
# in TEACH mode without DSTATE showing a move).
IDLE_JOINTS_PERIOD_S = 1.0
# The DSTATE meant to see a move's end reaches the controller this long after the predicted
# end: the move started when its EXECMOV's CR arrived, which the server can only estimate
# from its own clock (a DSTATE that comes too early costs a whole 100 ms spacing).
END_POLL_AFTER_S = 0.01
# JPOSF is skipped from shortly before the predicted end until this long after it; if the
# move still runs then (the model was wrong, or the pendant slowed it), cycles go back to
# DSTATE + JPOSF so the joints in the state stay fresh.
END_WINDOW_AFTER_S = 0.3
# How long, at most, the poller leaves the line to a queued move once the running move is
# seen ended (the move asks for the line within a few ms; the bound covers one stuck elsewhere).
QUEUED_MOVE_GRACE_S = 0.05
# After a move ended at its target, no JPOSF for this long (the one that confirms its joints
# waits): a command reacting to the end (a sequence's next step) then finds the line free,
# not a ~125 ms JPOSF under way; commanders count on it (sync_start).
FINAL_JOINTS_AFTER_S = ARM_QUIET_AFTER_END_S
# A JPOSF answer is about 90 characters: the exchange is timed from the last one read.
_JPOSF_ANSWER_CHARS = 90


def alarm_of(report: AlarmReport, text: str) -> msg.Alarm:
    """A pending alarm as the contract carries it: ERROR's number and level, ERRORMES's text."""
    level = report.level or ""
    return msg.Alarm(no=report.no or 0, message=text,
                     level=int(level) if level.isdigit() else _ALARM_LEVELS.get(level, 0))


class ArmPoller:
    def __init__(self, line: ControllerLine, model: ArmModel, tracker: MotionTracker, *, emit: Emit,
                 publish: Callable[[], None], log: EventLog, state_hz: float | None = None) -> None:
        self.line = line
        self.model = model
        self.tracker = tracker
        self._emit = emit
        self._publish = publish
        self._log = log
        self.period = 1.0 / state_hz if state_hz else 0.0
        self.idle_joints_period_s = IDLE_JOINTS_PERIOD_S
        self._joints_read_at = -math.inf
        self._final_joints_due = math.inf  # after a move ended at its target: read its joints then
        self._quiet_until = -math.inf  # ... and none before
        self.frames_warning: str | None = None
        self._alarm_needs_details = False
        framing = line.framing
        self._dstate_wire_s = framing.wire_time_s(len(QueryState().encode()))
        self._joints_exchange_s = framing.wire_time_s(len(QueryJoints().encode()) + _JPOSF_ANSWER_CHARS)
        self._running = asyncio.Event()
        self._running.set()

    # -- answers into the model ---------------------------------------------------------------

    def apply_state(self, answer: Answer) -> None:
        state = answer.result
        if not answer.ok or not isinstance(state, ControllerState):
            return
        self.model.control = state.operation_enabled
        self.model.servo = state.servo_on
        pending = self.model.alarm
        if state.error_no:
            if pending is None or pending.no != state.error_no:
                self.model.alarm = msg.Alarm(no=state.error_no)
                self._alarm_needs_details = True
        elif pending is not None:
            self.model.alarm = None
            self._emit("alarm_reset", f"alarm {pending.no} cleared")
        final_q = self.tracker.on_dstate(answer.serial, answer.evaluated_at, state.moving, state.error_no)
        if final_q is not None:  # ended at its target: its planned joints until JPOSF says
            self.model.q = np.array(final_q, dtype=np.float64)
            self._final_joints_due = self._quiet_until = answer.received_at + FINAL_JOINTS_AFTER_S

    def apply_joints(self, answer: Answer) -> None:
        report = answer.result
        if not answer.ok or not isinstance(report, JointsReport):
            return
        self.model.q = np.array(report.q, dtype=np.float64)
        self._joints_read_at = answer.received_at
        self._final_joints_due = math.inf
        if report.override is not None and 1 <= report.override <= 100:
            self.model.update_settings(ovrd=round(report.override))  # the controller knows best
        self._joints_exchange_s = answer.received_at - answer.sent_at
        self.tracker.on_joints(answer.serial)

    async def refresh_alarm(self) -> None:
        self._alarm_needs_details = False
        answer = await self.line.ask(QueryAlarm(), poll=True)
        report = answer.result
        if not answer.ok or report is None or not report.pending:
            return
        text = await self.line.error_text(report.no)
        self.model.alarm = alarm_of(report, text)
        self._emit("alarm", f"alarm {report.no}: {text or '(no text)'}", level="error",
                   data={"no": report.no, "message": text, "level": report.level or ""})

    # -- the handshake --------------------------------------------------------------------------

    async def handshake(self, link: SerialLink) -> None:
        """Raises (and DeviceLink retries) unless the device answers like a CR1."""
        answers = [await self.line.talk(link, query) for query in (QueryState(), QueryJoints(), QueryPosition())]
        for answer in answers:
            if not answer.ok or answer.result is None:
                raise ValueError(
                    f"the device answered {answer.text} with {answer.reply.raw!r}; is it a CR1 in MODE AUTO (Ext.)?"
                )
        state, joints, position = answers
        self.apply_state(state)
        self.apply_joints(joints)
        # JPOSF and PPOSF are ~115 ms apart: comparable only while the arm stands still.
        still = not state.result.moving
        self.frames_warning = self._compare_pose(np.array(position.result.pose)) if still else None
        if self.frames_warning:
            self._log.warning("frames_unknown", detail=self.frames_warning)

    def _compare_pose(self, reported: np.ndarray) -> str | None:
        computed = self.model.pose_and_flag()
        if computed is None:
            return None
        A, B = xyzabc_to_matrix(computed[0]), xyzabc_to_matrix(reported)
        distance = float(np.linalg.norm(A[:3, 3] - B[:3, 3]))
        cosine = (np.trace(A[:3, :3].T @ B[:3, :3]) - 1.0) / 2.0
        angle = math.degrees(math.acos(min(1.0, max(-1.0, cosine))))
        if distance <= _POSE_MISMATCH_MM and angle <= _POSE_MISMATCH_DEG:
            return None
        return (f"the controller's pose (PPOSF) is {distance:.1f} mm / {angle:.1f} deg from FK of its joints under the "
                f"assumed TOOL {list(self.model.settings.tool)} and BASE {list(self.model.settings.base)}: its TOOL or "
                "BASE was set outside this server; set both through the server (tool, base) so poses are right")

    # -- the loop -------------------------------------------------------------------------------

    def pause(self) -> None:
        """Stop polling after the current exchange (benchmarks measure the bare line)."""
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    def _end_poll_at(self) -> float | None:
        """When the DSTATE that should see the running move's end is to be written (loop
        clock), while the move is near its predicted end; None otherwise."""
        move = self.tracker.current
        if move is None or move.ended_at is not None or move.predicted_end_at is None:
            return None
        end = move.predicted_end_at
        if asyncio.get_running_loop().time() > end + END_WINDOW_AFTER_S:
            return None
        return end + END_POLL_AFTER_S - self._dstate_wire_s

    def _joints_needed(self, now: float) -> bool:
        # While a move runs, and once more after its end (the tracker may wait for that
        # JPOSF; the state wants the measured joints), the joints change; otherwise a slow
        # refresh. Not when the JPOSF would hold up the DSTATE timed for the end.
        end_poll_at = self._end_poll_at()
        if end_poll_at is not None:
            gap = self.line.move_gap_s
            return now + self.line.gap_remaining_s() + max(gap, self._joints_exchange_s) <= end_poll_at
        if self.tracker.moving:
            return True
        if self.tracker.queued:
            return False  # the queued move goes first; it is read during that move
        if now < self._quiet_until:
            return False
        return now >= self._final_joints_due or now - self._joints_read_at >= self.idle_joints_period_s

    async def _wait_for_end_poll(self) -> None:
        """Just before the predicted end, hold the next DSTATE back until its moment rather
        than ask one now that would keep the line (spacing) past that moment."""
        end_poll_at = self._end_poll_at()
        if end_poll_at is None:
            return
        now = asyncio.get_running_loop().time()
        # A DSTATE asked now goes once the spacing allows, and the next one a spacing later.
        next_possible = now + self.line.gap_remaining_s() + max(self.line.move_gap_s, self._dstate_wire_s * 2)
        if now < end_poll_at < next_possible:
            # The state says the move runs before the pause: a move shorter than a poll
            # cycle would otherwise never be seen moving in the state stream.
            self._publish()
            await asyncio.sleep(end_poll_at - now)

    async def _leave_line_to_queued_move(self) -> None:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + QUEUED_MOVE_GRACE_S
        while self.tracker.queued and not self.tracker.moving and loop.time() < deadline:
            await asyncio.sleep(0.002)

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            if not self.line.connected:
                self._publish()
                await asyncio.sleep(0.2)
                continue
            await self._running.wait()
            started = loop.time()
            try:
                await self._leave_line_to_queued_move()
                await self._wait_for_end_poll()
                await self.line.wait_gap()
                planned_for = self.tracker.current
                state = await self.line.poll(QueryState(), lambda move=planned_for: self.tracker.current is move)
                if state is None:
                    continue  # a move started meanwhile: plan the cycle again
                self.apply_state(state)
                if self._joints_needed(loop.time()):
                    await self.line.wait_gap()
                    joints = await self.line.poll(QueryJoints(), lambda: self._joints_needed(loop.time()))
                    if joints is not None:
                        self.apply_joints(joints)
                if self._alarm_needs_details:
                    await self.refresh_alarm()
            except (NotConnected, SerialTimeout, GarbledAnswer) as error:
                self._log.debug("poll_failed", error=str(error))
                await asyncio.sleep(0.05)
                continue
            except Exception:  # a bug here must not end the state for good: log it, keep polling
                self._log.error("poll_crashed", exc_info=True)
                await asyncio.sleep(0.5)
                continue
            self._publish()
            await asyncio.sleep(max(0.0, self.period - (loop.time() - started)))
