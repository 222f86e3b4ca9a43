"""The arm's own motion timing, and the TOML overlay that carries a calibration of it.

A move's settings (SPD, OVRD, JOVRD, ACCEL: ``MotionParams``) say how fast it is asked to
go; how fast the arm then goes belongs to the arm and its controller: each joint's top speed,
the ramp times that ACCEL's percentages scale, and the settling after the commanded profile
ends before DSTATE's RUN bit clears (the servo's in-position check). The manual's numbers are
the nominal values; `armhand calibrate arm-timing` fits them on a real arm and writes an
overlay, which the arm server, the kinematics service and the coordinator load:

    # Motion timing of the lab's RV-2A ...
    [timing]
    joint_speed = [150.0, 150.0, 180.0, 240.0, 180.0, 330.0]   # deg/s at JOVRD 100, OVRD 100
    accel_s = 0.2      # standstill to full speed at ACCEL 100 (ACCEL a: accel_s * 100 / a)
    decel_s = 0.2      # full speed to standstill at ACCEL 100
    settle_s = 0.0     # commanded profile's end -> RUN bit clear

Keys left out keep their nominal values; other tables (the calibration's record) are ignored.
The timing travels with the arm object (`timed_arm`), so everything that plans with that arm
uses it; an arm without one (a plain ``RV2A``) has the nominal timing of its description.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from os import PathLike
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..arm import RV2A, default_rv2a
from ..arm_description import ArmDescription
from .params import MotionParams

__all__ = ["NOMINAL_RAMP_S", "MotionTiming", "TimedRV2A", "load_timing", "timed_arm", "timing_of"]

# ACCEL 100 % means 0.2 s from standstill to full speed (the manual's number).
NOMINAL_RAMP_S = 0.2
_KEYS = ("joint_speed", "accel_s", "decel_s", "settle_s")


@dataclass(frozen=True)
class MotionTiming:
    """The arm's timing constants (seconds, deg/s); see the module docstring."""

    joint_speed: tuple[float, ...]
    accel_s: float = NOMINAL_RAMP_S
    decel_s: float = NOMINAL_RAMP_S
    settle_s: float = 0.0
    source: str = "nominal"

    def __post_init__(self) -> None:
        speeds = tuple(float(v) for v in self.joint_speed)
        object.__setattr__(self, "joint_speed", speeds)
        if len(speeds) != 6 or not all(math.isfinite(v) and v > 0 for v in speeds):
            raise ValueError(f"joint_speed must be 6 positive deg/s values, got {list(speeds)}")
        # Every joint move scales these: one array, made once (not a field: eq and repr skip it).
        array = np.array(speeds, dtype=np.float64)
        array.setflags(write=False)
        object.__setattr__(self, "_speeds", array)
        for name in ("accel_s", "decel_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value <= 10):
                raise ValueError(f"{name} must be in (0, 10] s, got {value}")
        if not (math.isfinite(self.settle_s) and 0 <= self.settle_s <= 5):
            raise ValueError(f"settle_s must be in [0, 5] s, got {self.settle_s}")

    @classmethod
    def nominal(cls, description: ArmDescription | None = None) -> MotionTiming:
        """The manual's timing: the description's joint speeds, 0.2 s ramps, no settling."""
        description = description if description is not None else default_rv2a().description
        return cls(tuple(float(v) for v in description.max_speed), source=f"nominal ({description.source})")

    def ramp_times(self, params: MotionParams) -> tuple[float, float]:
        """Seconds to full speed and back to standstill under the move's ACCEL."""
        return self.accel_s * 100.0 / params.acc, self.decel_s * 100.0 / params.dec

    def joint_speeds(self, params: MotionParams) -> NDArray[np.float64]:
        """Per-joint speed limits of a joint move, deg/s: top speed x JOVRD% x OVRD%."""
        return self._speeds * (params.jovrd / 100.0) * (params.ovrd / 100.0)  # type: ignore[attr-defined]

    def values(self) -> dict[str, Any]:
        """The overlay's [timing] table."""
        return {"joint_speed": list(self.joint_speed), "accel_s": self.accel_s, "decel_s": self.decel_s,
                "settle_s": self.settle_s}

    def with_values(self, values: dict[str, Any], source: str | None = None) -> MotionTiming:
        """This timing with the overlay keys in ``values`` replaced (ValueError on others)."""
        unknown = sorted(set(values) - set(_KEYS))
        if unknown:
            raise ValueError(f"unknown timing key(s) {unknown}; expected some of {list(_KEYS)}")
        changes: dict[str, Any] = {}
        for key, value in values.items():
            if key == "joint_speed":
                if not isinstance(value, list | tuple) or not all(isinstance(v, int | float) for v in value):
                    raise ValueError(f"joint_speed must be a list of 6 numbers (deg/s), got {value!r}")
                changes[key] = tuple(float(v) for v in value)
            elif isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{key} must be a number of seconds, got {value!r}")
            else:
                changes[key] = float(value)
        return replace(self, **changes, source=source if source is not None else self.source)

    def to_toml(self, header: str = "", record: dict[str, Any] | None = None) -> str:
        """The overlay file's text: ``header`` as comment lines, [timing], then ``record``
        (plain keys with numbers, strings or lists) as the [calibration] table."""
        lines = [f"# {line}".rstrip() for line in header.splitlines()]
        lines += [
            "[timing]",
            f"joint_speed = [{', '.join(_number(v) for v in self.joint_speed)}]   # deg/s, J1..J6, JOVRD 100 OVRD 100",
            f"accel_s = {_number(self.accel_s)}   # standstill to full speed at ACCEL 100 (ACCEL a: accel_s * 100 / a)",
            f"decel_s = {_number(self.decel_s)}   # full speed to standstill at ACCEL 100",
            f"settle_s = {_number(self.settle_s)}   # from the commanded profile's end to the RUN bit clearing",
        ]
        if record:
            lines += ["", "# What the fit saw; no loader reads this table.", "[calibration]"]
            lines += [f"{key} = {_toml_value(value)}" for key, value in record.items()]
        return "\n".join(lines) + "\n"


def _number(value: float) -> str:
    return repr(round(float(value), 6))


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return _number(value) if isinstance(value, float) else str(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ValueError(f"cannot write {value!r} to TOML")


def load_timing(path: str | PathLike[str], robot: RV2A | None = None) -> MotionTiming:
    """The timing an overlay file describes, on top of ``robot``'s (default: nominal).

    Raises OSError when the file cannot be read, ValueError (naming the file) when it is not
    an overlay: no [timing] table, an unknown key, a value out of range."""
    with open(path, "rb") as f:
        try:
            doc = tomllib.load(f)
        except tomllib.TOMLDecodeError as error:
            raise ValueError(f"{path}: not TOML: {error}") from None
    table = doc.get("timing")
    if not isinstance(table, dict):
        raise ValueError(f"{path}: no [timing] table; a timing overlay has one (see `armhand calibrate arm-timing`)")
    try:
        return timing_of(robot).with_values(table, source=str(path))
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


class TimedRV2A(RV2A):
    """An RV-2A whose motion model uses a given timing (a calibration) instead of the nominal one."""

    def __init__(self, description: ArmDescription | None = None, timing: MotionTiming | None = None) -> None:
        super().__init__(description)
        self.timing = timing if timing is not None else MotionTiming.nominal(self.description)


def timed_arm(timing: MotionTiming | str | PathLike[str] | None, robot: RV2A | None = None) -> RV2A:
    """``robot`` (default: the packaged RV-2A) with ``timing``: a MotionTiming or an overlay
    file's path. None gives ``robot`` itself (or the default arm), with the timing it has."""
    base = robot if robot is not None else default_rv2a()
    if timing is None:
        return base
    if not isinstance(timing, MotionTiming):
        timing = load_timing(timing, base)
    return TimedRV2A(base.description, timing)


def timing_of(robot: RV2A | None) -> MotionTiming:
    """The timing the motion model uses for ``robot`` (None: the packaged RV-2A's nominal)."""
    timing = getattr(robot, "timing", None)
    if isinstance(timing, MotionTiming):
        return timing
    description = (robot if robot is not None else default_rv2a()).description
    hit = _nominal.get(id(description))
    if hit is not None and hit[0] is description:
        return hit[1]
    if len(_nominal) >= _NOMINAL_CACHE:
        _nominal.clear()
    nominal = MotionTiming.nominal(description)
    _nominal[id(description)] = (description, nominal)
    return nominal


# Every plan asks for its arm's timing; a plain arm's is built once per description (the
# description is kept with it, so its id cannot be reused while cached).
_NOMINAL_CACHE = 16
_nominal: dict[int, tuple[ArmDescription, MotionTiming]] = {}
