"""What is behind a serial port: an SSC-32, a CR1, or neither.

Only queries go out: `VER` for the SSC-32 (answered with its version string) and `1;1;DSTATE`
for the CR1 (its state; the R-protocol commands the lab uses report no firmware version). At a
wrong speed or framing a device sees garbage, which neither acts on: the SSC-32 ignores what
it cannot parse, the CR1 refuses it with an error answer.

The order saves time on the usual wiring: the SSC-32's factory speed first, then the CR1's
9600 8E2, then the SSC-32's other jumper settings. A speed the port's own settings name (the
device servers' `--config`) goes first. A CR1 answers even a `VER` it does not understand
(`QeR6010`), which sends the probe straight to the R-protocol query."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

from armhand.client.doctor.raw_port import PortError, RawPort
from armhand.runtime.serial_link import LineFraming

__all__ = ["Attempt", "PortIdentity", "attempts_for", "classify", "describe_dstate", "probe"]

Device = Literal["ssc32", "cr1"]

SSC32_BAUDS = (115200, 38400, 9600, 2400)  # the board's jumper settings
CR1_FRAMING = LineFraming.parse(9600, "8E2")  # the controller's factory setting
SSC32_QUERY = b"VER\r"
CR1_QUERY = b"1;1;DSTATE\r"
# The device servers' own answer margins (hand: version 0.3 s, arm: 0.5 s) plus the wire time
# of the query and the longest answer expected.
_SSC32_MARGIN_S, _SSC32_LONGEST = 0.3, 40
_CR1_MARGIN_S, _CR1_LONGEST = 0.5, 64
_QUIET_S, _QUIET_LIMIT_S = 0.05, 0.3

_R_ANSWER = re.compile(rb"^Q([oO][kK]|[eE][rR])")
_DSTATE = re.compile(r"^([0-9A-Fa-f]{2})([0-9A-Fa-f]{2})(\d+)")
_RUN_SERVO_ON, _RUN_MOVING, _RUN_OPERATION_ENABLED = 0x20, 0x40, 0x80
_STOP_EMERGENCY = 0x01


@dataclass(frozen=True)
class Attempt:
    device: Device
    framing: LineFraming

    @property
    def query(self) -> bytes:
        return SSC32_QUERY if self.device == "ssc32" else CR1_QUERY

    def timeout_s(self) -> float:
        if self.device == "ssc32":
            return _SSC32_MARGIN_S + self.framing.wire_time_s(len(SSC32_QUERY) + _SSC32_LONGEST)
        return _CR1_MARGIN_S + self.framing.wire_time_s(len(CR1_QUERY) + _CR1_LONGEST)

    def label(self) -> str:
        return f"{self.query.decode().strip()} at {self.framing}"


@dataclass
class PortIdentity:
    """What one port turned out to be. `device` None: nothing recognisable answered."""

    device: Device | None = None
    framing: str | None = None
    version: str | None = None
    answer: str | None = None
    state: str | None = None
    # Each query sent, at which framing, and what came back ("" for silence).
    tried: list[dict[str, str]] = field(default_factory=list)


def attempts_for(ssc32_baud: int | None = None, cr1_framing: LineFraming | None = None) -> list[Attempt]:
    """The probe order, with a configured speed (the port's [hand] baud or [arm] baud and
    framing) first."""
    order = [Attempt("ssc32", LineFraming(SSC32_BAUDS[0])), Attempt("cr1", CR1_FRAMING),
             *(Attempt("ssc32", LineFraming(b)) for b in SSC32_BAUDS[1:])]
    first = []
    if cr1_framing is not None:
        first.append(Attempt("cr1", cr1_framing))
    if ssc32_baud is not None:
        first.append(Attempt("ssc32", LineFraming(ssc32_baud)))
    return [*first, *(a for a in order if a not in first)]


def classify(raw: bytes) -> tuple[Device | None, str]:
    """(device, text) for an answer: "cr1" for an R-protocol answer (QoK/Qok/QeR/Qer), "ssc32"
    for a version string naming the SSC-32, None otherwise (text says what it was)."""
    body = raw.rstrip(b"\r\n")
    if not raw:
        return None, ""
    if _R_ANSWER.match(body):
        return "cr1", body.decode("ascii", errors="replace")
    printable = raw.endswith(b"\r") and body and all(32 <= b < 127 for b in body)
    if printable and b"SSC" in body.upper():
        return "ssc32", body.decode("ascii")
    if printable:
        return None, f"text {body.decode('ascii')!r}"
    return None, f"{len(raw)} unreadable bytes"


def describe_dstate(answer: str) -> str:
    """A DSTATE answer (`QoKA1060;1;0`) in words: servo, operation right, motion, stops, alarm."""
    if answer[:3] in ("QeR", "Qer"):
        return f"refused DSTATE with error {answer[3:7]}"
    match = _DSTATE.match(answer[3:])
    if match is None:
        return f"answered {answer!r}"
    run, stop, error = int(match.group(1), 16), int(match.group(2), 16), int(match.group(3))
    words = [
        "servo on" if run & _RUN_SERVO_ON else "servo off",
        "operation right (CNTL) on" if run & _RUN_OPERATION_ENABLED else "operation right (CNTL) off",
        "moving" if run & _RUN_MOVING else "standing still",
    ]
    if stop & _STOP_EMERGENCY:
        words.append("EMERGENCY STOP pressed")
    if error or answer[:3] == "Qok":
        words.append(f"alarm {error} pending" if error else "an alarm pending")
    else:
        words.append("no alarm")
    return ", ".join(words)


async def probe(path: str, attempts: list[Attempt]) -> PortIdentity:
    """Try `attempts` in turn until a device answers; PortError if the port cannot be used."""
    identity = PortIdentity()
    port = RawPort.open(path)
    try:
        queue = list(attempts)
        while queue:
            attempt = queue.pop(0)
            port.configure(attempt.framing)
            await port.settle(_QUIET_S, _QUIET_LIMIT_S)
            raw = await port.exchange(attempt.query, attempt.timeout_s())
            device, text = classify(raw)
            identity.tried.append({"sent": attempt.label(), "answer": text})
            if device == attempt.device:
                identity.device, identity.framing, identity.answer = device, str(attempt.framing), text
                if device == "ssc32":
                    identity.version = text
                else:
                    identity.state = describe_dstate(text)
                return identity
            if device == "cr1":  # an R-protocol answer to VER: ask the CR1 properly next
                queue = [a for a in queue if a.device == "cr1"] or [Attempt("cr1", CR1_FRAMING)]
        return identity
    except PortError:
        raise
    except OSError as error:
        raise PortError(error.errno, f"{path}: {error.strerror}") from None
    finally:
        port.close()
