"""The simulated CR1-571: one received line in, one answer out, against a clock it is given.

No I/O and no clock of its own (`handle(line, now)`), so tests can drive it with exact
times and the pty wrapper with the event loop's. Rules (see `alarms` for the numbers):

- queries (DSTATE, STATE, PPOSF, JPOSF, ERROR, ERRORMES), STOP and RSTALRM are always
  served; CNTLON / CNTLOFF too (so an alarm can be reset whoever held the right);
- with an alarm pending every other command is refused with 5600, and every answer
  is lower-case (`Qok`, `Qer`); the command that raised the alarm answers `QeR<no.>`;
- SRVON / SRVOFF and EXEC need CNTLON (6020); motion needs the servo on (5630);
- while the arm moves, motion, SPD/OVRD/JOVRD/ACCEL, BASE/TOOL and CNTLOFF are refused
  with 5640; variable assignments and queries are served (`P0=P_CURR` takes the pose of
  that instant); STOP decelerates the move; SRVOFF stops it at once (brakes);
- unknown commands and statements: 6010.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from armhand.arm.simulator import alarms
from armhand.arm.simulator.alarms import Alarm, Refusal
from armhand.arm.simulator.answers import (
    RUN_MOVING,
    RUN_OPERATION_ENABLED,
    RUN_READY,
    RUN_SERVO_ON,
    STOP_IDLE,
    format_dstate,
    format_jposf,
    format_pposf,
    format_state,
)
from armhand.arm.simulator.melfa_syntax import (
    ArcStatement,
    Assignment,
    FrameStatement,
    MelfaSyntaxError,
    MoveStatement,
    Request,
    SpeedStatement,
    Statement,
    parse_request,
    parse_statement,
)
from armhand.arm.simulator.motion_execution import RunningMotion
from armhand.arm.simulator.motion_planning import (
    FrameSettings,
    plan_arc_move,
    plan_joint_move,
    plan_linear_move,
    plan_pose_move,
)
from armhand.arm.simulator.variables import PoseValue, SystemValues, Variables
from armhand.kinematics import RV2A, MotionParams, default_rv2a, matrix_to_xyzabc
from armhand.kinematics.motion import timing_of

__all__ = ["INITIAL_Q", "CR1Controller", "ControllerSnapshot", "MotionRecord"]

INITIAL_Q = (0.0, 0.0, 90.0, 0.0, 0.0, 0.0)  # the usual "home": the forearm horizontal
_SPEED_WINDOW_S = 0.01  # tool speed for PPOSF/JPOSF from the last 10 ms of the path
_HISTORY = 1000
# SPD's upper bound on the controller is its M_NSPD "optimum" setting; the arm's own
# 3500 mm/s cap is applied by the motion model.
_SPD_MAX = 10000.0
_QUERIES = ("DSTATE", "STATE", "PPOSF", "JPOSF", "ERROR", "ERRORMES")


@dataclass(frozen=True)
class MotionRecord:
    """A move the simulator started: what, when (its clock), how long as planned."""

    kind: str
    started_at: float
    planned_duration: float
    ended_at: float | None = None
    stopped: bool = False


@dataclass(frozen=True)
class ControllerSnapshot:
    """Everything observable, for tests and logs."""

    control: bool
    servo: bool
    moving: bool
    q: tuple[float, ...]
    pose: tuple[float, ...]
    flag1: int
    alarm: int | None
    params: MotionParams
    tool: tuple[float, ...]
    base: tuple[float, ...]


class CR1Controller:
    def __init__(self, robot: RV2A | None = None, initial_q=INITIAL_Q,
                 params: MotionParams | None = None) -> None:
        self.robot = robot if robot is not None else default_rv2a()
        self.control = False
        self.servo = False
        self.alarm: int | None = None
        self.params = params if params is not None else MotionParams()
        description = self.robot.description
        self.frames = FrameSettings(_as_vector(description.tool), _as_vector(description.base))
        self._q = np.array(initial_q, dtype=np.float64)
        self._motion: RunningMotion | None = None
        self._now = 0.0
        self.variables = Variables(SystemValues(
            current_pose=lambda: self.pose_value(self._now),
            current_joints=lambda: tuple(float(v) for v in self.joints(self._now)),
            tool=lambda: PoseValue(self.frames.tool, 0, 0),
            base=lambda: PoseValue(self.frames.base, 0, 0),
        ))
        self.motions: deque[MotionRecord] = deque(maxlen=_HISTORY)
        self.history: deque[tuple[str, str]] = deque(maxlen=_HISTORY)  # (line, answer)

    # -- what can be observed -----------------------------------------------------------

    def update(self, now: float) -> None:
        """Advance to `now`: a move whose time is up comes to rest."""
        self._now = max(self._now, now)
        if self._motion is not None and self._motion.finished(self._now):
            self._settle(self._motion.q_at(self._motion.end_time()), self._motion.end_time())

    def _settle(self, q: np.ndarray, at: float) -> None:
        motion, self._motion = self._motion, None
        self._q = np.array(q, dtype=np.float64)
        if motion is not None and self.motions:
            self.motions[-1] = replace(self.motions[-1], ended_at=at, stopped=motion.stopped_early)

    def moving(self, now: float) -> bool:
        self.update(now)
        return self._motion is not None

    def joints(self, now: float) -> np.ndarray:
        self.update(now)
        return self._motion.q_at(now) if self._motion is not None else self._q.copy()

    def _fk(self, q: np.ndarray) -> tuple[np.ndarray, int]:
        T, flag = self.robot.fk(q, tool=np.array(self.frames.tool), base=np.array(self.frames.base))
        return matrix_to_xyzabc(T), int(flag)

    def pose_value(self, now: float) -> PoseValue:
        xyzabc, flag = self._fk(self.joints(now))
        return PoseValue(tuple(float(v) for v in xyzabc), flag, 0)

    def tool_speed(self, now: float) -> float:
        if not self.moving(now):
            return 0.0
        earlier = self._motion.q_at(now - _SPEED_WINDOW_S)
        p_now, _ = self._fk(self._motion.q_at(now))
        p_before, _ = self._fk(earlier)
        return float(np.linalg.norm(p_now[:3] - p_before[:3]) / _SPEED_WINDOW_S)

    def snapshot(self, now: float) -> ControllerSnapshot:
        pose = self.pose_value(now)
        return ControllerSnapshot(self.control, self.servo, self.moving(now),
                                  tuple(float(v) for v in self.joints(now)), pose.xyzabc,
                                  int(pose.flag1), self.alarm, self.params,
                                  self.frames.tool, self.frames.base)

    def run_status(self, now: float) -> int:
        status = RUN_READY
        status |= RUN_OPERATION_ENABLED if self.control else 0
        status |= RUN_SERVO_ON if self.servo else 0
        status |= RUN_MOVING if self.moving(now) else 0
        return status

    def stop_status(self, now: float) -> int:
        return 0 if self.moving(now) else STOP_IDLE

    # -- one line in, one answer out ----------------------------------------------------

    def handle(self, line: str, now: float) -> str:
        """The answer (without CR) to one received line (without CR)."""
        self.update(now)
        try:
            answer = self._dispatch(parse_request(line), now)
        except MelfaSyntaxError:
            answer = self._refused(alarms.ILLEGAL_COMMAND)
        except Refusal as refusal:
            answer = self._refused(refusal.no)
        except Alarm as alarm:
            self._raise_alarm(alarm.no, now)
            answer = f"QeR{alarm.no:04d}"
        self.history.append((line, answer))
        return answer

    def _ok(self, text: str = "") -> str:
        return ("Qok" if self.alarm is not None else "QoK") + text

    def _refused(self, no: int) -> str:
        return ("Qer" if self.alarm is not None else "QeR") + f"{no:04d}"

    def raise_alarm(self, no: int, now: float) -> None:
        """An alarm from outside the command stream (collision, servo fault): a running
        move stops where it is; the alarm stays pending until RSTALRM."""
        self.update(now)
        self._raise_alarm(no, now)

    def _raise_alarm(self, no: int, now: float) -> None:
        self.alarm = no
        if self._motion is not None:
            self._settle(self._motion.q_at(now), now)

    def _dispatch(self, request: Request, now: float) -> str:
        word = request.word
        if word in _QUERIES:
            return self._query(word, request.argument, now)
        if word == "STOP":
            if self._motion is not None:
                self._motion.request_stop(now)
            return self._ok()
        if word == "RSTALRM":
            self.alarm = None
            return self._ok()
        if word in ("CNTLON", "CNTLOFF"):
            if word == "CNTLOFF" and self.moving(now):
                raise Refusal(alarms.BUSY_RUNNING)
            self.control = word == "CNTLON"
            return self._ok()
        if self.alarm is not None:
            raise Refusal(alarms.CANNOT_EXECUTE_DURING_ALARM)
        if not self.control:
            raise Refusal(alarms.OPERATION_DISABLED)
        if word in ("SRVON", "SRVOFF"):
            if word == "SRVOFF" and self._motion is not None:
                self._settle(self._motion.q_at(now), now)  # brakes: stop where it is
            self.servo = word == "SRVON"
            return self._ok()
        if word == "EXEC":
            self._execute(parse_statement(request.argument), now)
            return self._ok()
        raise Refusal(alarms.ILLEGAL_COMMAND)

    def _query(self, word: str, argument: str, now: float) -> str:
        error_no = self.alarm or 0
        if word == "DSTATE":
            return self._ok(format_dstate(self.run_status(now), self.stop_status(now), error_no))
        if word == "STATE":
            return self._ok(format_state(self.run_status(now), self.stop_status(now), error_no,
                                         self.params.ovrd))
        if word == "PPOSF":
            pose = self.pose_value(now)
            return self._ok(format_pposf(pose.xyzabc, int(pose.flag1), self.params.ovrd, self.tool_speed(now)))
        if word == "JPOSF":
            return self._ok(format_jposf(self.joints(now), self.params.ovrd, self.tool_speed(now)))
        if word == "ERROR":
            return self._ok("" if self.alarm is None else f"{self.alarm};{alarms.ALARM_LEVEL}")
        if not argument.strip().isdigit():  # ERRORMES<no.>
            raise Refusal(alarms.ILLEGAL_COMMAND)
        return self._ok(alarms.message_for(int(argument)))

    # -- EXEC ---------------------------------------------------------------------------

    def _execute(self, statement: Statement, now: float) -> None:
        if isinstance(statement, Assignment):
            self.variables.assign(statement.target.text, statement.value)
            return
        if self.moving(now):
            raise Refusal(alarms.BUSY_RUNNING)
        if isinstance(statement, SpeedStatement):
            self._set_speed(statement)
        elif isinstance(statement, FrameStatement):
            value = self.variables.position(statement.frame)
            if statement.kind == "TOOL":
                self.frames = replace(self.frames, tool=tuple(value.xyzabc))
            else:
                self.frames = replace(self.frames, base=tuple(value.xyzabc))
        elif isinstance(statement, (MoveStatement, ArcStatement)):
            if not self.servo:
                raise Refusal(alarms.SERVO_OFF)
            self._start_motion(statement, now)
        else:  # pragma: no cover - the parser yields only the types above
            raise Refusal(alarms.ILLEGAL_COMMAND)

    def _set_speed(self, statement: SpeedStatement) -> None:
        values = statement.values
        if statement.kind == "SPD":
            if not 0.0 < values[0] <= _SPD_MAX:
                raise Refusal(alarms.ARGUMENT_OUT_OF_RANGE, f"SPD {values[0]:g}")
            self.params = replace(self.params, spd=values[0])
            return
        low, high = (1.0, 400.0) if statement.kind == "ACCEL" else (1.0, 100.0)
        if not all(low <= v <= high for v in values):
            raise Refusal(alarms.ARGUMENT_OUT_OF_RANGE, f"{statement.kind} {values}")
        if statement.kind == "OVRD":
            self.params = replace(self.params, ovrd=values[0])
        elif statement.kind == "JOVRD":
            self.params = replace(self.params, jovrd=values[0])
        else:
            self.params = replace(self.params, acc=values[0], dec=values[-1])

    def _start_motion(self, statement: MoveStatement | ArcStatement, now: float) -> None:
        q_now = self.joints(now)
        if isinstance(statement, ArcStatement):
            points = [self.variables.position(p).xyzabc for p in statement.points]
            plan = plan_arc_move(self.robot, q_now, statement.kind, points, self.frames, self.params)
        elif self.variables.is_joint_target(statement.target):
            if statement.kind != "MOV":
                raise Refusal(alarms.ILLEGAL_COMMAND, "MVS takes a position, not joints")
            plan = plan_joint_move(self.robot, q_now, self.variables.joint_values(statement.target), self.params)
        else:
            target = self.variables.position(statement.target)
            planner = plan_pose_move if statement.kind == "MOV" else plan_linear_move
            plan = planner(self.robot, q_now, target.xyzabc, target.flag1, self.frames, self.params)
        self.motions.append(MotionRecord(plan.kind, now, plan.duration))
        # STOP brakes over the arm's own deceleration time (its timing, under this ACCEL).
        self._motion = RunningMotion(plan, now, timing_of(self.robot).ramp_times(self.params)[1])
        self.update(now)  # a zero-length move is over at once


def _as_vector(transform) -> tuple[float, ...]:
    return tuple(float(v) for v in matrix_to_xyzabc(np.asarray(transform)))
