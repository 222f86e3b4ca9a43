"""The lexical rules of what we send: variable names, numbers, literals, the line frame.

Every function here either returns the exact text the lab's toolbox sent or raises
`LocalProtocolError`; none of them touches a port.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Iterable

from armhand.arm.protocol.errors import LocalProtocolError

__all__ = [
    "FLAG1_RANGE",
    "MAX_LINE_BYTES",
    "MAX_NAME_LENGTH",
    "ROBOT_NUMBER",
    "TERMINATOR",
    "check_assignable_name",
    "check_flag1",
    "check_joint_name",
    "check_position_expression",
    "check_position_name",
    "check_vector",
    "format_checked_vector",
    "format_flags",
    "format_number",
    "format_parameter",
    "format_vector",
    "frame_line",
]

TERMINATOR = b"\r"
ROBOT_NUMBER = 1
# The controller takes messages up to 255 bytes. We count the CR too, to stay on the safe side
# of the controller's receive buffer whichever way it counts.
MAX_LINE_BYTES = 255
# MELFA BASIC IV variable names are at most 8 characters, the first one giving the type.
MAX_NAME_LENGTH = 8
FLAG1_RANGE = range(8)

_NAME = rf"[A-Z][A-Z0-9_]{{1,{MAX_NAME_LENGTH - 1}}}"
_NAME_RE = re.compile(_NAME)
_PRODUCT_RE = re.compile(rf"({_NAME})\*({_NAME})")


def _normalised_name(name: object, what: str) -> str:
    if not isinstance(name, str):
        raise LocalProtocolError(f"{what} must be a string such as 'P1', got {name!r}")
    text = name.strip().upper()  # MELFA BASIC is case-insensitive; we always send upper case
    if not _NAME_RE.fullmatch(text):
        raise LocalProtocolError(
            f"{what} {name!r} is not a MELFA variable name (a letter, then 1 to "
            f"{MAX_NAME_LENGTH - 1} letters, digits or '_')")
    return text


def check_position_name(name: object, what: str = "position variable") -> str:
    """`'p1'` -> `'P1'`; anything not naming a position (P...) variable is refused."""
    text = _normalised_name(name, what)
    if text[0] != "P":
        raise LocalProtocolError(f"{what} {name!r} must start with P (position variables are P...)")
    return text


def check_joint_name(name: object, what: str = "joint variable") -> str:
    """`'j1'` -> `'J1'`; anything not naming a joint (J...) variable is refused."""
    text = _normalised_name(name, what)
    if text[0] != "J":
        raise LocalProtocolError(f"{what} {name!r} must start with J (joint variables are J...)")
    return text


def check_assignable_name(name: str, what: str) -> str:
    """System variables (`P_CURR`, `P_NTOOL`, `J_CURR`, ...) are read-only on the controller."""
    if name[1] == "_":
        raise LocalProtocolError(f"{what} {name} is a read-only system variable; pick another name")
    return name


def check_position_expression(expression: object, what: str = "target") -> str:
    """`'P1'` or `'P1*P3'` (Pb relative to Pa), each a position variable; normalised."""
    if not isinstance(expression, str):
        raise LocalProtocolError(f"{what} must be a string such as 'P1' or 'P1*P3', got {expression!r}")
    text = expression.replace(" ", "").upper()
    product = _PRODUCT_RE.fullmatch(text)
    if product:
        left = check_position_name(product.group(1), f"{what} factor")
        right = check_position_name(product.group(2), f"{what} factor")
        return f"{left}*{right}"
    if "*" in text:
        raise LocalProtocolError(f"{what} {expression!r}: a product is exactly two position variables, 'Pa*Pb'")
    return check_position_name(text, what)


def check_flag1(flag1: object) -> int:
    """The posture flag FL1: an integer 0..7 (bit 2 Right/Left, bit 1 Above/Below,
    bit 0 Non-flip/Flip)."""
    if isinstance(flag1, bool):
        raise LocalProtocolError(f"FL1 must be an integer 0..7, got {flag1!r}")
    try:
        value = operator.index(flag1)  # type: ignore[arg-type]
    except TypeError:
        raise LocalProtocolError(f"FL1 must be an integer 0..7, got {flag1!r}") from None
    if value not in FLAG1_RANGE:
        raise LocalProtocolError(f"FL1 must be 0..7, got {value}")
    return value


def _finite(value: object, what: str) -> float:
    # Text that happens to parse as a number is refused too: it is a caller's mix-up.
    if isinstance(value, (bool, str, bytes)):
        raise LocalProtocolError(f"{what} must be a number, got {value!r}")
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise LocalProtocolError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise LocalProtocolError(f"{what} must be finite, got {number}")
    return number


def format_number(value: object, what: str = "number") -> str:
    """Three decimals, as the toolbox sent them: `300` -> `'300.000'`."""
    return _three_decimals(_finite(value, what))


def _three_decimals(number: float) -> str:
    text = f"{number:.3f}"
    # "-0.000" would be read fine, but it makes logs and comparisons lie about the sign.
    return "0.000" if text == "-0.000" else text


def format_parameter(value: object, what: str, low: float, high: float) -> str:
    """A speed-like parameter checked against [low, high]: integers plain (`400`), else 3 decimals."""
    number = _finite(value, what)
    if not low <= number <= high:
        raise LocalProtocolError(f"{what} must be within {low:g}..{high:g}, got {number:g}")
    if number.is_integer():
        return str(int(number))
    return format_number(number, what)


def check_vector(values: Iterable[object], what: str, length: int = 6) -> tuple[float, ...]:
    """`length` finite numbers, as floats; refused naming the first bad element."""
    try:
        items = tuple(values)  # type: ignore[arg-type]
    except TypeError:
        raise LocalProtocolError(f"{what} must be {length} numbers, got {values!r}") from None
    if len(items) != length:
        raise LocalProtocolError(f"{what} must be {length} numbers, got {len(items)}")
    # Every move passes here: plain floats (not bool, not text) that are finite need no more checks.
    if set(map(type, items)) == _PLAIN_FLOAT and all(map(math.isfinite, items)):
        return items  # type: ignore[return-value]
    return tuple(_finite(v, f"{what}[{i}]") for i, v in enumerate(items))


_PLAIN_FLOAT = {float}


def format_vector(values: Iterable[object], what: str, length: int = 6) -> str:
    """`(x,y,z,a,b,c)` with three decimals each."""
    return format_checked_vector(check_vector(values, what, length))


def format_checked_vector(numbers: tuple[float, ...]) -> str:
    """`format_vector` of numbers check_vector already passed."""
    return "(" + ",".join(map(_three_decimals, numbers)) + ")"


def format_flags(flag1: int) -> str:
    """`(FL1,FL2)`; FL2 (multi-turn) is always 0 on the RV-2A."""
    return f"({check_flag1(flag1)},0)"


def frame_line(body: str, slot: int, robot: int = ROBOT_NUMBER) -> bytes:
    """`<robot>;<slot>;<body>` CR as ASCII; refused when over 255 bytes or not plain ASCII."""
    line = f"{robot};{slot};{body}"
    try:
        data = line.encode("ascii") + TERMINATOR
    except UnicodeEncodeError:
        raise LocalProtocolError(f"the controller takes ASCII only: {line!r}") from None
    if b"\r" in data[:-1] or b"\n" in data:
        raise LocalProtocolError(f"a line must not contain CR or LF: {line!r}")
    if len(data) > MAX_LINE_BYTES:
        raise LocalProtocolError(
            f"the line is {len(data)} bytes with its CR; the controller takes at most {MAX_LINE_BYTES}")
    return data
