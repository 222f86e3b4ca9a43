"""TALOS hand calibration: joint angles <-> SSC-32 pulse widths, usable ranges, wiring.

Pulse for angle q (the lab's calibration formula): `pw = round(a - (a - b) / 90 * q)`,
a = pulse at 0 deg, b = pulse at 90 deg. `round` is half away from zero, as in the lab's
MATLAB toolbox (numpy's own rounding is half to even).

A joint's usable range is the intersection of its mechanical limits, the controller's
pulse range (500..2500 µs) and its servo's pulse range, taken in the angle domain. Since
a > b for most joints (the pulse decreases as the angle grows), each pulse bound maps to
an angle bound by sorting, never by position.

Built by `armhand.hand.calibration_file.load_calibration`; immutable once built.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from armhand.hand.joint_check import JointCheck, JointViolation
from armhand.hand.joint_matrix import (
    FINGER_NAMES,
    FINGERS,
    JOINTS,
    MATRIX_SHAPE,
    THUMB,
    JointId,
    as_joint_matrix,
    check_joint_id,
)

__all__ = ["CalibrationError", "HandCalibration", "JointCalibration", "ServoModel"]

# Angles within this of a range end count as inside (float noise from the range maths).
_RANGE_TOLERANCE_DEG = 1e-9


class CalibrationError(ValueError):
    """The calibration data is inconsistent (duplicate channel, empty range, ...)."""


def round_half_away(values: ArrayLike) -> NDArray[np.float64]:
    """Round like MATLAB's round(): 2.5 -> 3, -2.5 -> -3 (NaN stays NaN)."""
    values = np.asarray(values, dtype=np.float64)
    return np.sign(values) * np.floor(np.abs(values) + 0.5)


@dataclass(frozen=True)
class ServoModel:
    """A servo type: pulse range it accepts and its no-load speed."""

    key: str
    name: str
    pulse_min_us: int
    pulse_max_us: int
    seconds_per_60_deg: float
    nominal_us_per_180_deg: float = 2000.0  # 0.5 .. 2.5 ms over 180 deg (datasheet convention)

    @property
    def speed_deg_per_s(self) -> float:
        return 60.0 / self.seconds_per_60_deg

    @property
    def speed_us_per_s(self) -> float:
        """Its own speed expressed as a pulse rate (SG90 ~4762 us/s, HS-225BB ~5556 us/s)."""
        return self.speed_deg_per_s * self.nominal_us_per_180_deg / 180.0


@dataclass(frozen=True)
class JointCalibration:
    """One actuated joint: channel, the two calibration pulses, servo, ranges."""

    finger: int
    joint: int
    channel: int
    pulse_at_0_us: float
    pulse_at_90_us: float
    servo: ServoModel
    mechanical_deg: tuple[float, float]
    controller_pulse_us: tuple[int, int] = (500, 2500)
    # Derived in __post_init__:
    pulse_range_us: tuple[int, int] = field(init=False)
    usable_deg: tuple[float, float] = field(init=False)

    def __post_init__(self) -> None:
        label = str(JointId(self.finger, self.joint))
        if self.pulse_at_0_us == self.pulse_at_90_us:
            raise CalibrationError(f"{label}: pulse at 0 and at 90 deg are equal")
        lo_pw = max(self.controller_pulse_us[0], self.servo.pulse_min_us)
        hi_pw = min(self.controller_pulse_us[1], self.servo.pulse_max_us)
        if lo_pw > hi_pw:
            raise CalibrationError(f"{label}: servo and controller pulse ranges do not overlap")
        object.__setattr__(self, "pulse_range_us", (lo_pw, hi_pw))
        # Sorted: with a > b the low pulse bound gives the high angle bound.
        angle_a, angle_b = sorted((self.pulse_to_angle(lo_pw), self.pulse_to_angle(hi_pw)))
        lo = max(self.mechanical_deg[0], angle_a)
        hi = min(self.mechanical_deg[1], angle_b)
        if lo > hi:
            raise CalibrationError(
                f"{label}: no usable range (mechanical {self.mechanical_deg}, "
                f"pulses {lo_pw}..{hi_pw} us reach {angle_a:.3g}..{angle_b:.3g} deg)")
        object.__setattr__(self, "usable_deg", (lo, hi))

    @property
    def id(self) -> JointId:
        return JointId(self.finger, self.joint)

    @property
    def us_per_deg(self) -> float:
        """Signed slope of the pulse with the angle (negative when a > b)."""
        return (self.pulse_at_90_us - self.pulse_at_0_us) / 90.0

    def angle_to_pulse(self, angle_deg: float) -> int:
        """`round(a - (a - b) / 90 * q)`; no range check (see `HandCalibration.check_joints`)."""
        if not math.isfinite(angle_deg):
            raise ValueError(f"{self.id}: angle must be finite, got {angle_deg!r}")
        a, b = self.pulse_at_0_us, self.pulse_at_90_us
        return int(round_half_away(a - (a - b) / 90.0 * angle_deg))

    def angle_to_pulse_float(self, angle_deg: float) -> int:
        """`angle_to_pulse` of a finite float in plain Python (the same rounding, half away
        from zero, without numpy's per-call cost)."""
        a, b = self.pulse_at_0_us, self.pulse_at_90_us
        value = a - (a - b) / 90.0 * angle_deg
        return int(math.copysign(math.floor(abs(value) + 0.5), value))

    def pulse_to_angle(self, pulse_us: float) -> float:
        """Inverse of the calibration line (not rounded)."""
        a, b = self.pulse_at_0_us, self.pulse_at_90_us
        return (a - pulse_us) * 90.0 / (a - b)


