"""The arm, as the MATLAB toolbox users know it: every toolbox command is a method here.

Positions are a variable name ("P1", "P1*P3", "P_CURR"), a MELFA vector [x,y,z,a,b,c]
(mm, deg) or a 4x4 matrix (numpy arrays welcome). `mode="now"` stops the running move
first, `mode="wait"` waits for it to end; without a mode a move during a move is refused
`busy`. Each method returns the op's reply struct (schemas.arm: `reply.pose`, and
`reply["pose"]` as well), or raises Refused (`.code`, `.message`). Any other op of the
contract is a method too (`DeviceClient.__getattr__`), its fields as keywords. `state()` is
the latest published ArmState (a map), `subscribe(callback)` calls back with every one
(`events=True`: every arm event).

    arm = cell.arm
    await arm.cntl(True); await arm.servo(True)
    await arm.set_position("P0", current=True)
    await arm.mvs([300, 0, 400, 180, 0, 180], mode="wait")
    await arm.wait_stop()
"""

from __future__ import annotations

from typing import Any

from armhand.client.connection import ArrayLike, Connection
from armhand.client.device import DeviceClient
from armhand.schemas.arm import (
    ARM,
    AccelReply,
    BaseReply,
    ControlReply,
    FlagReply,
    JointsReply,
    JointsVariableReply,
    JovrdReply,
    LeaseReply,
    MoveReply,
    OvrdReply,
    PositionReply,
    PositionVariableReply,
    ResetReply,
    ServoReply,
    SpdReply,
    StatusReply,
    StopReply,
    ToolReply,
    WaitStopReply,
)
from armhand.schemas.common import Mode, PositionTarget, Vec6

Target = PositionTarget | ArrayLike
Joints = Vec6 | ArrayLike


class ArmClient(DeviceClient):
    def __init__(self, connection: Connection) -> None:
        super().__init__(connection, ARM)

    # operation right, servo, stop, alarm (CNTL, SERVO, STOP, RSTALRM)
    async def cntl(self, on: bool = True) -> ControlReply:
        return await self._ask(ControlReply, "cntl", on=on)

    async def servo(self, on: bool = True) -> ServoReply:
        return await self._ask(ServoReply, "servo", on=on)

    async def stop(self) -> StopReply:
        return await self._ask(StopReply, "stop")

    async def reset(self) -> ResetReply:
        return await self._ask(ResetReply, "reset")

    # variables (SETPOSITION, SETJOINTSVAL)
    async def set_position(
        self, name: str, target: Target | None = None, flag: int | None = None, current: bool = False
    ) -> PositionVariableReply:
        return await self._ask(PositionVariableReply, "set_position", name=name, target=target, flag=flag,
                               current=current)

    async def set_joints(self, name: str, q: Joints | None = None, current: bool = False) -> JointsVariableReply:
        return await self._ask(JointsVariableReply, "set_joints", name=name, q=q, current=current)

    # frames (TOOL, BASE): zeros, "P_NTOOL" / "P_NBASE" reset
    async def tool(self, target: Target) -> ToolReply:
        return await self._ask(ToolReply, "tool", target=target)

    async def base(self, target: Target) -> BaseReply:
        return await self._ask(BaseReply, "base", target=target)

    # motion (MOV, MVS, MVJ, MVT, MVR, MVR2, MVR3, MVC); the lease, if held, goes with them
    async def mov(self, target: Target, flag: int | None = None, mode: Mode | None = None) -> MoveReply:
        return await self._ask(MoveReply, "mov", target=target, flag=flag, mode=mode)

    async def mvs(self, target: Target, flag: int | None = None, mode: Mode | None = None) -> MoveReply:
        return await self._ask(MoveReply, "mvs", target=target, flag=flag, mode=mode)

    async def mvj(self, target: str | Joints, mode: Mode | None = None) -> MoveReply:
        return await self._ask(MoveReply, "mvj", target=target, mode=mode)

    async def mvt(self, target: Target, straight: bool = False, mode: Mode | None = None) -> MoveReply:
        return await self._ask(MoveReply, "mvt", target=target, straight=straight, mode=mode)

    async def mvr(self, p1: Target, p2: Target, p3: Target, mode: Mode | None = None) -> MoveReply:
        return await self._ask(MoveReply, "mvr", targets=[p1, p2, p3], mode=mode)

    async def mvr2(self, p1: Target, p2: Target, p3: Target, mode: Mode | None = None) -> MoveReply:
        return await self._ask(MoveReply, "mvr2", targets=[p1, p2, p3], mode=mode)

    async def mvr3(self, p1: Target, p2: Target, p3: Target, mode: Mode | None = None) -> MoveReply:
        return await self._ask(MoveReply, "mvr3", targets=[p1, p2, p3], mode=mode)

    async def mvc(self, p1: Target, p2: Target, p3: Target, mode: Mode | None = None) -> MoveReply:
        return await self._ask(MoveReply, "mvc", targets=[p1, p2, p3], mode=mode)

    # speed (SPD, OVRD, JOVRD, ACCEL)
    async def spd(self, value: float) -> SpdReply:
        return await self._ask(SpdReply, "spd", value=value)

    async def ovrd(self, value: int) -> OvrdReply:
        return await self._ask(OvrdReply, "ovrd", value=_whole(value))

    async def jovrd(self, value: int) -> JovrdReply:
        return await self._ask(JovrdReply, "jovrd", value=_whole(value))

    async def accel(self, acc: int, dec: int | None = None) -> AccelReply:
        return await self._ask(AccelReply, "accel", acc=_whole(acc), dec=None if dec is None else _whole(dec))

    # state (GETSTATE, 'WaitForStop', GETPOSITION, GETPOSITION_FLAG1, GETJOINTSVAL)
    async def get_state(self) -> StatusReply:
        return await self._ask(StatusReply, "get_state")

    async def stopped(self) -> bool:
        return (await self.get_state()).stopped

    async def wait_stop(self, timeout_s: float = 60.0) -> WaitStopReply:
        """Until the running move has ended (at most `timeout_s`; the reply wait follows it)."""
        return await self._ask(WaitStopReply, "wait_stop", timeout_s=timeout_s)

    async def get_position(self) -> PositionReply:
        return await self._ask(PositionReply, "get_position")

    async def get_flag(self) -> int:
        return (await self._ask(FlagReply, "get_flag")).flag

    async def get_joints(self) -> list[float]:
        return (await self._ask(JointsReply, "get_joints")).q

    # exclusive motion control (lease; client/lease.py holds it with its token)
    async def acquire(self, client: str) -> LeaseReply:
        return await self._ask(LeaseReply, "acquire", client=client)

    async def release(self, client: str) -> LeaseReply:
        return await self._ask(LeaseReply, "release", client=client)


def _whole(value: Any) -> Any:
    """50.0 -> 50: percentages travel as integers (a fraction is left for the server to refuse)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return value
    return int(number) if number.is_integer() else number
