"""Arm messages: ArmState, ArmCommand and the arm's replies."""

from __future__ import annotations

from typing import Annotated

import msgspec
from msgspec import Meta

from armhand.schemas import checks
from armhand.schemas.common import Command, Flag, Message, Mode, PositionTarget, Reply, Vec6
from armhand.schemas.device import DeviceCommands

Percent = Annotated[int, Meta(ge=1, le=100, description="percent, 1..100")]
AccelPercent = Annotated[int, Meta(ge=1, le=400, description="percent, 1..400 (100 = 0.2 s to full speed)")]
Spd = Annotated[float, Meta(gt=0, le=3500, description="linear tool speed, mm/s, up to 3500")]
TimeoutS = Annotated[float, Meta(gt=0, le=3600, description="seconds")]
ClientId = Annotated[str, Meta(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$",
                                description="a client's id, as in its lease token P/lease/<id> "
                                            "(P/lease/<identity>/<id> when sent on an identity key)")]
LeaseClient = Annotated[
    str,
    Meta(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$",
         description="extension: who sends the move; while a motion lease is held only its holder's moves are taken"),
]
# A move in mode "wait" is taken once the running move has ended; the server refuses it
# `timeout` after this long, and a client waits this much longer for that answer.
WAIT_MODE_LIMIT_S = 300.0
WAIT_MODE_REPLY_MARGIN_S = 10.0
StartAt = Annotated[
    float,
    Meta(gt=0, description="extension: UNIX time (s) at which the move must start on the device; the server "
         "prepares, holds the line and sends the move so that it arrives then (synchronised arm+hand steps)"),
]


class Alarm(msgspec.Struct, kw_only=True):
    no: int
    message: str = ""
    level: int = 0


class ArmState(Message, kw_only=True):
    connected: bool = False
    control: bool = False
    servo: bool = False
    moving: bool = False
    q: list[float] = msgspec.field(default_factory=lambda: [float("nan")] * 6)
    pose: list[float] = msgspec.field(default_factory=lambda: [float("nan")] * 6)
    flag: int | None = None
    ovrd: int = 100
    jovrd: int = 100
    spd: float = 0.0
    accel: list[int] = msgspec.field(default_factory=lambda: [100, 100])
    tool: list[float] = msgspec.field(default_factory=lambda: [0.0] * 6)
    base: list[float] = msgspec.field(default_factory=lambda: [0.0] * 6)
    alarm: Alarm | None = None
    # Extension to the wire contract: what is wrong with the serial line now (no answer,
    # unreadable answers, too slow, gone), None while it is healthy.
    fault: str | None = None


# -- replies (each command names its own in `reply`) ---------------------------------


class ControlReply(Reply, kw_only=True):
    control: bool


class ServoReply(Reply, kw_only=True):
    servo: bool


class StopReply(Reply, kw_only=True):
    was_moving: bool


class ResetReply(Reply, kw_only=True):
    cleared: int | None = None
    """the number of the alarm that was reset, None if none was pending"""


class PositionVariableReply(Reply, kw_only=True):
    name: str
    pose: list[float] | None = None
    flag: int | None = None


class JointsVariableReply(Reply, kw_only=True):
    name: str
    q: list[float] | None = None


class ToolReply(Reply, kw_only=True):
    tool: list[float]


class BaseReply(Reply, kw_only=True):
    base: list[float]


class SpdReply(Reply, kw_only=True):
    spd: float


class OvrdReply(Reply, kw_only=True):
    ovrd: int


class JovrdReply(Reply, kw_only=True):
    jovrd: int


class AccelReply(Reply, kw_only=True):
    accel: list[int]


class StatusReply(Reply, kw_only=True):
    servo: bool
    stopped: bool
    control: bool


class PositionReply(Reply, kw_only=True):
    pose: list[float]
    T: list[list[float]]
    flag: int | None = None


class FlagReply(Reply, kw_only=True):
    flag: int


class JointsReply(Reply, kw_only=True):
    q: list[float]


class AlarmReply(Reply, kw_only=True):
    alarm: Alarm | None = None
    """the alarm the controller holds now (number, ERRORMES text, level), None if none"""


class WaitStopReply(Reply, kw_only=True):
    stopped: bool = True
    q: list[float] | None = None
    duration_s: float | None = None
    """how long the move that just ended took, None if none was running"""


