"""Load a hand calibration file (TOML) into a `HandCalibration`.

The default file, `armhand/hand/data/talos_hand.toml`, ships with the package; a user
passes another path to use a new calibration without touching code (as the lab edited
TALOS.mat). Every entry is validated so that a typo fails at load with the file and the
entry named, not later as a wrong pulse on a servo.
"""

from __future__ import annotations

import functools
import math
import os
import tomllib
from importlib import resources
from typing import Any

import numpy as np

from armhand.hand.calibration import CalibrationError, HandCalibration, JointCalibration, ServoModel
from armhand.hand.joint_matrix import FINGER_NAMES, FINGERS, JOINTS, MATRIX_SHAPE, THUMB

__all__ = ["DEFAULT_CALIBRATION_RESOURCE", "default_calibration", "load_calibration"]

DEFAULT_CALIBRATION_RESOURCE = "data/talos_hand.toml"


def load_calibration(path: str | os.PathLike[str] | None = None) -> HandCalibration:
    """Read a calibration file; None = the packaged TALOS calibration."""
    if path is None:
        resource = resources.files("armhand.hand").joinpath(DEFAULT_CALIBRATION_RESOURCE)
        source = f"armhand.hand:{DEFAULT_CALIBRATION_RESOURCE}"
        text = resource.read_text(encoding="utf-8")
    else:
        source = os.fspath(path)
        with open(source, encoding="utf-8") as stream:
            text = stream.read()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{source}: not valid TOML: {exc}") from None
    try:
        return calibration_from_mapping(data, source=source)
    except CalibrationError as exc:
        raise CalibrationError(f"{source}: {exc}") from None


@functools.lru_cache(maxsize=1)
def default_calibration() -> HandCalibration:
    """The packaged calibration, loaded once (it is immutable)."""
    return load_calibration()


def _number(table: dict[str, Any], key: str, where: str) -> float:
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CalibrationError(f"{where}: '{key}' must be a finite number, got {value!r}")
    return value


def _integer(table: dict[str, Any], key: str, where: str) -> int:
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise CalibrationError(f"{where}: '{key}' must be an integer, got {value!r}")
    return value


def _limit_pair(value: Any, where: str) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            or value[0] > value[1]):
        raise CalibrationError(f"{where}: limits must be [lo, hi] with lo <= hi, got {value!r}")
    return float(value[0]), float(value[1])


def _servos(data: dict[str, Any]) -> dict[str, ServoModel]:
    tables = data.get("servos")
    if not isinstance(tables, dict) or not tables:
        raise CalibrationError("missing [servos.<key>] tables")
    servos = {}
    for key, table in tables.items():
        where = f"[servos.{key}]"
        servo = ServoModel(
            key=key,
            name=str(table.get("name", key)),
            pulse_min_us=_integer(table, "pulse_min_us", where),
            pulse_max_us=_integer(table, "pulse_max_us", where),
            seconds_per_60_deg=_number(table, "seconds_per_60_deg", where),
            nominal_us_per_180_deg=_number(table, "nominal_us_per_180_deg", where)
            if "nominal_us_per_180_deg" in table else 2000.0,
        )
        if servo.pulse_min_us >= servo.pulse_max_us or servo.seconds_per_60_deg <= 0:
            raise CalibrationError(f"{where}: needs pulse_min_us < pulse_max_us and a positive speed")
        servos[key] = servo
    return servos


def _mechanical_limits(data: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """4x5 lo/hi from [limits.finger] (fingers 1-4) and [limits.thumb] (finger 5)."""
    limits = data.get("limits", {})
    lo, hi = np.zeros(MATRIX_SHAPE), np.zeros(MATRIX_SHAPE)
    for kind, fingers in (("finger", FINGERS[:-1]), ("thumb", (THUMB,))):
        table = limits.get(kind)
        if not isinstance(table, dict):
            raise CalibrationError(f"missing [limits.{kind}]")
        for joint in JOINTS:
            pair = _limit_pair(table.get(f"q{joint}"), f"[limits.{kind}] q{joint}")
            for finger in fingers:
                lo[joint - 1, finger - 1], hi[joint - 1, finger - 1] = pair
    return lo, hi


def _home(data: dict[str, Any]) -> Any:
    """[home] q, the posture `home` sends every servo to; None (the open hand) without [home]."""
    if "home" not in data:
        return None
    table = data["home"]
    if not isinstance(table, dict) or "q" not in table:
        raise CalibrationError("[home] needs q = a 4x5 posture in degrees (rows q1..q4, columns fingers 1..5)")
    return table["q"]


def calibration_from_mapping(data: dict[str, Any], *, source: str | None = None) -> HandCalibration:
    """Build from already-parsed TOML data (the file's schema is documented in the default file)."""
    controller = data.get("controller", {})
    controller_range = (_integer(controller, "pulse_min_us", "[controller]"),
                        _integer(controller, "pulse_max_us", "[controller]"))
    servos = _servos(data)
    mechanical_lo, mechanical_hi = _mechanical_limits(data)

    entries = data.get("joint")
    if not isinstance(entries, list) or not entries:
        raise CalibrationError("missing [[joint]] entries")
    joints = []
    for number, entry in enumerate(entries, start=1):
        where = f"[[joint]] #{number}"
        finger = _integer(entry, "finger", where)
        joint = _integer(entry, "joint", where)
        if finger not in FINGERS or joint not in JOINTS:
            raise CalibrationError(f"{where}: finger must be 1..5 and joint 1..4")
        where = f"{where} (finger {finger} q{joint})"
        channel = _integer(entry, "channel", where)
        if not 0 <= channel <= 31:
            raise CalibrationError(f"{where}: channel must be 0..31, got {channel}")
        servo_key = entry.get("servo")
        if servo_key not in servos:
            raise CalibrationError(f"{where}: unknown servo {servo_key!r} (have {sorted(servos)})")
        if "limits_deg" in entry:  # a per-joint override of the finger-kind limits
            mechanical = _limit_pair(entry["limits_deg"], f"{where} limits_deg")
        else:
            mechanical = (float(mechanical_lo[joint - 1, finger - 1]),
                          float(mechanical_hi[joint - 1, finger - 1]))
        try:
            joints.append(JointCalibration(
                finger=finger, joint=joint, channel=channel,
                pulse_at_0_us=_number(entry, "pulse_at_0_us", where),
                pulse_at_90_us=_number(entry, "pulse_at_90_us", where),
                servo=servos[servo_key], mechanical_deg=mechanical,
                controller_pulse_us=controller_range,
            ))
        except CalibrationError as exc:
            raise CalibrationError(f"{where}: {exc}") from None
        mechanical_lo[joint - 1, finger - 1], mechanical_hi[joint - 1, finger - 1] = mechanical

    hand = data.get("hand", {})
    names = hand.get("finger_names")
    finger_names = dict(zip(FINGERS, names, strict=True)) if isinstance(names, list) and len(names) == 5 \
        else FINGER_NAMES
    return HandCalibration(tuple(joints), servos=servos,
                           mechanical_lo_deg=mechanical_lo, mechanical_hi_deg=mechanical_hi,
                           controller_pulse_us=controller_range,
                           name=str(hand.get("name", "hand")), finger_names=finger_names,
                           source=source, home_deg=_home(data))
