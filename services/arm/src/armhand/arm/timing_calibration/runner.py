"""Making the planned moves on the controller and recording what its state said.

Per move: the settings it needs (only those that differ from what was last sent), the
target variable (`JCAL`, or `PCAL` for a tool-frame translation sent as `P_CURR*PCAL`), the
move, then polling by purpose: JPOSF as fast as the line allows until the joints stand
still, then DSTATE until the RUN bit clears (`fit`); JPOSF while there is time, one DSTATE
timed at a chosen moment after the predicted end of the profile, then DSTATE until clear
(`settle`); DSTATE only
(`check`, so the measured end does not depend on the model). JPOSF at rest gives the joints
before and after. A move that outlasts its prediction by far is stopped.
"""

from __future__ import annotations

from collections.abc import Callable

from armhand.arm.protocol import (
    Acceleration,
    Command,
    ControllerState,
    JointOverride,
    JointsReport,
    Move,
    MoveLinear,
    Override,
    QueryErrorMessage,
    QueryJoints,
    QueryState,
    SetJoints,
    SetPosition,
    Speed,
    Stop,
)
from armhand.arm.timing_calibration.line import MOVE_GAP_S, CalibrationLine, TimedAnswer
from armhand.arm.timing_calibration.plan import PlannedMove
from armhand.kinematics import RV2A, MotionParams
from armhand.kinematics.motion import MotionTiming
from armhand.kinematics.motion.timing_fit import MoveRecord, predicted_running_s, profile_of

__all__ = ["Calibrator", "MoveRefused"]

JOINT_VARIABLE = "JCAL"
POSE_VARIABLE = "PCAL"
# Two JPOSF answers this close (deg) and this long after the start: the joints stand still.
_STILL_DEG = 0.005
_STILL_AFTER_S = 0.3
# A move still running this long after its predicted end (x prediction + s) is stopped.
_OVERRUN_FACTOR, _OVERRUN_S = 3.0, 3.0
# A JPOSF answer whose moment of evaluation is less sure than this is not a sample.
_SAMPLE_SLACK_S = 0.002
# One JPOSF exchange at 9600 8E2 (10 characters out, about 95 back), with some room.
_JPOSF_EXCHANGE_S = 0.15

Progress = Callable[[str], None]


class MoveRefused(RuntimeError):
    """The controller refused a command, or a move did not end: what and why."""


