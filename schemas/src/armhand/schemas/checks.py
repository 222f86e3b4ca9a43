"""Value checks the decoder cannot express: finite numbers, vector-or-matrix targets,
variable names. Each raises ValueError with a sentence naming the field and saying what
would be accepted; msgspec turns it into a ValidationError carrying the field's path."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from typing import Any

# MELFA BASIC variable names the toolbox used: P1, P_CURR, PTARGET9, J0, J_CURR ...
POSITION_NAME = re.compile(r"^P[A-Z0-9_]{0,15}$")
JOINT_NAME = re.compile(r"^J[A-Z0-9_]{0,15}$")
POSITION_TARGET = re.compile(r"^P[A-Z0-9_]{0,15}(\*P[A-Z0-9_]{0,15})?$")

RESERVED_POSITIONS = {"P_CURR", "P_NTOOL", "P_NBASE"}


# No length (mm) or angle (deg) of this cell comes near it; beyond it the kinematics would
# only overflow into inf/NaN answers (found by the hostile-input suite with 1e308).
MAX_MAGNITUDE = 1e6


def finite(name: str, values: Iterable[Any], allow_none: bool = False) -> None:
    """Refuse NaN and infinity (and None unless allowed) anywhere in a nested list, and
    magnitudes beyond MAX_MAGNITUDE."""
    for index, value in _walk(values):
        if value is None:
            if not allow_none:
                raise ValueError(f"{name}{index} is missing; a finite number is required")
        elif isinstance(value, float) and not math.isfinite(value):
            if not (allow_none and math.isnan(value)):
                raise ValueError(f"{name}{index} is {value}; a finite number is required")
        elif isinstance(value, int | float) and abs(value) > MAX_MAGNITUDE:
            raise ValueError(f"{name}{index} is {value:g}; numbers up to ±{MAX_MAGNITUDE:g} (mm, degrees) are accepted")


def _walk(values: Any, prefix: str = "") -> Iterable[tuple[str, Any]]:
    if isinstance(values, list | tuple):
        for i, v in enumerate(values):
            yield from _walk(v, f"{prefix}[{i}]")
    else:
        yield prefix, values


def shape_of(value: Any) -> tuple[int, ...]:
    """Shape of a rectangular nested list; raises ValueError for ragged ones."""
    if not isinstance(value, list):
        return ()
    if not value:
        return (0,)
    inner = {shape_of(v) for v in value}
    if len(inner) != 1:
        raise ValueError("ragged nested list")
    return (len(value), *inner.pop())


def is_pose(value: Any) -> bool:
    try:
        return shape_of(value) in {(6,), (4, 4)}
    except ValueError:
        return False


def pose(name: str, value: Any) -> None:
    """A MELFA vector [x,y,z,a,b,c] or a 4x4 homogeneous transform, finite."""
    try:
        shape = shape_of(value)
    except ValueError:
        shape = None
    if shape not in {(6,), (4, 4)}:
        raise ValueError(
            f"{name} has shape {shape if shape else 'ragged'}; "
            "a MELFA vector [x,y,z,a,b,c] (mm, deg) or a 4x4 matrix (list of 4 rows) is accepted"
        )
    finite(name, value)
    if shape == (4, 4):
        homogeneous(name, value)


def homogeneous(name: str, m: Sequence[Sequence[float]]) -> None:
    """A 4x4 whose bottom row is exactly [0,0,0,1] and whose rotation is orthonormal, det +1.

    Exact, as the kinematics library (transforms.as_transform) requires: a tolerance here
    let 1.0000000001 through to a ValueError in the service (an `internal` refusal)."""
    if any(a != b for a, b in zip(m[3], (0.0, 0.0, 0.0, 1.0), strict=True)):
        raise ValueError(f"{name} bottom row is {list(m[3])}; a homogeneous transform needs [0, 0, 0, 1]")
    r = [row[:3] for row in m[:3]]
    for i in range(3):
        for j in range(3):
            dot = sum(r[k][i] * r[k][j] for k in range(3))
            if abs(dot - (1.0 if i == j else 0.0)) > 1e-4:
                raise ValueError(f"{name} rotation part is not orthonormal; a rotation matrix is required")
    det = (
        r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
    )
    if det < 0:
        raise ValueError(f"{name} rotation part is a reflection (det < 0); a proper rotation is required")


def position_target(name: str, value: Any, allow_names: bool = True) -> None:
    """A variable expression ('P1', 'P1*P3', 'P_CURR'), a MELFA vector or a 4x4."""
    if isinstance(value, str):
        if not allow_names:
            raise ValueError(f"{name} is a name; a MELFA vector or a 4x4 matrix is required here")
        if not POSITION_TARGET.match(value):
            raise ValueError(
                f"{name} {value!r} is not a position variable; names start with P "
                "(upper case letters, digits, _; e.g. 'P1', 'P1*P3', 'P_CURR')"
            )
        return
    pose(name, value)


def joint_target(name: str, value: Any) -> None:
    """A joint variable name ('J1', 'J_CURR') or 6 finite joint angles."""
    if isinstance(value, str):
        if not JOINT_NAME.match(value):
            raise ValueError(f"{name} {value!r} is not a joint variable; names start with J (e.g. 'J1', 'J_CURR')")
        return
    if shape_of_safe(value) != (6,):
        raise ValueError(f"{name} must be 6 joint angles in degrees or a J variable name")
    finite(name, value)


def shape_of_safe(value: Any) -> tuple[int, ...] | None:
    try:
        return shape_of(value)
    except ValueError:
        return None


def batch_of(name: str, value: Any, item_shapes: set[tuple[int, ...]]) -> tuple[tuple[int, ...], bool]:
    """Accept one item of an allowed shape or a non-empty list of them.

    Returns (item shape, batched)."""
    shape = shape_of_safe(value)
    if shape is None:
        raise ValueError(f"{name} is a ragged list; every item must have the same shape")
    if shape in item_shapes:
        finite(name, value)
        return shape, False
    if len(shape) >= 2 and shape[1:] in item_shapes and shape[0] > 0:
        finite(name, value)
        return shape[1:], True
    wanted = " or ".join("x".join(map(str, s)) for s in sorted(item_shapes))
    raise ValueError(
        f"{name} has shape {'x'.join(map(str, shape)) or 'scalar'}; {wanted}, or a list of them, is accepted"
    )
