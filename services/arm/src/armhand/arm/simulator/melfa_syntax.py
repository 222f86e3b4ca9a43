"""The simulator's own reading of R-protocol lines and the MELFA BASIC subset sent through EXEC.

Written independently of `armhand.arm.protocol` on purpose: if the driver's encoder had a
bug, a simulator sharing its code would accept the same wrong bytes. This parser is strict
where the controller is (one robot, known words, six numbers per literal, FL1 0..7,
plain decimals without exponents, names of at most 8 characters) so such bugs surface.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = [
    "ArcStatement", "Assignment", "Expression", "FrameStatement", "Literal", "MelfaSyntaxError",
    "MoveStatement", "Name", "Product", "Request", "SpeedStatement",
    "Statement", "parse_expression", "parse_request", "parse_statement",
]

MAX_NAME_LENGTH = 8
MAX_LINE_BYTES = 255


class MelfaSyntaxError(ValueError):
    """The line or statement is not one the simulated controller understands (-> QeR6010)."""


@dataclass(frozen=True)
class Request:
    """One line from the PC: `<robot>;<slot>;<word><argument>`."""

    robot: int
    slot: int
    word: str  # CNTLON, EXEC, ERRORMES, ...
    argument: str  # the statement after EXEC, the number after ERRORMES, else ""


_WORDS = ("CNTLON", "CNTLOFF", "SRVON", "SRVOFF", "STOP", "RSTALRM", "DSTATE", "STATE",
          "PPOSF", "JPOSF", "ERRORMES", "ERROR", "EXEC")  # ERRORMES before ERROR: prefix match
_WORDS_WITH_ARGUMENT = ("EXEC", "ERRORMES")


def parse_request(line: str) -> Request:
    """Split a received line (without its CR) into robot, slot and command."""
    if len(line) + 1 > MAX_LINE_BYTES:
        raise MelfaSyntaxError(f"line of {len(line) + 1} bytes exceeds {MAX_LINE_BYTES}")
    parts = line.split(";", 2)
    # isdigit alone accepts '²' (latin-1 0xB2), which int() then refuses with a bare ValueError.
    if len(parts) != 3 or not _is_decimal(parts[0]) or not _is_decimal(parts[1]):
        raise MelfaSyntaxError(f"not '<robot>;<slot>;<command>': {line!r}")
    robot, slot, command = int(parts[0]), int(parts[1]), parts[2]
    if robot != 1:
        raise MelfaSyntaxError(f"no robot {robot} on this controller")
    upper = command.upper()
    for word in _WORDS:
        if upper.startswith(word):
            argument = command[len(word):]
            if argument and word not in _WORDS_WITH_ARGUMENT:
                raise MelfaSyntaxError(f"{word} takes no argument: {command!r}")
            return Request(robot, slot, word, argument)
    raise MelfaSyntaxError(f"unknown command {command!r}")


# -- expressions ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Name:
    """A variable: P1, J3, P_CURR, P_NTOOL, ..."""

    text: str


@dataclass(frozen=True)
class Literal:
    """`(v1,...,v6)` with optional `(FL1,FL2)`: a pose or joint values, as the context decides."""

    values: tuple[float, ...]
    flag1: int | None
    flag2: int | None


@dataclass(frozen=True)
class Product:
    """`Pa*Pb`: Pb expressed in the frame of Pa."""

    left: Expression
    right: Expression


Expression = Name | Literal | Product

_NUMBER_RE = re.compile(r"[-+]?(\d+(\.\d*)?|\.\d+)")
_NAME_RE = re.compile(r"[A-Z][A-Z0-9_]*")
_LITERAL_RE = re.compile(r"\(([^()]*)\)(?:\(([^()]*)\))?")
_AROUND_PUNCTUATION_RE = re.compile(r"\s*([*,()])\s*")


def _is_decimal(text: str) -> bool:
    """Plain ASCII digits only (str.isdigit also takes superscripts, which int() refuses)."""
    return text.isascii() and text.isdigit()


def _number(text: str) -> float:
    text = text.strip()
    if not _NUMBER_RE.fullmatch(text):
        raise MelfaSyntaxError(f"not a number: {text!r}")
    return float(text)


def _name(text: str) -> Name:
    if not _NAME_RE.fullmatch(text) or len(text) > MAX_NAME_LENGTH or len(text) < 2:
        raise MelfaSyntaxError(f"not a variable name: {text!r}")
    return Name(text)


def _literal(numbers_text: str, flags_text: str | None) -> Literal:
    values = tuple(_number(part) for part in numbers_text.split(","))
    if len(values) != 6:
        raise MelfaSyntaxError(f"a literal needs 6 numbers, got {len(values)}: ({numbers_text})")
    if flags_text is None:
        return Literal(values, None, None)
    flags = flags_text.split(",")
    if len(flags) != 2 or not all(_is_decimal(f.strip()) for f in flags):
        raise MelfaSyntaxError(f"flags must be (FL1,FL2) integers: ({flags_text})")
    flag1, flag2 = int(flags[0]), int(flags[1])
    if not 0 <= flag1 <= 7:
        raise MelfaSyntaxError(f"FL1 must be 0..7, got {flag1}")
    return Literal(values, flag1, flag2)


def _term(text: str) -> Expression:
    if text.startswith("("):
        match = _LITERAL_RE.fullmatch(text)
        if not match:
            raise MelfaSyntaxError(f"malformed literal: {text!r}")
        return _literal(match.group(1), match.group(2))
    return _name(text)


def parse_expression(text: str) -> Expression:
    """A name, a literal, or a product of two of them."""
    text = _AROUND_PUNCTUATION_RE.sub(r"\1", text.strip())
    if any(char.isspace() for char in text):  # "P1 X" is not the name "P1X"
        raise MelfaSyntaxError(f"unexpected blank in {text!r}")
    if not text:
        raise MelfaSyntaxError("missing operand")
    depth = 0
    for index, char in enumerate(text):
        depth += {"(": 1, ")": -1}.get(char, 0)
        if char == "*" and depth == 0:
            left, right = text[:index], text[index + 1:]
            if "*" in right:
                raise MelfaSyntaxError(f"only one product per expression: {text!r}")
            return Product(_term(left), _term(right))
    return _term(text)


def _split_top_level(text: str) -> list[str]:
    parts, depth, start = [], 0, 0
    for index, char in enumerate(text):
        depth += {"(": 1, ")": -1}.get(char, 0)
        if char == "," and depth == 0:
            parts.append(text[start:index])
            start = index + 1
    parts.append(text[start:])
    return parts


# -- statements -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Assignment:
    """`P1=...` or `J1=...`."""

    target: Name
    value: Expression


@dataclass(frozen=True)
class MoveStatement:
    """MOV (joint interpolation) or MVS (straight line) to one target."""

    kind: str  # "MOV" | "MVS"
    target: Expression


@dataclass(frozen=True)
class ArcStatement:
    kind: str  # "MVR" | "MVR2" | "MVR3" | "MVC"
    points: tuple[Expression, Expression, Expression]


@dataclass(frozen=True)
class SpeedStatement:
    kind: str  # "SPD" | "OVRD" | "JOVRD" | "ACCEL"
    values: tuple[float, ...]


@dataclass(frozen=True)
class FrameStatement:
    kind: str  # "BASE" | "TOOL"
    frame: Expression


Statement = Assignment | MoveStatement | ArcStatement | SpeedStatement | FrameStatement

_KEYWORD_RE = re.compile(r"(MOV|MVS|MVR2|MVR3|MVR|MVC|SPD|OVRD|JOVRD|ACCEL|BASE|TOOL)(?:\s+(.*))?")
_ASSIGNMENT_RE = re.compile(r"([A-Z][A-Z0-9_]*)\s*=\s*(.+)")


def parse_statement(text: str) -> Statement:
    """One MELFA BASIC statement of the subset the simulator runs."""
    source = text.strip().upper()
    keyword = _KEYWORD_RE.fullmatch(source)
    if keyword:
        return _keyword_statement(keyword.group(1), (keyword.group(2) or "").strip(), source)
    assignment = _ASSIGNMENT_RE.fullmatch(source)
    if assignment:
        target = _name(assignment.group(1))
        if target.text[0] not in "PJ":
            raise MelfaSyntaxError(f"only P and J variables can be assigned here: {target.text}")
        return Assignment(target, parse_expression(assignment.group(2)))
    raise MelfaSyntaxError(f"statement not understood: {text!r}")


def _keyword_statement(word: str, rest: str, source: str) -> Statement:
    if word in ("MOV", "MVS", "BASE", "TOOL"):
        if not rest or len(_split_top_level(rest)) != 1:
            raise MelfaSyntaxError(f"{word} takes exactly one position: {source!r}")
        expression = parse_expression(rest)
        if word in ("BASE", "TOOL"):
            return FrameStatement(word, expression)
        return MoveStatement(word, expression)
    if word in ("MVR", "MVR2", "MVR3", "MVC"):
        parts = _split_top_level(rest)
        if len(parts) != 3:
            raise MelfaSyntaxError(f"{word} takes three positions: {source!r}")
        return ArcStatement(word, tuple(parse_expression(p) for p in parts))  # type: ignore[arg-type]
    if word == "ACCEL" and not rest:
        return SpeedStatement(word, (100.0, 100.0))
    values = tuple(_number(part) for part in rest.split(",")) if rest else ()
    allowed = (1, 2) if word == "ACCEL" else (1,)
    if len(values) not in allowed:
        raise MelfaSyntaxError(f"{word} takes {' or '.join(map(str, allowed))} number(s): {source!r}")
    return SpeedStatement(word, values)
