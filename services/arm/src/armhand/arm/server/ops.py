"""The arm's ops: one coroutine method per op of `schemas.arm.ARM`, named as the op, which
the device-server skeleton dispatches to (the lease ops it serves itself).

Here the non-motion ones: operation right, servo, STOP, alarm reset, variables, frames,
speed parameters and the one-off queries, each as the controller lines the lab's toolbox
sent (`1;1;CNTLON`, `1;1;EXECSPD 400`, `1;1;DSTATE`, `1;9;PPOSF`, ...). The moves come
from `ArmMotions`. Each returns the reply struct its command names."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from armhand.arm.protocol import (
    Acceleration,
    AlarmReport,
    Base,
    Control,
    ControllerState,
    CopyJoints,
    CopyPosition,
    JointOverride,
    LocalProtocolError,
    Override,
    PositionReport,
    QueryAlarm,
    QueryJoints,
    QueryPosition,
    QueryState,
    ResetAlarm,
    Servo,
    SetJoints,
    SetPosition,
    Speed,
    Stop,
    Tool,
)
from armhand.arm.server.model import ArmModel
from armhand.arm.server.motion_tracker import MotionTracker
from armhand.arm.server.motions import ArmMotions
from armhand.arm.server.poller import ArmPoller, alarm_of
from armhand.arm.server.requests import ArmRequests
from armhand.arm.server.targets import (
    RESERVED_NAMES,
    KnownPose,
    VariableMirror,
    literal_pose,
    resolve_frame,
)
from armhand.kinematics import RV2A, xyzabc_to_matrix
from armhand.runtime import Refused
from armhand.schemas import arm as msg
from armhand.schemas.common import PositionTarget

__all__ = ["ArmOps"]


def _build(kind, *args):
    try:
        return kind(*args)
    except LocalProtocolError as error:
        raise Refused("bad_request", str(error)) from None


def _not_reserved(name: str) -> None:
    if name in RESERVED_NAMES:
        raise Refused("bad_request", f"{name} is reserved for the server's temporary targets; pick another name")


class ArmOps(ArmMotions):
    def __init__(self, requests: ArmRequests, model: ArmModel, tracker: MotionTracker, mirror: VariableMirror,
                 robot: RV2A, poller: ArmPoller, emit: Callable[..., None]) -> None:
        super().__init__(requests, model, tracker, mirror, robot)
        self.poller = poller
        self._emit = emit

    def current_pose(self) -> KnownPose | None:
        posed = self.model.pose_and_flag()
        return None if posed is None else KnownPose(posed[0], posed[1])

    # -- operation right, servo, stop, reset ----------------------------------------------------

    async def cntl(self, command: msg.Cntl) -> msg.ControlReply:
        await self.requests.send([Control(command.on)], "cntl " + ("on" if command.on else "off"))
        self.model.control = command.on
        return msg.ControlReply(control=command.on)

    async def servo(self, command: msg.Servo) -> msg.ServoReply:
        was_moving = self.tracker.moving
        await self.requests.send([Servo(command.on)], "servo " + ("on" if command.on else "off"))
        if not command.on and was_moving:
            self.tracker.stop_requested("servo off: the brakes stopped it")
        self.model.servo = command.on
        return msg.ServoReply(servo=command.on)

    async def stop(self, _command: msg.Stop) -> msg.StopReply:
        was_moving = self.tracker.moving
        await self.requests.send([Stop()], "stop")
        self.tracker.stop_requested("stop")
        return msg.StopReply(was_moving=was_moving)

    async def reset(self, _command: msg.Reset) -> msg.ResetReply:
        cleared = self.model.alarm
        await self.requests.send([ResetAlarm()], "reset")
        self.model.alarm = None
        if cleared is not None:
            self._emit("alarm_reset", f"alarm {cleared.no} reset", op="reset")
        return msg.ResetReply(cleared=None if cleared is None else cleared.no)

    # -- variables ------------------------------------------------------------------------------

    async def set_position(self, command: msg.SetPosition) -> msg.PositionVariableReply:
        _not_reserved(command.name)
        if command.current:
            current = self.current_pose()
            line = _build(CopyPosition, command.name, "P_CURR")
            await self.requests.send([line], f"set_position {command.name}")
            if current is not None:  # P_CURR as of the last joint report (2 decimals; exact when standing still)
                self.mirror.positions[line.name] = current
            known = self.mirror.positions.get(line.name)
            return msg.PositionVariableReply(name=line.name, pose=None if known is None else known.xyzabc.tolist(),
                                             flag=None if known is None else known.flag)
        line = _build(SetPosition, command.name, literal_pose(command.target).tolist(), command.flag)
        await self.requests.send([line], f"set_position {command.name}")
        return msg.PositionVariableReply(name=line.name, pose=list(line.pose), flag=line.flag1)

    async def set_joints(self, command: msg.SetJoints) -> msg.JointsVariableReply:
        _not_reserved(command.name)
        if command.current:
            line = _build(CopyJoints, command.name, "J_CURR")
            q = None if self.model.q is None else self.model.q.copy()
            await self.requests.send([line], f"set_joints {command.name}")
            if q is not None:
                self.mirror.joints[line.name] = q
            return msg.JointsVariableReply(name=line.name, q=None if q is None else q.tolist())
        line = _build(SetJoints, command.name, list(command.q))
        await self.requests.send([line], f"set_joints {command.name}")
        return msg.JointsVariableReply(name=line.name, q=list(line.q))

    # -- frames and speed parameters ------------------------------------------------------------

    async def tool(self, command: msg.Tool) -> msg.ToolReply:
        return msg.ToolReply(tool=await self._frame(command.target, "tool"))

    async def base(self, command: msg.Base) -> msg.BaseReply:
        return msg.BaseReply(base=await self._frame(command.target, "base"))

    async def _frame(self, target: PositionTarget, kind: str) -> list[float]:
        expression, xyzabc, setup = resolve_frame(target, kind, self.mirror, self.current_pose(),
                                                  self.model.settings)
        line = _build(Tool if kind == "tool" else Base, expression)
        await self.requests.send([*setup, line], kind)
        vector = tuple(float(v) for v in xyzabc)
        self.model.update_settings(**{kind: vector})
        return list(vector)

    async def spd(self, command: msg.SpdCmd) -> msg.SpdReply:
        await self.requests.send([_build(Speed, command.value)], "spd")
        self.model.update_settings(spd=float(command.value))
        return msg.SpdReply(spd=float(command.value))

    async def ovrd(self, command: msg.Ovrd) -> msg.OvrdReply:
        await self.requests.send([_build(Override, command.value)], "ovrd")
        self.model.update_settings(ovrd=int(command.value))
        return msg.OvrdReply(ovrd=int(command.value))

    async def jovrd(self, command: msg.Jovrd) -> msg.JovrdReply:
        await self.requests.send([_build(JointOverride, command.value)], "jovrd")
        self.model.update_settings(jovrd=int(command.value))
        return msg.JovrdReply(jovrd=int(command.value))

    async def accel(self, command: msg.Accel) -> msg.AccelReply:
        await self.requests.send([_build(Acceleration, command.acc, command.dec)], "accel")
        accel = (int(command.acc), int(command.acc if command.dec is None else command.dec))
        self.model.update_settings(accel=accel)
        return msg.AccelReply(accel=list(accel))

    # -- queries (each a fresh answer from the controller) --------------------------------------

    async def get_state(self, _command: msg.GetState) -> msg.StatusReply:
        answer = await self.requests.query(QueryState(), "get_state")
        self.poller.apply_state(answer)
        state: ControllerState = answer.result  # type: ignore[assignment]
        return msg.StatusReply(servo=state.servo_on, stopped=not state.moving, control=state.operation_enabled)

    async def _position(self, what: str) -> PositionReport:
        answer = await self.requests.query(QueryPosition(), what)
        return answer.result  # type: ignore[return-value]

    async def get_position(self, _command: msg.GetPosition) -> msg.PositionReply:
        report = await self._position("get_position")
        pose = [float(v) for v in report.pose]
        return msg.PositionReply(pose=pose, T=xyzabc_to_matrix(np.array(pose)).tolist(), flag=report.flag1)

    async def get_flag(self, _command: msg.GetFlag) -> msg.FlagReply:
        report = await self._position("get_flag")
        flag = report.flag1
        if flag is None:  # the controller left it blank: the joints tell (FL1 ignores TOOL/BASE)
            posed = self.model.pose_and_flag()
            if posed is None:
                raise Refused("device_error", "the controller reported no FL1 and the joints are not known yet")
            flag = posed[1]
        return msg.FlagReply(flag=flag)

    async def get_joints(self, _command: msg.GetJoints) -> msg.JointsReply:
        answer = await self.requests.query(QueryJoints(), "get_joints")
        self.poller.apply_joints(answer)
        return msg.JointsReply(q=[float(v) for v in answer.result.q])  # type: ignore[union-attr]

    async def get_alarm(self, _command: msg.GetAlarm) -> msg.AlarmReply:
        report = (await self.requests.query(QueryAlarm(), "get_alarm")).result
        if not isinstance(report, AlarmReport) or report.no is None:  # none pending
            return msg.AlarmReply(alarm=None)
        text = await self.requests.line.error_text(report.no)  # ERRORMES, asked once per number
        return msg.AlarmReply(alarm=alarm_of(report, text))

    async def wait_stop(self, command: msg.WaitStop) -> msg.WaitStopReply:
        self.requests.require_link("wait_stop")
        duration = None
        if self.tracker.moving:
            await self.requests.wait_idle(command.timeout_s, "wait_stop")
            duration = self.tracker.last_duration_s
        q = None if self.model.q is None else self.model.q.tolist()
        return msg.WaitStopReply(stopped=True, q=q, duration_s=duration)
