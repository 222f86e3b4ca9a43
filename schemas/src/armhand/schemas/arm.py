"""Arm messages: ArmState, ArmCommand and the arm's replies."""

from __future__ import annotations

from typing import Annotated

import msgspec
from msgspec import Meta

from armhand.schemas import checks
from armhand.schemas.common import Command, Flag, Message, Mode, PositionTarget, Reply, Vec6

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


# -- commands -------------------------------------------------------------------------


class Cntl(Command, tag="cntl"):
    on: bool


class Servo(Command, tag="servo"):
    on: bool


class Stop(Command, tag="stop"):
    pass


class Reset(Command, tag="reset"):
    pass


class SetPosition(Command, tag="set_position"):
    name: str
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
    name: str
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
    target: PositionTarget

    def __post_init__(self) -> None:
        checks.position_target("target", self.target)


class Base(Command, tag="base"):
    target: PositionTarget

    def __post_init__(self) -> None:
        checks.position_target("target", self.target)


class Mov(Command, tag="mov"):
    target: PositionTarget
    flag: Flag | None = None
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def __post_init__(self) -> None:
        checks.position_target("target", self.target)


class Mvs(Mov, tag="mvs"):
    pass


class Mvj(Command, tag="mvj"):
    target: str | list[float]
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def __post_init__(self) -> None:
        checks.joint_target("target", self.target)


class Mvt(Command, tag="mvt"):
    """Move relative to the current tool frame (P_CURR * target)."""

    target: PositionTarget
    straight: bool = False
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def __post_init__(self) -> None:
        checks.position_target("target", self.target)


class Mvr(Command, tag="mvr"):
    targets: Annotated[list[PositionTarget], Meta(min_length=3, max_length=3, description="three positions")]
    mode: Mode | None = None
    start_at: StartAt | None = None
    client: LeaseClient | None = None

    def __post_init__(self) -> None:
        for i, target in enumerate(self.targets):
            checks.position_target(f"targets[{i}]", target)


class Mvr2(Mvr, tag="mvr2"):
    pass


class Mvr3(Mvr, tag="mvr3"):
    pass


class Mvc(Mvr, tag="mvc"):
    pass


class SpdCmd(Command, tag="spd"):
    value: Spd


class Ovrd(Command, tag="ovrd"):
    value: Percent


class Jovrd(Command, tag="jovrd"):
    value: Percent


class Accel(Command, tag="accel"):
    acc: AccelPercent
    dec: AccelPercent | None = None


class GetState(Command, tag="get_state"):
    pass


class WaitStop(Command, tag="wait_stop"):
    timeout_s: TimeoutS = 60.0


class GetPosition(Command, tag="get_position"):
    pass


class GetFlag(Command, tag="get_flag"):
    pass


class GetJoints(Command, tag="get_joints"):
    pass


class Acquire(Command, tag="acquire"):
    client: ClientId


class Release(Acquire, tag="release"):
    pass


MOTION_COMMANDS = (Mov, Mvs, Mvj, Mvt, Mvr, Mvr2, Mvr3, Mvc)
ARM_COMMANDS = (
    Cntl, Servo, Stop, Reset, SetPosition, SetJoints, Tool, Base, *MOTION_COMMANDS,
    SpdCmd, Ovrd, Jovrd, Accel, GetState, WaitStop, GetPosition, GetFlag, GetJoints, Acquire, Release,
)  # fmt: skip
ArmCommand = (
    Cntl | Servo | Stop | Reset | SetPosition | SetJoints | Tool | Base | Mov | Mvs | Mvj | Mvt
    | Mvr | Mvr2 | Mvr3 | Mvc | SpdCmd | Ovrd | Jovrd | Accel | GetState | WaitStop
    | GetPosition | GetFlag | GetJoints | Acquire | Release
)  # fmt: skip
ArmMotion = Mov | Mvs | Mvj | Mvt | Mvr | Mvr2 | Mvr3 | Mvc


# -- replies --------------------------------------------------------------------------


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


class MoveReply(Reply, kw_only=True):
    """Acceptance of a motion: the controller took it; completion comes as an event."""

    predicted_s: float | None = None