def _frozen(array: NDArray) -> NDArray:
    array.setflags(write=False)
    return array


class HandCalibration:
    """The hand's calibration, wiring and ranges; batched over the 4x5 joint matrix.

    Matrices are (4, 5): rows q1..q4, columns fingers 1..5. Fingers 1-4 have no q1: the
    conversions put NaN there; their q1 "usable range" is 0..0 (the only value allowed).
    """

    def __init__(self, joints: tuple[JointCalibration, ...], *,
                 servos: Mapping[str, ServoModel],
                 mechanical_lo_deg: ArrayLike, mechanical_hi_deg: ArrayLike,
                 controller_pulse_us: tuple[int, int] = (500, 2500),
                 name: str = "TALOS", finger_names: Mapping[int, str] = FINGER_NAMES,
                 source: str | None = None, home_deg: ArrayLike | None = None) -> None:
        self.name = name
        self.source = source  # where it was loaded from, for messages
        self.finger_names = MappingProxyType(dict(finger_names))
        self.controller_pulse_us = tuple(controller_pulse_us)
        self.servos = MappingProxyType(dict(servos))
        self.joints = tuple(sorted(joints, key=lambda j: (j.finger, j.joint)))
        self._by_id: dict[JointId, JointCalibration] = {}
        self._by_channel: dict[int, JointCalibration] = {}
        for joint in self.joints:
            if joint.id in self._by_id:
                raise CalibrationError(f"{joint.id} is calibrated twice")
            if joint.channel in self._by_channel:
                raise CalibrationError(f"channel {joint.channel} drives both "
                                       f"{self._by_channel[joint.channel].id} and {joint.id}")
            if joint.joint == 1 and joint.finger != THUMB:
                raise CalibrationError(f"{joint.id}: fingers 1-4 have no actuated q1")
            self._by_id[joint.id] = joint
            self._by_channel[joint.channel] = joint

        nan = np.full(MATRIX_SHAPE, np.nan)
        a, b, lo, hi = nan.copy(), nan.copy(), np.zeros(MATRIX_SHAPE), np.zeros(MATRIX_SHAPE)
        channels = np.full(MATRIX_SHAPE, -1, dtype=np.int64)
        for joint in self.joints:
            index = joint.id.index
            a[index], b[index] = joint.pulse_at_0_us, joint.pulse_at_90_us
            lo[index], hi[index] = joint.usable_deg
            channels[index] = joint.channel
        self._a, self._b = _frozen(a), _frozen(b)
        self._usable_lo, self._usable_hi = _frozen(lo), _frozen(hi)
        self._channels = _frozen(channels)
        self._actuated = _frozen(channels >= 0)
        self._mechanical_lo = _frozen(np.array(mechanical_lo_deg, dtype=np.float64).reshape(MATRIX_SHAPE))
        self._mechanical_hi = _frozen(np.array(mechanical_hi_deg, dtype=np.float64).reshape(MATRIX_SHAPE))
        # check_joints walks this (joint order, matrix position, calibration, usable range)
        # instead of looking each joint up again on every move.
        self._check_table = tuple(
            (finger, joint_number, joint_number - 1, finger - 1, self._by_id.get(JointId(finger, joint_number)),
             self.usable_range(finger, joint_number))
            for finger in FINGERS for joint_number in JOINTS)
        self._home = _frozen(self._checked_home(home_deg))

    # -- wiring ---------------------------------------------------------------------------

    @property
    def channels(self) -> tuple[int, ...]:
        """Every hand channel, in finger-then-joint order."""
        return tuple(joint.channel for joint in self.joints)

    @property
    def channel_matrix(self) -> NDArray[np.int64]:
        """4x5 channel numbers; -1 where there is no actuated joint."""
        return self._channels

    @property
    def actuated(self) -> NDArray[np.bool_]:
        """4x5 mask of the 16 actuated joints."""
        return self._actuated

    def joint(self, finger: int, joint: int) -> JointCalibration:
        """The calibration of one actuated joint (KeyError for fingers 1-4 q1)."""
        joint_id = check_joint_id(finger, joint)
        try:
            return self._by_id[joint_id]
        except KeyError:
            raise KeyError(f"{joint_id} is not actuated") from None

    def channel_of(self, finger: int, joint: int) -> int | None:
        """The SSC-32 channel driving that joint, None for fingers 1-4 q1."""
        joint_id = check_joint_id(finger, joint)
        entry = self._by_id.get(joint_id)
        return None if entry is None else entry.channel

    def joint_of(self, channel: int) -> JointId | None:
        """The joint on that channel, None when the channel is not wired to the hand."""
        entry = self._by_channel.get(channel)
        return None if entry is None else entry.id

    @property
    def channel_map(self) -> Mapping[int, JointId]:
        """Channel -> joint, for the 16 hand channels."""
        return MappingProxyType({channel: entry.id for channel, entry in self._by_channel.items()})

    def own_speed_us_per_s(self) -> dict[int, float]:
        """Channel -> its servo's own speed as a pulse rate (for the simulator)."""
        return {joint.channel: joint.servo.speed_us_per_s for joint in self.joints}

    # -- ranges ---------------------------------------------------------------------------

    def usable_range(self, finger: int, joint: int) -> tuple[float, float]:
        """(lo, hi) in degrees: mechanical ∩ controller pulses ∩ servo pulses."""
        row, column = check_joint_id(finger, joint).index
        return float(self._usable_lo[row, column]), float(self._usable_hi[row, column])

    @property
    def usable_lo(self) -> NDArray[np.float64]:
        """4x5 lower usable bounds in degrees (read-only)."""
        return self._usable_lo

    @property
    def usable_hi(self) -> NDArray[np.float64]:
        """4x5 upper usable bounds in degrees (read-only)."""
        return self._usable_hi

    def mechanical_range(self, finger: int, joint: int) -> tuple[float, float]:
        row, column = check_joint_id(finger, joint).index
        return float(self._mechanical_lo[row, column]), float(self._mechanical_hi[row, column])

    @property
    def mechanical_lo(self) -> NDArray[np.float64]:
        return self._mechanical_lo

    @property
    def mechanical_hi(self) -> NDArray[np.float64]:
        return self._mechanical_hi

    def pulse_range(self, finger: int, joint: int) -> tuple[int, int]:
        """Pulses both the controller and the joint's servo accept (e.g. 500..2400 for SG90)."""
        return self.joint(finger, joint).pulse_range_us

    # -- the home posture -----------------------------------------------------------------

    @property
    def home_deg(self) -> NDArray[np.float64]:
        """4x5 posture the hand's `home` op sends every servo to (read-only)."""
        return self._home

    def _checked_home(self, home_deg: ArrayLike | None) -> NDArray[np.float64]:
        """The given posture, every actuated joint set and usable; None: the open hand (each
        joint at 0 deg, or at the end of its usable range nearest to 0)."""
        if home_deg is None:
            return np.where(self._actuated, np.clip(0.0, self._usable_lo, self._usable_hi), 0.0)
        try:
            home = as_joint_matrix(home_deg)
        except ValueError as exc:
            raise CalibrationError(f"[home] q: {exc}") from None
        unset = [str(joint.id) for joint in self.joints if not math.isfinite(home[joint.id.index])]
        if unset:
            raise CalibrationError(f"[home] q: home positions every servo; give {', '.join(unset)}")
        check = self.check_joints(home)
        if not check.ok:
            raise CalibrationError(f"[home] q: {check.describe()}")
        return home

    # -- conversions (pure maths, no range check) -----------------------------------------

    def angles_to_pulses(self, angles_deg: ArrayLike) -> NDArray[np.float64]:
        """(..., 4, 5) angles -> rounded pulse widths; NaN where NaN or not actuated.

        Values outside the usable range convert too (index q2 at 90 deg -> 300): use
        `check_joints` before sending anything.
        """
        q = as_joint_matrix(angles_deg, batched=True)
        return round_half_away(self._a - (self._a - self._b) / 90.0 * q)

    def pulses_to_angles(self, pulses_us: ArrayLike) -> NDArray[np.float64]:
        """(..., 4, 5) pulse widths -> angles; NaN where NaN, 0 (pulse off) or not actuated."""
        pw = as_joint_matrix(pulses_us, batched=True)
        pw = np.where(pw == 0, np.nan, pw)
        return (self._a - pw) * 90.0 / (self._a - self._b)

    def pulses_by_channel_to_angles(self, pulses_us: Mapping[int, float]) -> NDArray[np.float64]:
        """{channel: pulse} (e.g. a QP reply) -> 4x5 angles; missing channels give NaN."""
        matrix = np.full(MATRIX_SHAPE, np.nan)
        for channel, pulse in pulses_us.items():
            entry = self._by_channel.get(channel)
            if entry is not None:
                matrix[entry.id.index] = pulse
        return self.pulses_to_angles(matrix)

    # -- validation -----------------------------------------------------------------------

    def check_joints(self, angles_deg: ArrayLike, clamp: bool = False) -> JointCheck:
        """Validate a MOVEHAND 4x5 matrix; on success give the pulses to send by channel.

        NaN (or None) = leave that joint: no pulse for it. Fingers 1-4 q1 must be 0 or NaN.
        Out-of-range angles refuse the whole move, unless `clamp`, in which case they are
        moved to the nearest range end and listed in `clamped`. Non-finite angles and a
        non-zero q1 on fingers 1-4 always refuse. Raises ValueError for a wrong shape.
        """
        rows = as_joint_matrix(angles_deg).tolist()  # plain floats: this runs on every move request
        violations: list[JointViolation] = []
        clamped: list[JointViolation] = []
        pulses: dict[int, int] = {}
        for finger, joint_number, row, column, entry, usable in self._check_table:
            angle = rows[row][column]
            if math.isnan(angle):
                continue
            if entry is None:
                if angle != 0.0:
                    violations.append(JointViolation(finger, joint_number, angle, usable,
                                                     "not_actuated"))
                continue
            if not math.isfinite(angle):
                violations.append(JointViolation(finger, joint_number, angle, usable,
                                                 "not_finite"))
                continue
            lo, hi = usable
            if not lo - _RANGE_TOLERANCE_DEG <= angle <= hi + _RANGE_TOLERANCE_DEG:
                violation = JointViolation(finger, joint_number, angle, usable)
                if not clamp:
                    violations.append(violation)
                    continue
                angle = min(max(angle, lo), hi)
                clamped.append(JointViolation(finger, joint_number, violation.angle_deg,
                                              usable, clamped_deg=angle))
            angle = min(max(angle, lo), hi)  # absorbs the tolerance
            pulse_lo, pulse_hi = entry.pulse_range_us
            # The clip is a guard only: an angle inside the usable range already maps
            # inside the pulse range.
            pulses[entry.channel] = min(max(entry.angle_to_pulse_float(angle), pulse_lo), pulse_hi)
        if violations:
            return JointCheck({}, tuple(violations), tuple(clamped))
        return JointCheck(pulses, (), tuple(clamped))

    def __repr__(self) -> str:
        origin = f" from {self.source}" if self.source else ""
        return f"HandCalibration({self.name!r}, {len(self.joints)} joints{origin})"
