"""How `armhand echo` shows a decoded message: one field of it, arrays hidden or cut short,
and the readable block a terminal gets (YAML-like, as `ros2 topic echo` prints)."""

from __future__ import annotations

import math
from typing import Any

_MISSING = object()


class NoField(LookupError):
    """The message has no such field; str(self) says which fields it has."""


def pick_field(value: Any, path: str) -> Any:
    """`value`'s field at dotted `path` (`q`, `alarm.no`, `q.0.1`: list items by index)."""
    current = value
    walked: list[str] = []
    for name in path.split("."):
        found = _MISSING
        if isinstance(current, dict):
            found = current.get(name, _MISSING)
            if found is _MISSING and name.isdigit():  # msgpack maps may have int keys (pulse widths by channel)
                found = current.get(int(name), _MISSING)
        elif isinstance(current, list) and name.lstrip("-").isdigit() and -len(current) <= int(name) < len(current):
            found = current[int(name)]
        if found is _MISSING:
            raise NoField(_no_field(".".join([*walked, name]), current))
        walked.append(name)
        current = found
    return current


def _no_field(path: str, where: Any) -> str:
    if isinstance(where, dict):
        return f"no field {path!r} (fields there: {', '.join(map(str, where)) or 'none'})"
    if isinstance(where, list):
        return f"no field {path!r} (an array of {len(where)} there: give an index 0..{len(where) - 1})"
    return f"no field {path!r} (the value there is a {type(where).__name__}, it has no fields)"


def hide_arrays(value: Any) -> Any:
    """Every array replaced by a note of its length (ros2's --no-arr)."""
    if isinstance(value, dict):
        return {k: hide_arrays(v) for k, v in value.items()}
    if isinstance(value, list):
        return f"<array of {len(value)}>"
    return value


def truncate(value: Any, length: int) -> Any:
    """Arrays, strings and bytes longer than `length` cut to it, saying how much was left out."""
    if isinstance(value, dict):
        return {k: truncate(v, length) for k, v in value.items()}
    if isinstance(value, list):
        kept = [truncate(v, length) for v in value[:length]]
        return [*kept, f"... {len(value) - length} more"] if len(value) > length else kept
    if isinstance(value, str) and len(value) > length:
        return value[:length] + f"... ({len(value) - length} more characters)"
    if isinstance(value, bytes | bytearray) and len(value) > length:
        return bytes(value[:length]) + b"..."
    return value


def scalar(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        # Six significant digits read well for joints and poses; stamps (UNIX s) keep their ms.
        return f"{value:.3f}" if abs(value) >= 1e6 and math.isfinite(value) else f"{value:.6g}"
    if isinstance(value, bytes | bytearray):
        return f"<{len(value)} bytes: {bytes(value[:16]).hex(' ')}{' ...' if len(value) > 16 else ''}>"
    if isinstance(value, str):
        return repr(value) if (not value or value != value.strip() or ":" in value or "\n" in value) else value
    return str(value)


def _inline(value: Any) -> str | None:
    """`value` on one line when it is a scalar or an array of scalars, else None."""
    if isinstance(value, list):
        if all(not isinstance(v, dict | list) for v in value):
            return "[" + ", ".join(scalar(v) for v in value) + "]"
        return None
    if isinstance(value, dict):
        return "{}" if not value else None
    return scalar(value)


def pretty(value: Any, indent: str = "") -> list[str]:
    """The YAML-like lines of `value`: `name: value`, nested maps indented, matrices a row a line."""
    one_line = _inline(value)
    if one_line is not None:
        return [indent + one_line]
    lines: list[str] = []
    if isinstance(value, dict):
        for name, item in value.items():
            inline = _inline(item)
            if inline is not None:
                lines.append(f"{indent}{name}: {inline}")
            else:
                lines.append(f"{indent}{name}:")
                lines.extend(pretty(item, indent + "  "))
        return lines
    for item in value:  # a list holding maps or arrays
        inner = pretty(item, indent + "  ")
        lines.append(f"{indent}- {inner[0].lstrip()}")
        lines.extend(inner[1:])
    return lines
