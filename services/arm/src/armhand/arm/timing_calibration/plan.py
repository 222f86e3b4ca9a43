"""Which moves the calibration makes, from where the arm stands.

Every move comes back: each joint swings by the amplitude (away from its nearer limit) and
back, the tool moves along its own x axis and back (MOV, then MVS), so the arm ends where it
started. Three kinds of move:

- ``fit``: one joint at a time at a JOVRD that gives about ``cruise_s`` of cruise, out with
  ACCEL 100,50 and back with 50,100 (each ramp at two settings); a MOV and an MVS. Their
  JPOSF samples give the speeds and ramps.
- ``settle``: short swings of one joint, each with one DSTATE timed to halve what is still
  unknown about the settling.
- ``check``: fresh moves at other amplitudes, speeds and ACCEL, not used by the fit: the
  prediction error before and after.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armhand.kinematics import RV2A, MotionParams
from armhand.kinematics.motion import MotionTiming

__all__ = ["PURPOSES", "PlannedMove", "build_plan"]

PURPOSES = ("fit", "settle", "check")
# Joints stay this far inside their limits.
_LIMIT_MARGIN_DEG = 5.0
_MIN_AMPLITUDE_DEG = 5.0


@dataclass(frozen=True)
class PlannedMove:
    label: str
    op: str  # "mvj" (joint target), "mov" / "mvs" (P_CURR * tool-frame translation)
    purpose: str
    params: MotionParams
    joints: tuple[float, ...] | None = None
    offset: tuple[float, float, float] | None = None  # mm, in the tool frame

    @property
    def kind(self) -> str:
        return "line" if self.op == "mvs" else "joint"


def _jovrd(amplitude: float, speed: float, ovrd: float, cruise_s: float) -> float:
    return float(np.clip(round(100.0 * amplitude / (speed * ovrd / 100.0 * cruise_s)), 1, 100))


def _swing(robot: RV2A, q0: np.ndarray, joint: int, amplitude: float) -> float | None:
    """Signed amplitude for a swing of `joint` from q0 (towards the side with more room)."""
    room_up = robot.upper[joint] - _LIMIT_MARGIN_DEG - q0[joint]
    room_down = q0[joint] - (robot.lower[joint] + _LIMIT_MARGIN_DEG)
    up = room_up >= room_down
    size = min(amplitude, room_up if up else room_down)
    if size < _MIN_AMPLITUDE_DEG:
        return None
    return float(size if up else -size)


def _there_and_back(label: str, robot: RV2A, q0: np.ndarray, joint: int, swing: float, purpose: str,
                    out: MotionParams, back: MotionParams) -> list[PlannedMove]:
    target = q0.copy()
    target[joint] += swing
    name = f"J{joint + 1}"
    return [PlannedMove(f"{label}{name} {swing:+.0f} deg", "mvj", purpose, out, tuple(float(v) for v in target)),
            PlannedMove(f"{label}{name} back", "mvj", purpose, back, tuple(float(v) for v in q0))]


def build_plan(robot: RV2A, q0, timing: MotionTiming, *, ovrd: float = 100.0, amplitude_deg: float = 20.0,
               line_mm: float = 60.0, cruise_s: float = 1.0, settle_moves: int = 8,
               check: bool = True) -> list[PlannedMove]:
    """The moves, in order. Joints without room for a swing are left out (their speed is
    then not measured); ValueError if no joint has room."""
    q0 = np.asarray(q0, dtype=np.float64)
    speeds = np.asarray(timing.joint_speed)
    moves: list[PlannedMove] = []
    swings: dict[int, float] = {}
    for j in range(6):
        swing = _swing(robot, q0, j, amplitude_deg)
        if swing is None:
            continue
        swings[j] = swing
        jovrd = _jovrd(abs(swing), speeds[j], ovrd, cruise_s)
        moves += _there_and_back("", robot, q0, j, swing, "fit",
                                 MotionParams(ovrd=ovrd, jovrd=jovrd, acc=100, dec=50),
                                 MotionParams(ovrd=ovrd, jovrd=jovrd, acc=50, dec=100))
    if not swings:
        raise ValueError(f"no joint has {_MIN_AMPLITUDE_DEG:g} deg of room inside its limits at {q0.tolist()}")
    if line_mm > 0:
        # A tool translation of L mm turns the big joints by roughly L / 400 mm rad.
        travel_deg = float(np.degrees(line_mm / 400.0))
        mov = MotionParams(ovrd=ovrd, jovrd=_jovrd(travel_deg, float(speeds[:3].min()), ovrd, cruise_s),
                           acc=100, dec=100)
        spd = float(np.clip(round(line_mm / (cruise_s * ovrd / 100.0), 1), 1.0, 3500.0))
        mvs = MotionParams(spd=spd, ovrd=ovrd, acc=100, dec=100)
        moves += [PlannedMove(f"MOV tool x {line_mm:+.0f} mm", "mov", "fit", mov, offset=(line_mm, 0.0, 0.0)),
                  PlannedMove("MOV back", "mov", "fit", mov, offset=(-line_mm, 0.0, 0.0)),
                  PlannedMove(f"MVS tool x {line_mm:+.0f} mm", "mvs", "fit", mvs, offset=(line_mm, 0.0, 0.0)),
                  PlannedMove("MVS back", "mvs", "fit", mvs, offset=(-line_mm, 0.0, 0.0))]
    first = min(swings)
    short = swings[first] / 2.0
    settle_params = MotionParams(ovrd=ovrd, jovrd=_jovrd(abs(short), speeds[first], ovrd, cruise_s / 2.0))
    for k in range(settle_moves // 2):
        moves += _there_and_back(f"settle {k + 1}: ", robot, q0, first, short, "settle", settle_params, settle_params)
    if check:
        moves += _checks(robot, q0, swings, speeds, ovrd, line_mm, cruise_s)
    return moves


def _checks(robot: RV2A, q0: np.ndarray, swings: dict[int, float], speeds: np.ndarray, ovrd: float,
            line_mm: float, cruise_s: float) -> list[PlannedMove]:
    moves: list[PlannedMove] = []
    joints = sorted(swings)[:3]
    settings = ((0.7, 1.4, 80, 120), (0.5, 0.8, 150, 70), (0.9, 1.1, 120, 80))  # size, pace, ACCEL
    for j, (size, pace, acc, dec) in zip(joints, settings, strict=False):
        swing = swings[j] * size
        jovrd = _jovrd(abs(swing), speeds[j], ovrd, cruise_s / pace)
        params = MotionParams(ovrd=ovrd, jovrd=jovrd, acc=acc, dec=dec)
        moves += _there_and_back("check: ", robot, q0, j, swing, "check", params, params)
    if line_mm > 0:
        length = 0.8 * line_mm
        spd = float(np.clip(round(length / (0.7 * cruise_s * ovrd / 100.0), 1), 1.0, 3500.0))
        params = MotionParams(spd=spd, ovrd=ovrd, acc=70, dec=130)
        moves += [PlannedMove(f"check: MVS tool y {length:+.0f} mm", "mvs", "check", params, offset=(0.0, length, 0.0)),
                  PlannedMove("check: MVS back", "mvs", "check", params, offset=(0.0, -length, 0.0))]
    return moves
