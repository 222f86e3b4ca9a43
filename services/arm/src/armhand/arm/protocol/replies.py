"""What the controller answers: one CR-terminated line, into typed results.

`parse_reply` classifies any line (`QoK` success, `QeR<no.>` failure; lower-case `Qok` /
`Qer`: an alarm is pending); the `parse_*` functions read the payload of a successful query.
Both raise `RemoteProtocolError` for a line that does not fit, so a desynchronised link is
noticed instead of misread.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from armhand.arm.protocol.errors import RemoteProtocolError

__all__ = [
    "PLACEHOLDER",
    "RUN_MOVING",
    "RUN_OPERATION_ENABLED",
    "RUN_SERVO_ON",
    "STOP_EMERGENCY",
    "STOP_STOPPED",
    "AlarmReport",
    "ControllerState",
    "ErrorMessage",
    "JointsReport",
    "PositionReport",
    "Reply",
    "parse_alarm",
    "parse_error_message",
    "parse_joints",
    "parse_position",
    "parse_reply",
    "parse_state",
]

RUN_SERVO_ON = 0x20
RUN_MOVING = 0x40
RUN_OPERATION_ENABLED = 0x80
STOP_EMERGENCY = 0x01
STOP_STOPPED = 0x02
PLACEHOLDER = "****"  # a field the controller cannot fill (e.g. FL1 of a joint report)

_OK, _OK_ALARM, _ERROR, _ERROR_ALARM = "QoK", "Qok", "QeR", "Qer"


@dataclass(frozen=True)
class Reply:
    """One answer line. `alarm_pending` is the lower-case form (`Qok`, `Qer`)."""

    ok: bool
    alarm_pending: bool
    error_no: int | None  # the 4-digit number of a QeR/Qer, None on success
    text: str  # what follows QoK, or what follows the error number
    raw: bytes

    @property
    def refused(self) -> bool:
        return not self.ok


def parse_reply(line: bytes) -> Reply:
    """Classify one answer line (the CR may be included)."""
    raw = bytes(line)
    body = raw[:-1] if raw.endswith(b"\r") else raw
    try:
        text = body.decode("ascii")
    except UnicodeDecodeError:
        raise RemoteProtocolError(f"answer is not ASCII: {raw!r}") from None
    head, rest = text[:3], text[3:]
    if head in (_OK, _OK_ALARM):
        return Reply(True, head == _OK_ALARM, None, rest, raw)
    if head in (_ERROR, _ERROR_ALARM):
        digits = rest[:4]
        if len(digits) != 4 or not digits.isdigit():
            raise RemoteProtocolError(f"error answer without a 4-digit number: {raw!r}")
        return Reply(False, head == _ERROR_ALARM, int(digits), rest[4:], raw)
    raise RemoteProtocolError(f"answer does not start with QoK/Qok/QeR/Qer: {raw!r}")


@dataclass(frozen=True)
class ControllerState:
    """DSTATE: `<RUN 2 hex><STOP 2 hex><error no.>;<step>;<mech>`, e.g. `A1060;1;0`."""

    run_status: int
    stop_status: int
    error_no: int  # 0 when no alarm is pending
    step: int | None
    mechanism: int | None

    @property
    def servo_on(self) -> bool:
        return bool(self.run_status & RUN_SERVO_ON)

    @property
    def moving(self) -> bool:
        return bool(self.run_status & RUN_MOVING)

    @property
    def operation_enabled(self) -> bool:
        """CNTL on: this PC holds the operation right."""
        return bool(self.run_status & RUN_OPERATION_ENABLED)

    @property
    def emergency_stop(self) -> bool:
        return bool(self.stop_status & STOP_EMERGENCY)

    @property
    def stopped(self) -> bool:
        return bool(self.stop_status & STOP_STOPPED)


def _hex_byte(text: str, what: str, payload: str) -> int:
    try:
        return int(text, 16)
    except ValueError:
        raise RemoteProtocolError(f"DSTATE {what} byte {text!r} is not hex in {payload!r}") from None


def _optional_int(text: str, what: str, payload: str) -> int | None:
    text = text.strip()
    if text == "" or text == PLACEHOLDER:
        return None
    try:
        return int(text)
    except ValueError:
        raise RemoteProtocolError(f"{what} {text!r} is not an integer in {payload!r}") from None


def parse_state(payload: str) -> ControllerState:
    """The payload of a DSTATE answer (after `QoK`)."""
    fields = payload.split(";")
    head = fields[0]
    if len(head) < 4:
        raise RemoteProtocolError(f"DSTATE answer too short: {payload!r}")
    run_status = _hex_byte(head[:2], "RUN", payload)
    stop_status = _hex_byte(head[2:4], "STOP", payload)
    error_no = _optional_int(head[4:], "error number", payload) or 0
    step = _optional_int(fields[1], "step", payload) if len(fields) > 1 else None
    mechanism = _optional_int(fields[2], "mechanism", payload) if len(fields) > 2 else None
    return ControllerState(run_status, stop_status, error_no, step, mechanism)


@dataclass(frozen=True)
class _Trailer:
    flag1: int | None
    flag2: int | None
    override: float | None
    tool_speed: float | None
    plus_limits: int | None  # bit per axis beyond its + soft limit
    minus_limits: int | None


@dataclass(frozen=True)
class PositionReport:
    """PPOSF: the tool pose `(X, Y, Z, A, B, C)` in mm/deg, its flags and the speed status."""

    pose: tuple[float, float, float, float, float, float]
    flag1: int | None
    flag2: int | None
    override: float | None  # OVRD in %
    tool_speed: float | None  # current tool speed in mm/s
    plus_limits: int | None
    minus_limits: int | None


@dataclass(frozen=True)
class JointsReport:
    """JPOSF: the joint angles `q` J1..J6 in degrees and the speed status (flags usually `****`)."""

    q: tuple[float, float, float, float, float, float]
    flag1: int | None
    flag2: int | None
    override: float | None
    tool_speed: float | None
    plus_limits: int | None
    minus_limits: int | None


def _number(text: str, what: str, payload: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise RemoteProtocolError(f"{what} {text!r} is not a number in {payload!r}") from None
    if not math.isfinite(value):
        raise RemoteProtocolError(f"{what} {text!r} is not finite in {payload!r}")
    return value


def _optional_number(text: str, what: str, payload: str) -> float | None:
    text = text.strip()
    if text == "" or text == PLACEHOLDER:
        return None
    return _number(text, what, payload)


def _limit_bits(text: str, payload: str) -> tuple[int | None, int | None]:
    # The manual writes `+limit,-limit`; the controller sends 8 hex digits (4 + 4) run together.
    text = text.strip()
    if not text or PLACEHOLDER in text:
        return None, None
    parts = text.split(",") if "," in text else [text[: len(text) // 2], text[len(text) // 2:]]
    if len(parts) != 2:
        raise RemoteProtocolError(f"limit field {text!r} is neither 'hex,hex' nor 8 hex digits in {payload!r}")
    try:
        return int(parts[0], 16), int(parts[1], 16)
    except ValueError:
        raise RemoteProtocolError(f"limit field {text!r} is not hex in {payload!r}") from None


def _split_axes(payload: str, labels: tuple[str, ...], what: str) -> tuple[tuple[float, ...], _Trailer]:
    """`L1;v1;L2;v2;...;;FL1,FL2;ovrd;speed;limits` -> values of `labels` (in order) and the trailer."""
    axes_text, separator, trailer_text = payload.partition(";;")
    if not separator:
        raise RemoteProtocolError(f"{what} answer has no ';;' before its flags: {payload!r}")
    fields = axes_text.split(";")
    if len(fields) % 2:
        raise RemoteProtocolError(f"{what} answer has an axis label without a value: {payload!r}")
    values = {fields[i].strip().upper(): fields[i + 1] for i in range(0, len(fields), 2)}
    missing = [label for label in labels if label not in values]
    if missing:
        raise RemoteProtocolError(f"{what} answer lacks {', '.join(missing)}: {payload!r}")
    axes = tuple(_number(values[label], label, payload) for label in labels)
    trailer = trailer_text.split(";")
    trailer += [""] * (4 - len(trailer))
    flag_parts = trailer[0].split(",") + [""]
    plus, minus = _limit_bits(trailer[3], payload)
    return axes, _Trailer(
        flag1=_optional_int(flag_parts[0], "FL1", payload),
        flag2=_optional_int(flag_parts[1], "FL2", payload),
        override=_optional_number(trailer[1], "override", payload),
        tool_speed=_optional_number(trailer[2], "tool speed", payload),
        plus_limits=plus,
        minus_limits=minus,
    )


def parse_position(payload: str) -> PositionReport:
    """The payload of a PPOSF answer, e.g. `X;535.21;Y;-0.03;...;C;0.00;;7,0;50;0.00;00000000`."""
    axes, t = _split_axes(payload, ("X", "Y", "Z", "A", "B", "C"), "PPOSF")
    return PositionReport(axes, t.flag1, t.flag2, t.override, t.tool_speed,  # type: ignore[arg-type]
                          t.plus_limits, t.minus_limits)


def parse_joints(payload: str) -> JointsReport:
    """The payload of a JPOSF answer, e.g. `J1;10.90;...;J6;-183.40;;****,****;20;30.28;00000000`."""
    axes, t = _split_axes(payload, ("J1", "J2", "J3", "J4", "J5", "J6"), "JPOSF")
    return JointsReport(axes, t.flag1, t.flag2, t.override, t.tool_speed,  # type: ignore[arg-type]
                        t.plus_limits, t.minus_limits)


@dataclass(frozen=True)
class AlarmReport:
    """ERROR: `no` is None when no alarm is pending; `level` as the controller wrote it."""

    no: int | None
    level: str | None

    @property
    def pending(self) -> bool:
        return self.no is not None


def parse_alarm(payload: str) -> AlarmReport:
    """The payload of an ERROR answer: empty (or 0) when none, else `<no.>;<level>`."""
    number_text, _, level = payload.partition(";")
    number = _optional_int(number_text, "alarm number", payload)
    if not number:
        return AlarmReport(None, None)
    return AlarmReport(number, level.strip() or None)


@dataclass(frozen=True)
class ErrorMessage:
    """ERRORMES<no.>: the controller's text for an error number."""

    no: int
    text: str


def parse_error_message(no: int, payload: str) -> ErrorMessage:
    return ErrorMessage(no, payload.strip())