class Calibrator:
    def __init__(self, line: CalibrationLine, robot: RV2A, progress: Progress = lambda text: None) -> None:
        self.line = line
        self.robot = robot
        self.progress = progress
        self._sent: dict[str, object] = {}  # the settings last sent (unknown until then)

    # -- the controller ---------------------------------------------------------------------

    async def _ok(self, command: Command, **when: float) -> TimedAnswer:
        answer = await self.line.ask(command, **when)
        if not answer.ok:
            no = answer.exchange.reply.error_no or 0
            text = ""
            if no:
                explained = await self.line.ask(QueryErrorMessage(no))
                text = f" ({explained.exchange.reply.text})" if explained.ok else ""
            raise MoveRefused(f"the controller refused {command.encode().decode().strip()}: "
                              f"error {no}{text} ({answer.text})")
        return answer

    async def state(self, **when: float) -> tuple[ControllerState, float]:
        """DSTATE, and a moment that bounds its evaluation safely for what it says: the
        earliest it can have been while the arm runs, the latest once it has stopped."""
        answer = await self._ok(QueryState(), **when)
        state = answer.result
        assert isinstance(state, ControllerState)
        return state, answer.evaluated_at + (0.0 if state.moving else answer.slack)

    async def joints(self) -> tuple[tuple[float, ...], float | None, float | None]:
        """Joints, when the controller evaluated the query (None: not sure enough to use it
        as a sample), and the OVRD it reports."""
        answer = await self._ok(QueryJoints())
        report = answer.result
        assert isinstance(report, JointsReport)
        at = answer.evaluated_at if answer.slack <= _SAMPLE_SLACK_S else None
        return tuple(float(v) for v in report.q), at, report.override

    async def stop(self) -> None:
        self.line.moving = False  # a STOP does not wait for the gap
        await self.line.ask(Stop())

    async def apply(self, params: MotionParams) -> None:
        wanted: list[tuple[str, object, Command]] = [
            ("spd", params.spd, Speed(params.spd)),
            ("ovrd", params.ovrd, Override(params.ovrd)),
            ("jovrd", params.jovrd, JointOverride(params.jovrd)),
            ("accel", (params.acc, params.dec), Acceleration(params.acc, params.dec)),
        ]
        for key, value, command in wanted:
            if self._sent.get(key) != value:
                await self._ok(command)
                self._sent[key] = value

    # -- one move -------------------------------------------------------------------------------

    async def run(self, move: PlannedMove, timing: MotionTiming, settle_probe_s: float | None = None) -> MoveRecord:
        """Make ``move`` and return what was seen. ``settle_probe_s``: for a settle move, how
        long after the predicted end of its profile (under ``timing``) to ask DSTATE."""
        await self.apply(move.params)
        q_from, _, _ = await self.joints()
        if move.op == "mvj":
            assert move.joints is not None
            await self._ok(SetJoints(JOINT_VARIABLE, move.joints))
            command: Command = Move(JOINT_VARIABLE)
        else:
            assert move.offset is not None
            await self._ok(SetPosition(POSE_VARIABLE, (*move.offset, 0.0, 0.0, 0.0)))
            target = f"P_CURR*{POSE_VARIABLE}"
            command = Move(target) if move.op == "mov" else MoveLinear(target)
        provisional = self._record(move, q_from, move.joints or q_from, 0.0)
        expected = predicted_running_s(provisional, timing, self.robot) if move.op == "mvj" else None
        accepted = await self._ok(command)
        started, start_slack = accepted.evaluated_at, accepted.slack
        self.line.moving = True
        try:
            samples, running = await self._watch(move, started, provisional, timing, expected, settle_probe_s)
        except BaseException:
            await self.stop()
            raise
        self.line.moving = False
        q_to, at_rest, _ = await self.joints()
        if at_rest is not None:
            samples.append((at_rest, q_to))
        record = self._record(move, q_from, q_to, started, samples, running, start_slack)
        seen = running[-1][0] - started
        self.progress(f"{move.label}: {seen:.2f} s")
        return record

    def _record(self, move: PlannedMove, q_from, q_to, started: float, samples=(), running=(),
                start_slack: float = 0.0) -> MoveRecord:
        return MoveRecord(move.label, move.kind, move.params, tuple(q_from), tuple(q_to), started,
                          tuple(samples), tuple(running), start_slack)

    async def _watch(self, move: PlannedMove, started: float, provisional: MoveRecord, timing: MotionTiming,
                     expected: float | None, settle_probe_s: float | None):
        samples: list[tuple[float, tuple[float, ...]]] = []
        running: list[tuple[float, bool]] = []
        deadline = started + _OVERRUN_FACTOR * (expected or 5.0) + _OVERRUN_S
        if move.purpose == "fit":
            previous: tuple[float, ...] | None = None
            while True:
                q, at, _ = await self.joints()
                if at is not None:
                    samples.append((at, q))
                now = self.line.now()
                if previous is not None and now - started > _STILL_AFTER_S and \
                        max(abs(a - b) for a, b in zip(q, previous, strict=True)) <= _STILL_DEG:
                    break
                previous = q
                self._check_deadline(move, now, deadline)
        elif move.purpose == "settle" and settle_probe_s is not None:
            profile, _ = profile_of(provisional, timing, self.robot)
            probe_at = started + profile.duration + settle_probe_s
            # Samples along the way (the final fit times this move's own profile from them),
            # as long as one more JPOSF and the gap still leave the probe its moment.
            while self.line.now() + _JPOSF_EXCHANGE_S + MOVE_GAP_S < probe_at:
                q, at_q, _ = await self.joints()
                if at_q is not None:
                    samples.append((at_q, q))
            state, at = await self.state(evaluate_at=probe_at)
            running.append((at, state.moving))
            if not state.moving:
                return samples, running
        while True:
            state, at = await self.state()
            running.append((at, state.moving))
            if state.error_no:
                raise MoveRefused(f"alarm {state.error_no} during {move.label}")
            if not state.moving:
                return samples, running
            self._check_deadline(move, at, deadline)

    def _check_deadline(self, move: PlannedMove, at: float, deadline: float) -> None:
        if at > deadline:
            raise MoveRefused(f"{move.label} was still running {at - deadline:.1f} s after it should have ended: "
                              "stopped it; is the arm blocked, or OVRD changed on the pendant?")
