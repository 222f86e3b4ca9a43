"""The arm's non-motion ops: operation right, servo, STOP, alarm reset, variables, frames,
speed parameters and the one-off queries, each as the controller lines the lab's toolbox
sent (`1;1;CNTLON`, `1;1;EXECSPD 400`, `1;1;DSTATE`, `1;9;PPOSF`, ...)."""

from __future__ import annotations

import numpy as np

from armhand.arm.arm_model import ArmModel
from armhand.arm.arm_motion_tracker import MotionTracker
from armhand.arm.arm_poller import ArmPoller
from armhand.arm.arm_requests import ArmRequests
from armhand.arm.arm_targets import (
    RESERVED_NAMES,
    KnownPose,
    VariableMirror,
    literal_pose,
    resolve_frame,
)
from armhand.arm.protocol import (
    Acceleration,
    Base,
    Control,
    ControllerState,
    CopyJoints,
    CopyPosition,
    JointOverride,
    LocalProtocolError,
    Override,
    PositionReport,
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
from armhand.kinematics import xyzabc_to_matrix
from armhand.runtime import Refused
from armhand.schemas import arm as msg

__all__ = ["ArmCommands"]


def _build(kind, *args):
    try:
        return kind(*args)
    except LocalProtocolError as error:
        raise Refused("bad_request", str(error)) from None


def _not_reserved(name: str) -> None:
    if name in RESERVED_NAMES:
        raise Refused("bad_request", f"{name} is reserved for the server's temporary targets; pick another name")


class ArmCommands:
    def __init__(self, requests: ArmRequests, model: ArmModel, tracker: MotionTracker, mirror: VariableMirror,
                 poller: ArmPoller, emit) -> None:
        self.requests = requests
        self.model = model
        self.tracker = tracker
        self.mirror = mirror
        self.poller = poller
        self._emit = emit

    def current_pose(self) -> KnownPose | None:
        posed = self.model.pose_and_flag()
        return None if posed is None else KnownPose(posed[0], posed[1])

    # -- operation right, servo, stop, reset ----------------------------------------------------

    async def cntl(self, command: msg.Cntl) -> dict:
        await self.requests.send([Control(command.on)], "cntl " + ("on" if command.on else "off"))
        self.model.control = command.on
        return {"control": command.on}

    async def servo(self, command: msg.Servo) -> dict:
        was_moving = self.tracker.moving
        await self.requests.send([Servo(command.on)], "servo " + ("on" if command.on else "off"))
        if not command.on and was_moving:
            self.tracker.stop_requested("servo off: the brakes stopped it")
        self.model.servo = command.on
        return {"servo": command.on}

    async def stop(self, _command: msg.Stop) -> dict:
        was_moving = self.tracker.moving
        await self.requests.send([Stop()], "stop")
        self.tracker.stop_requested("stop")
        return {"was_moving": was_moving}

    async def reset(self, _command: msg.Reset) -> dict:
        cleared = self.model.alarm
        await self.requests.send([ResetAlarm()], "reset")
        self.model.alarm = None
        if cleared is not None:
            self._emit("alarm_reset", f"alarm {cleared.no} reset", op="reset")
        return {"cleared": None if cleared is None else cleared.no}

    # -- variables ------------------------------------------------------------------------------

    async def set_position(self, command: msg.SetPosition) -> dict:
        _not_reserved(command.name)
        if command.current:
            current = self.current_pose()
            line = _build(CopyPosition, command.name, "P_CURR")
            await self.requests.send([line], f"set_position {command.name}")
            if current is not None:  # P_CURR as of the last joint report (2 decimals; exact when standing still)
                self.mirror.positions[line.name] = current
            known = self.mirror.positions.get(line.name)
            return {"name": line.name, "pose": None if known is None else known.xyzabc.tolist(),
                    "flag": None if known is None else known.flag}
        line = _build(SetPosition, command.name, literal_pose(command.target).tolist(), command.flag)
        await self.requests.send([line], f"set_position {command.name}")
        return {"name": line.name, "pose": list(line.pose), "flag": line.flag1}

    async def set_joints(self, command: msg.SetJoints) -> dict:
        _not_reserved(command.name)
        if command.current:
            line = _build(CopyJoints, command.name, "J_CURR")
            q = None if self.model.q is None else self.model.q.copy()
            await self.requests.send([line], f"set_joints {command.name}")
            if q is not None:
                self.mirror.joints[line.name] = q
            return {"name": line.name, "q": None if q is None else q.tolist()}
        line = _build(SetJoints, command.name, list(command.q))
        await self.requests.send([line], f"set_joints {command.name}")
        return {"name": line.name, "q": list(line.q)}

    # -- frames and speed parameters ------------------------------------------------------------

    async def frame(self, command: msg.Tool | msg.Base) -> dict:
        kind = "tool" if isinstance(command, msg.Tool) else "base"
        expression, xyzabc, setup = resolve_frame(command.target, kind, self.mirror, self.current_pose(),
                                                  self.model.settings)
        line = _build(Tool if kind == "tool" else Base, expression)
        await self.requests.send([*setup, line], kind)
        vector = tuple(float(v) for v in xyzabc)
        self.model.update_settings(**{kind: vector})
        return {kind: list(vector)}

    async def spd(self, command: msg.SpdCmd) -> dict:
        await self.requests.send([_build(Speed, command.value)], "spd")
        self.model.update_settings(spd=float(command.value))
        return {"spd": float(command.value)}

    async def ovrd(self, command: msg.Ovrd) -> dict:
        await self.requests.send([_build(Override, command.value)], "ovrd")
        self.model.update_settings(ovrd=int(command.value))
        return {"ovrd": int(command.value)}

    async def jovrd(self, command: msg.Jovrd) -> dict:
        await self.requests.send([_build(JointOverride, command.value)], "jovrd")
        self.model.update_settings(jovrd=int(command.value))
        return {"jovrd": int(command.value)}

    async def accel(self, command: msg.Accel) -> dict:
        await self.requests.send([_build(Acceleration, command.acc, command.dec)], "accel")
        accel = (int(command.acc), int(command.acc if command.dec is None else command.dec))
        self.model.update_settings(accel=accel)
        return {"accel": list(accel)}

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

    async def wait_stop(self, command: msg.WaitStop) -> dict:
        self.requests.require_link("wait_stop")
        duration = None
        if self.tracker.moving:
            await self.requests.wait_idle(command.timeout_s, "wait_stop")
            duration = self.tracker.last_duration_s
        q = None if self.model.q is None else self.model.q.tolist()
        return {"stopped": True, "q": q, "duration_s": duration}
