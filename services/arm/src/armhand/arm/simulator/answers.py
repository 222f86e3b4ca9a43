"""The text of the simulated controller's answers, formatted like the real CR1's."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "RUN_MOVING", "RUN_OPERATION_ENABLED", "RUN_READY", "RUN_SERVO_ON", "STOP_IDLE",
    "format_dstate", "format_jposf", "format_pposf", "format_state",
]

RUN_READY = 0x01  # set in every DSTATE the lab recorded (`A1...`); its meaning is undocumented
RUN_SERVO_ON = 0x20
RUN_MOVING = 0x40
RUN_OPERATION_ENABLED = 0x80
# The recorded idle answer has STOP byte 06: 0x02 "stop" (not running) plus an undocumented 0x04.
STOP_IDLE = 0x06
NO_LIMIT_BITS = "00000000"  # + and - soft-limit bits, 4 hex digits each


def _two_decimals(value: float) -> str:
    text = f"{value:.2f}"
    return "0.00" if text == "-0.00" else text


def _plain(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else _two_decimals(value)


def format_dstate(run_status: int, stop_status: int, error_no: int, step: int = 1, mechanism: int = 0) -> str:
    """`A1060;1;0`: RUN and STOP bytes in hex, the pending error number (0: none), step, mechanism."""
    return f"{run_status:02X}{stop_status:02X}{error_no};{step};{mechanism}"


def _trailer(flag1: int | None, flag2: int | None, override: float, tool_speed: float) -> str:
    flags = "****,****" if flag1 is None else f"{flag1},{flag2 or 0}"
    return f";{flags};{_plain(override)};{_two_decimals(tool_speed)};{NO_LIMIT_BITS}"


def format_pposf(pose: Sequence[float], flag1: int, override: float, tool_speed: float) -> str:
    """`X;535.21;Y;-0.03;...;C;0.00;;7,0;50;0.00;00000000`."""
    axes = ";".join(f"{label};{_two_decimals(v)}" for label, v in zip("XYZABC", pose, strict=True))
    return axes + ";" + _trailer(flag1, 0, override, tool_speed)


def format_jposf(q: Sequence[float], override: float, tool_speed: float) -> str:
    """`J1;10.90;...;J6;-183.40;;****,****;20;30.28;00000000` (a joint report has no flags)."""
    axes = ";".join(f"J{i};{_two_decimals(v)}" for i, v in enumerate(q, start=1))
    return axes + ";" + _trailer(None, None, override, tool_speed)


def format_state(run_status: int, stop_status: int, error_no: int, override: float) -> str:
    """STATE: `<program>;<line>;<override>;<edit>;<RUN><STOP>;<error>;<step>;<mech>` (no program loaded)."""
    return f";1;{_plain(override)};0;{run_status:02X}{stop_status:02X};{error_no};1;0"