class MoveReply(Reply, kw_only=True):
    """Acceptance of a motion: the controller took it; completion comes as an event."""

    predicted_s: float | None = None


class LeaseReply(Reply, kw_only=True):
    holder: str | None = None
    """the client id now holding the motion lease (None after a release)"""
    identity: str | None = None
    """the holder's authenticated identity, None without one"""


# Seconds a client waits for wait_stop's answer beyond the wait it asked the server for.
WAIT_STOP_REPLY_MARGIN_S = 5.0


class MotionCommand(Command):
    """Base of the arm's moves: lease-gated, answered with MoveReply, and in mode "wait"
    answered only once the running move has ended."""

    motion = True
    reply = MoveReply

    def reply_timeout_s(self) -> float | None:
        return WAIT_MODE_LIMIT_S + WAIT_MODE_REPLY_MARGIN_S if getattr(self, "mode", None) == "wait" else None


# -- commands -------------------------------------------------------------------------

# Command-line hints (`Meta(extra={"cli": ...})`, read by the CLI that is derived from these
# structs; they change nothing on the wire): MELFA names are case-insensitive, the wire takes
# upper case.
UPPER_CASE = {"cli": "upper"}


class Cntl(Command, tag="cntl"):
    """CNTL: take (on) or give back (off) the operation right over the controller."""

    reply = ControlReply
    on: bool


class Servo(Command, tag="servo"):
    """SERVO: servo power on or off (SRVON / SRVOFF)."""

    reply = ServoReply
    on: bool


class Stop(Command, tag="stop"):
    """STOP: stop the running move (open to every caller, whoever holds the motion lease)."""

    reply = StopReply


class Reset(Command, tag="reset"):
    """RSTALRM: reset the pending alarm."""

    reply = ResetReply


class SetPosition(Command, tag="set_position"):
    """SETPOSITION: P<name> = a pose (MELFA vector or 4x4, posture `flag`), or the current pose."""

    reply = PositionVariableReply
    name: Annotated[str, Meta(extra=UPPER_CASE)]
    target: PositionTarget | None = None
    flag: Flag | None = None
    current: bool = False

    def __post_init__(self) -> None:
        if not checks.POSITION_NAME.match(self.name) or self.name in checks.RESERVED_POSITIONS:
            raise ValueError(
                f"name {self.name!r} is not a writable position variable; use P followed by letters/digits, e.g. 'P1'"
            )
        if self.current == (self.target is not None):
            raise ValueError("give exactly one of target (vector or 4x4) and current: true")
        if self.target is not None:
            checks.position_target("target", self.target, allow_names=False)


class SetJoints(Command, tag="set_joints"):
    """SETJOINTSVAL: J<name> = 6 joint angles in degrees, or the current joints."""

    reply = JointsVariableReply
    name: Annotated[str, Meta(extra=UPPER_CASE)]
    q: Vec6 | None = None
    current: bool = False

    def __post_init__(self) -> None:
        if not checks.JOINT_NAME.match(self.name) or self.name == "J_CURR":
            raise ValueError(
                f"name {self.name!r} is not a writable joint variable; use J followed by letters/digits, e.g. 'J1'"
            )
        if self.current == (self.q is not None):
            raise ValueError("give exactly one of q (6 joint angles) and current: true")
        if self.q is not None:
            checks.finite("q", self.q)


class Tool(Command, tag="tool"):
    """TOOL: the tool frame (a variable, a vector or a 4x4; zeros or P_NTOOL reset it)."""

    reply = ToolReply
    target: PositionTarget

    def __post_init__(self) -> None:
        checks.position_target("target", self.target)


class Base(Command, tag="base"):
    """BASE: the base frame (a variable, a vector or a 4x4; zeros or P_NBASE reset it)."""

    reply = BaseReply
    target: PositionTarget

    def __post_init__(self) -> None:
        checks.position_target("target", self.target)


class Mov(MotionCommand, tag="mov"):
    """MOV: joint-interpolated move to a pose (`flag`: the posture of a vector or 4x4 target)."""

    target: PositionTarget
    flag: Flag | None = None
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def __post_init__(self) -> None:
        checks.position_target("target", self.target)


class Mvs(Mov, tag="mvs"):
    """MVS: straight-line move to a pose."""


