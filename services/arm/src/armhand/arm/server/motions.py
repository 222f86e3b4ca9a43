"""The arm's motion ops: MOV, MVS, MVJ, MVT and the arcs, validated before any byte,
gated by `mode`, and accepted with the model's predicted duration.

Order of a move: resolve the target (names must be known, vectors and 4x4s go through a
temporary variable) and validate it from where the arm will start (here; or, for 'wait',
where the running move ends), its path against the cell's envelope included (with the
hand's postures as the arm server knows them: envelope_guard); then the gate: no mode
while moving -> `busy`; 'wait' -> wait (without holding anything) until the running move
has ended; 'now' -> STOP, wait until the arm has stopped. If the arm is then not where the
first check assumed, or the hand's posture has changed, the move is checked again from
there. Finally the temporary variable and the statement go out back to back (with
`start_at`, the line is held so that the statement arrives at that moment: synchronised
arm+hand steps), and the reply follows the controller's QoK. One move is
gated at a time."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, replace

import numpy as np

from armhand.arm.protocol import ArcMove, Command, Move, MoveLinear, QueryState, Stop
from armhand.arm.server.envelope_guard import EnvelopeCheck, EnvelopeGuard
from armhand.arm.server.model import ArmModel, ArmSettings
from armhand.arm.server.motion_tracker import MotionTracker
from armhand.arm.server.poller import END_POLL_AFTER_S
from armhand.arm.server.requests import ArmRequests
from armhand.arm.server.targets import (
    TEMPORARY_POSITIONS,
    KnownPose,
    VariableMirror,
    resolve_joints,
    resolve_pose,
    resolve_relative,
)
from armhand.arm.server.validation import INLINE_GRID_POINTS, EnvelopeRefused, MotionCheck, MotionPlan
from armhand.kinematics import RV2A, matrix_to_xyzabc
from armhand.runtime import Refused
from armhand.runtime.sync_start import check_start_at
from armhand.schemas import arm as msg
from armhand.schemas.arm import WAIT_MODE_LIMIT_S

__all__ = ["ArmMotions"]

# A STOP decelerates in the ACCEL ramp time (at most 4 s at ACCEL 1); then a poll cycle sees it.
_STOP_MARGIN_S = 2.0
_QOK_CHARS = 4  # "QoK" CR
# How long a queued move refused by the envelope waits for news of the hand (its state
# after a move that ended with the arm's) before the refusal stands; the hand server
# publishes its state every poll cycle (5 to 140 a second).
_HAND_NEWS_S = 0.2


@dataclass(frozen=True)
class PreparedMove:
    setup: tuple[Command, ...]
    statement: Command
    plan: MotionPlan
    label: str
    start_q: np.ndarray
    settings: ArmSettings
    envelope: EnvelopeCheck
    variables: int = 0  # the variable mirror's generation it was checked against
    envelope_checked: bool = True  # False: resolved and checked, all but against the envelope
    ahead: frozenset[bytes] = frozenset()  # its variable lines written while the previous move ran


class ArmMotions:
    """The motion ops, one path for all of them (the skeleton dispatches by op name).

    `envelope`: the packaged cell envelope, with no word from the hand (so its open and
    fully flexed postures are both checked) until envelope_guard.use_envelope."""

    def __init__(self, requests: ArmRequests, model: ArmModel, tracker: MotionTracker, mirror: VariableMirror,
                 robot: RV2A) -> None:
        self.requests = requests
        self.model = model
        self.tracker = tracker
        self.mirror = mirror
        self.robot = robot
        self.envelope = EnvelopeGuard()
        self._gate = asyncio.Lock()

    async def move(self, command: msg.ArmMotion) -> msg.MoveReply:
        op = type(command).op_name()
        mode = command.mode
        # A STOP that reaches the line from now on (while the path is checked, or while this
        # move waits its turn) drops the move; only its own pre-empting STOP (mode 'now') does not.
        admitted = self.requests.stops
        check_start_at(_start_at(command))
        self.requests.require_link(op)
        if self.tracker.moving and mode is None:
            raise self._busy(op)
        queued = mode == "wait" and self.tracker.moving
        start_q = self._expected_start(mode)
        try:
            prepared = await self._prepare(command, op, start_q)
        except EnvelopeRefused:
            if not queued:
                raise
            # Checked with the hand as it is now; when its turn comes the hand may be
            # elsewhere. Resolved all the same (its variable is not written ahead); the
            # envelope is checked again then, before any byte of it.
            prepared = await self._prepare(command, op, start_q, with_envelope=False)
        stops_before = self.tracker.stop_generation
        if queued:
            self.tracker.queued += 1
        try:
            if queued:
                prepared = await self._write_setup_ahead(prepared, op)
            while True:
                recheck = False
                if mode == "wait" and self.tracker.moving:
                    await self.requests.wait_idle(WAIT_MODE_LIMIT_S, f"{op} (mode 'wait')")
                async with self._gate:
                    if mode == "wait" and self.tracker.stop_generation != stops_before:
                        raise Refused("busy", f"a stop arrived while {op} waited for the running move to end; "
                                              "nothing was sent")
                    if self.tracker.moving:
                        if mode is None:
                            raise self._busy(op)
                        if mode == "wait":
                            continue  # another move got the line first: wait for that one too
                        await self._stop_for(op)
                        admitted += 1
                        recheck = True  # stopped short of where it was going
                    return await self._send(command, op, prepared, recheck=recheck, since_stop=admitted,
                                            queued=queued)
        finally:
            if queued:
                self.tracker.queued -= 1

    async def _check_at_turn(self, command: msg.ArmMotion, op: str, queued: bool) -> PreparedMove:
        """The check again, from where the arm is now. A queued move whose path meets the
        envelope with the hand as last reported may belong with a hand move that ended
        with the arm's (a synchronised step): the hand's state saying so comes from the hand
        server a moment later; wait for it (briefly) before refusing."""
        assert self.model.q is not None
        try:
            return await self._prepare(command, op, self.model.q.copy())
        except EnvelopeRefused:
            if not queued:
                raise
        base = self.model.settings.base_array
        before = self.envelope.snapshot(base)
        loop = asyncio.get_running_loop()
        deadline = loop.time() + _HAND_NEWS_S
        while loop.time() < deadline and before.same_hand(self.envelope.snapshot(base)):
            await asyncio.sleep(0.005)
        return await self._prepare(command, op, self.model.q.copy())

    async def _write_setup_ahead(self, prepared: PreparedMove, op: str) -> PreparedMove:
        """The queued move's temporary variable, written while the running move runs. If the
        controller will not take it now, it goes with the statement as usual."""
        if (not prepared.setup or not prepared.envelope_checked or self.tracker.queued > 1
                or not self._fits_before_end(prepared.setup)):
            # Moves queued behind this one share its temporary variable: only the first in
            # line writes ahead (the rest write theirs with their statement). Nor one that met
            # the envelope on arrival: it may well be refused at its turn, and a refused move
            # must have sent nothing.
            return prepared
        try:
            await self.requests.send(list(prepared.setup), f"{op}'s target (ahead of its turn)")
        except Refused:
            return prepared
        return replace(prepared, setup=(), variables=self.mirror.generation,
                       ahead=frozenset(line.encode() for line in prepared.setup))

    def _fits_before_end(self, lines: tuple[Command, ...]) -> bool:
        """Whether writing `lines` (assignments, each answered QoK) now gains time: they
        may push back the DSTATE the poller times for the running move's end (the manual's
        spacing counts from each message's start), which is worth it only by less than
        their own time on the wire, the time they would cost after the end."""
        running = self.tracker.current
        end = None if running is None else running.predicted_end_at
        if end is None:
            return True
        line = self.requests.line
        wire = line.framing.wire_time_s(sum(len(command.encode()) + _QOK_CHARS for command in lines))
        first = asyncio.get_running_loop().time() + line.gap_remaining_s()
        end_poll = end + END_POLL_AFTER_S - line.framing.wire_time_s(len(QueryState().encode()))
        return first + max(line.move_gap_s * len(lines), wire) - end_poll < wire

    mov = mvs = mvj = mvt = mvr = mvr2 = mvr3 = mvc = move

    def _busy(self, op: str) -> Refused:
        running = self.tracker.current
        what = "a move" if running is None else f"{running.op or 'a move'} {running.description}"
        return Refused("busy", f"the arm is running {what}; send {op} with mode 'now' to pre-empt it or 'wait' "
                               "to queue after it; nothing was sent")

    def _expected_start(self, mode: str | None) -> np.ndarray:
        running = self.tracker.current
        if mode == "wait" and running is not None and running.final_q is not None:
            return running.final_q
        if self.model.q is None:
            raise Refused("not_ready", "the arm's joints are not known yet (no joint report from the controller)")
        return self.model.q.copy()

    async def _stop_for(self, op: str) -> None:
        await self.requests.send([Stop()], f"stop (for {op} with mode 'now')")
        self.tracker.stop_requested(f"pre-empted by {op} (mode 'now')", cancels_queued=False)
        stop_time = 0.2 * 100.0 / self.model.settings.accel[1]
        await self.requests.wait_idle(stop_time + _STOP_MARGIN_S, f"{op} (mode 'now')")

    async def _send(self, command: msg.ArmMotion, op: str, prepared: PreparedMove, *, recheck: bool,
                    since_stop: int, queued: bool = False) -> msg.MoveReply:
        if self.model.q is None:
            raise Refused("not_ready", "the arm's joints are not known yet (no joint report from the controller)")
        if (recheck or not prepared.envelope_checked or prepared.settings is not self.model.settings
                or _moved(prepared.start_q, self.model.q)
                or prepared.variables != self.mirror.generation
                or not prepared.envelope.same_hand(self.envelope.snapshot(self.model.settings.base_array))):
            # The arm is elsewhere now, or TOOL/BASE, speeds, variables or the hand's posture
            # may have changed while the move waited: check again from here (still before any byte).
            prepared = replace(await self._check_at_turn(command, op, queued), ahead=prepared.ahead)
        start_at = _start_at(command)
        check_start_at(start_at)  # again: waiting for the gate may have made it late
        # A variable this move wrote ahead that still holds the value needs no second line.
        setup = [line for line in prepared.setup
                 if not (line.encode() in prepared.ahead and self.mirror.holds(line))]
        answers = await self.requests.send([*setup, prepared.statement], op, start_at=start_at,
                                           since_stop=since_stop)
        accepted = answers[-1]
        self.tracker.accepted(op, prepared.label, accepted.serial, accepted.evaluated_at,
                              round(prepared.plan.predicted_s, 4), prepared.plan.final_q)
        return msg.MoveReply(predicted_s=round(prepared.plan.predicted_s, 4))

    # -- targets and checks ---------------------------------------------------------------------

    async def _prepare(self, command: msg.ArmMotion, op: str, start_q: np.ndarray, *,
                       with_envelope: bool = True) -> PreparedMove:
        prepared = await self._check(command, op, start_q, with_envelope)
        return replace(prepared, variables=self.mirror.generation, envelope_checked=with_envelope)

    async def _check(self, command: msg.ArmMotion, op: str, start_q: np.ndarray,
                     with_envelope: bool) -> PreparedMove:
        """Resolve on the event loop (it reads the mirror). Joint moves and MOV (a limit
        check, one IK: tens of microseconds) are checked right here; MVS and arcs follow
        their path through IK: here for a short path, in a worker thread for a long one."""
        settings = self.model.settings
        envelope = self.envelope.snapshot(settings.base_array)
        check = MotionCheck(self.robot, settings, start_q, envelope if with_envelope else None)
        kind = type(command)
        if kind is msg.Mvj:
            target = resolve_joints(command.target, self.mirror, start_q)
            plan = check.joint_move(target.q, target.label, op)
            return PreparedMove(target.setup, Move(target.expression), plan, target.label, start_q, settings,
                                envelope)
        T, flag = check.start  # P_CURR where the move starts
        start = KnownPose(matrix_to_xyzabc(T), flag)
        if kind in (msg.Mov, msg.Mvs):
            pose = resolve_pose(command.target, command.flag, TEMPORARY_POSITIONS[0], self.mirror, start, settings)
            if kind is msg.Mov:
                plan = check.pose_move(pose, op)
                return PreparedMove(pose.setup, Move(pose.expression), plan, pose.label, start_q, settings, envelope)
            plan = await _follow(check, check.plan_linear(pose, op), op)
            return PreparedMove(pose.setup, MoveLinear(pose.expression), plan, pose.label, start_q, settings,
                                envelope)
        if kind is msg.Mvt:
            pose = resolve_relative(command.target, self.mirror, start, settings)
            if command.straight:
                plan = await _follow(check, check.plan_linear(pose, op), op)
                return PreparedMove(pose.setup, MoveLinear(pose.expression), plan, pose.label, start_q, settings,
                                    envelope)
            plan = check.pose_move(pose, op)
            return PreparedMove(pose.setup, Move(pose.expression), plan, pose.label, start_q, settings, envelope)
        if kind in (msg.Mvr, msg.Mvr2, msg.Mvr3, msg.Mvc):
            poses = [resolve_pose(target, None, temporary, self.mirror, start, settings, what=f"targets[{i}]")
                     for i, (target, temporary) in enumerate(zip(command.targets, TEMPORARY_POSITIONS, strict=True))]
            plan = await _follow(check, check.plan_arc(op, poses), op)
            setup = tuple(line for pose in poses for line in pose.setup)
            statement = ArcMove(op.upper(), *(pose.expression for pose in poses))
            return PreparedMove(setup, statement, plan, f"{op.upper()} " + ", ".join(p.label for p in poses),
                                start_q, settings, envelope)
        raise Refused("bad_request", f"{op} is not a motion op")


async def _follow(check: MotionCheck, motion, op: str) -> MotionPlan:
    if check.grid_points(motion) <= INLINE_GRID_POINTS:
        return check.follow(motion, op)  # under 2 ms: less than the hop to a thread costs the reply
    return await asyncio.to_thread(check.follow, motion, op)


def _start_at(command: msg.ArmMotion) -> float | None:
    """A synchronised start (UNIX time the move must begin), if the command asks for one."""
    return getattr(command, "start_at", None)


def _moved(before: np.ndarray, now: np.ndarray) -> bool:
    # Cheaper than np.allclose on the path of every move; the same 1e-6 deg tolerance.
    return float(np.max(np.abs(before - now))) > 1e-6
