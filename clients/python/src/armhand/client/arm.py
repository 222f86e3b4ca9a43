"""The arm, as the MATLAB toolbox users know it: every toolbox command is a method here.

Positions are a variable name ("P1", "P1*P3", "P_CURR"), a MELFA vector [x,y,z,a,b,c]
(mm, deg) or a 4x4 matrix (numpy arrays welcome). `mode="now"` stops the running move
first, `mode="wait"` waits for it to end; without a mode a move during a move is refused
`busy`. Each method returns the server's reply map, or raises Refused (`.code`,
`.message`). `state()` is the latest published ArmState (a map), `subscribe(callback)`
calls back with every one (`events=True`: every arm event).

    arm = cell.arm
    await arm.cntl(True); await arm.servo(True)
    await arm.set_position("P0", current=True)
    await arm.mvs([300, 0, 400, 180, 0, 180], mode="wait")
    await arm.wait_stop()
"""

from __future__ import annotations

from typing import Any

from armhand.client.connection import Connection
from armhand.client.device import DeviceClient
from armhand.schemas.arm import ARM_COMMANDS, WAIT_MODE_LIMIT_S, WAIT_MODE_REPLY_MARGIN_S, ArmCommand

Target = Any
# A move in mode 'wait' is answered once the running move has ended and it was accepted, or
# refused when the server gives up: the request waits a little longer than the server does.
_WAIT_MODE_TIMEOUT_S = WAIT_MODE_LIMIT_S + WAIT_MODE_REPLY_MARGIN_S


class ArmClient(DeviceClient):
    def __init__(self, connection: Connection) -> None:
        super().__init__(connection, "arm", ArmCommand, ARM_COMMANDS)

    async def _move(self, op: str, mode: str | None, **fields: Any) -> dict[str, Any]:
        timeout = _WAIT_MODE_TIMEOUT_S if mode == "wait" else None
        return await self.command(op, timeout=timeout, mode=mode, client=self._c.lease_client, **fields)

    # operation right, servo, stop, alarm (CNTL, SERVO, STOP, RSTALRM)
    async def cntl(self, on: bool = True) -> dict[str, Any]:
        return await self.command("cntl", on=on)

    async def servo(self, on: bool = True) -> dict[str, Any]:
        return await self.command("servo", on=on)

    async def stop(self) -> dict[str, Any]:
        return await self.command("stop")

    async def reset(self) -> dict[str, Any]:
        return await self.command("reset")

    # variables (SETPOSITION, SETJOINTSVAL)
    async def set_position(
        self, name: str, target: Target = None, flag: int | None = None, current: bool = False
    ) -> dict[str, Any]:
        return await self.command("set_position", name=name, target=target, flag=flag, current=current or None)

    async def set_joints(self, name: str, q: Any = None, current: bool = False) -> dict[str, Any]:
        return await self.command("set_joints", name=name, q=q, current=current or None)

    # frames (TOOL, BASE): zeros, "P_NTOOL" / "P_NBASE" reset
    async def tool(self, target: Target) -> dict[str, Any]:
        return await self.command("tool", target=target)

    async def base(self, target: Target) -> dict[str, Any]:
        return await self.command("base", target=target)

    # motion (MOV, MVS, MVJ, MVT, MVR, MVR2, MVR3, MVC)
    async def mov(self, target: Target, flag: int | None = None, mode: str | None = None) -> dict[str, Any]:
        return await self._move("mov", mode, target=target, flag=flag)

    async def mvs(self, target: Target, flag: int | None = None, mode: str | None = None) -> dict[str, Any]:
        return await self._move("mvs", mode, target=target, flag=flag)

    async def mvj(self, target: Any, mode: str | None = None) -> dict[str, Any]:
        return await self._move("mvj", mode, target=target)

    async def mvt(self, target: Target, straight: bool = False, mode: str | None = None) -> dict[str, Any]:
        return await self._move("mvt", mode, target=target, straight=straight or None)

    async def mvr(self, p1: Target, p2: Target, p3: Target, mode: str | None = None) -> dict[str, Any]:
        return await self._move("mvr", mode, targets=[p1, p2, p3])

    async def mvr2(self, p1: Target, p2: Target, p3: Target, mode: str | None = None) -> dict[str, Any]:
        return await self._move("mvr2", mode, targets=[p1, p2, p3])

    async def mvr3(self, p1: Target, p2: Target, p3: Target, mode: str | None = None) -> dict[str, Any]:
        return await self._move("mvr3", mode, targets=[p1, p2, p3])

    async def mvc(self, p1: Target, p2: Target, p3: Target, mode: str | None = None) -> dict[str, Any]:
        return await self._move("mvc", mode, targets=[p1, p2, p3])

    # speed (SPD, OVRD, JOVRD, ACCEL)
    async def spd(self, value: float) -> dict[str, Any]:
        return await self.command("spd", value=value)

    async def ovrd(self, value: int) -> dict[str, Any]:
        return await self.command("ovrd", value=_whole(value))

    async def jovrd(self, value: int) -> dict[str, Any]:
        return await self.command("jovrd", value=_whole(value))

    async def accel(self, acc: int, dec: int | None = None) -> dict[str, Any]:
        return await self.command("accel", acc=_whole(acc), dec=None if dec is None else _whole(dec))

    # state (GETSTATE, 'WaitForStop', GETPOSITION, GETPOSITION_FLAG1, GETJOINTSVAL)
    async def get_state(self) -> dict[str, Any]:
        return await self.command("get_state")

    async def stopped(self) -> bool:
        return (await self.get_state())["stopped"]

    async def wait_stop(self, timeout_s: float = 60.0) -> dict[str, Any]:
        return await self.command("wait_stop", timeout=timeout_s + 5.0, timeout_s=timeout_s)

    async def get_position(self) -> dict[str, Any]:
        return await self.command("get_position")

    async def get_flag(self) -> int:
        return (await self.command("get_flag"))["flag"]

    async def get_joints(self) -> list[float]:
        return (await self.command("get_joints"))["q"]

    # exclusive motion control (lease)
    async def acquire(self, client: str) -> dict[str, Any]:
        return await self.command("acquire", client=client)

    async def release(self, client: str) -> dict[str, Any]:
        return await self.command("release", client=client)


def _whole(value: Any) -> Any:
    """50.0 -> 50: percentages travel as integers (a fraction is left for the server to refuse)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return value
    return int(number) if number.is_integer() else number