class Mvj(MotionCommand, tag="mvj"):
    """MVJ: joint move to 6 joint angles in degrees, or to a J variable."""

    target: str | list[float]
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def __post_init__(self) -> None:
        checks.joint_target("target", self.target)


class Mvt(MotionCommand, tag="mvt"):
    """MVT: move relative to the current tool frame (P_CURR * target); `straight`: on a line (MVS)."""

    target: PositionTarget
    straight: bool = False
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def __post_init__(self) -> None:
        checks.position_target("target", self.target)


class Mvr(MotionCommand, tag="mvr"):
    """MVR: arc from the first position through the second to the third."""

    targets: Annotated[list[PositionTarget], Meta(min_length=3, max_length=3, description="three positions")]
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def __post_init__(self) -> None:
        for i, target in enumerate(self.targets):
            checks.position_target(f"targets[{i}]", target)


class Mvr2(Mvr, tag="mvr2"):
    """MVR2: arc from the first position to the third, away from the second."""


class Mvr3(Mvr, tag="mvr3"):
    """MVR3: arc from the first position to the third around the second (the centre)."""


class Mvc(Mvr, tag="mvc"):
    """MVC: full circle through the three positions, back to the first."""


class SpdCmd(Command, tag="spd"):
    """SPD: linear tool speed of Cartesian moves, mm/s."""

    reply = SpdReply
    value: Spd


class Ovrd(Command, tag="ovrd"):
    """OVRD: speed override, percent."""

    reply = OvrdReply
    value: Percent


class Jovrd(Command, tag="jovrd"):
    """JOVRD: joint speed override (joint moves), percent."""

    reply = JovrdReply
    value: Percent


class Accel(Command, tag="accel"):
    """ACCEL: acceleration and deceleration, percent (one value sets both)."""

    reply = AccelReply
    acc: AccelPercent
    dec: Annotated[AccelPercent | None, Meta(extra={"cli": "positional"})] = None  # `accel 60 70`


class GetState(Command, tag="get_state"):
    """Servo, stopped and operation right."""

    reply = StatusReply
    reads = True


class WaitStop(Command, tag="wait_stop"):
    """Answer once the running move has ended (refused `timeout` after timeout_s)."""

    reply = WaitStopReply
    reads = True
    timeout_s: TimeoutS = 60.0

    def reply_timeout_s(self) -> float | None:
        return self.timeout_s + WAIT_STOP_REPLY_MARGIN_S


class GetPosition(Command, tag="get_position"):
    """GETPOSITION: the tool pose (MELFA vector and 4x4) and its posture FL1."""

    reply = PositionReply
    reads = True


class GetFlag(Command, tag="get_flag"):
    """The posture flag FL1 of the current pose."""

    reply = FlagReply
    reads = True


class GetJoints(Command, tag="get_joints"):
    """GETJOINTS: the joint angles in degrees."""

    reply = JointsReply
    reads = True


class GetAlarm(Command, tag="get_alarm"):
    """ERROR: the alarm the controller holds now (number, level), with its ERRORMES text."""

    reply = AlarmReply
    reads = True


class Acquire(Command, tag="acquire"):
    """Take the device's exclusive motion control (lease) for a client id."""

    reply = LeaseReply
    client: ClientId


class Release(Acquire, tag="release"):
    """Give the motion lease back."""


MOTION_COMMANDS = (Mov, Mvs, Mvj, Mvt, Mvr, Mvr2, Mvr3, Mvc)
ARM_COMMANDS = (
    Cntl, Servo, Stop, Reset, SetPosition, SetJoints, Tool, Base, *MOTION_COMMANDS,
    SpdCmd, Ovrd, Jovrd, Accel, GetState, WaitStop, GetPosition, GetFlag, GetJoints, GetAlarm, Acquire, Release,
)  # fmt: skip
ArmCommand = (
    Cntl | Servo | Stop | Reset | SetPosition | SetJoints | Tool | Base | Mov | Mvs | Mvj | Mvt
    | Mvr | Mvr2 | Mvr3 | Mvc | SpdCmd | Ovrd | Jovrd | Accel | GetState | WaitStop
    | GetPosition | GetFlag | GetJoints | GetAlarm | Acquire | Release
)  # fmt: skip
ArmMotion = Mov | Mvs | Mvj | Mvt | Mvr | Mvr2 | Mvr3 | Mvc


ARM = DeviceCommands("arm", ArmCommand, ARM_COMMANDS, stop=Stop)
