"""MVS and the arcs (MVR, MVR2, MVR3, MVC): Cartesian moves timed by SPD x OVRD."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..transforms import as_transform, matrix_to_xyzabc, transform_error
from .params import DEFAULT_PARAMS, MotionParams
from .paths import ArcPath, LinePath, OrientationKeys, angle_on_circle, circle_through, pose_at
from .profile import TrapezoidProfile
from .timing import MotionTiming, timing_of

FloatArray = NDArray[np.float64]

ARC_KINDS = ("mvr", "mvr2", "mvr3", "mvc")
# MVR3's P1 and P3 must be this close to equidistant from the centre P2 (mm).
_MVR3_RADIUS_TOL = 0.01
# A start pose within this of P1 needs no approach segment before an arc.
_SAME_POSITION_MM = 1e-6
_SAME_ORIENTATION_RAD = 1e-9


@dataclass(frozen=True)
class CartesianMotion:
    """A tool path run with a trapezoidal profile over its parameter s in [0, 1], then
    ``settle_s`` at the end before the controller reports the move over."""

    path: LinePath | ArcPath
    profile: TrapezoidProfile  # over s
    settle_s: float = 0.0

    @property
    def duration(self) -> float:
        """Seconds the controller reports the move running: the profile, then the settling."""
        return self.profile.duration + self.settle_s

    @property
    def kind(self) -> str:
        return "cartesian"

    def sample(self, t: ArrayLike) -> FloatArray:
        """Tool pose(s) at time(s) t: scalar t -> (4, 4), t of shape (n,) -> (n, 4, 4)."""
        return pose_at(self.path, self.profile.position(t))

    def sample_xyzabc(self, t: ArrayLike) -> FloatArray:
        """Like ``sample`` as MELFA vectors."""
        return matrix_to_xyzabc(self.sample(t))


@dataclass(frozen=True)
class MotionSequence:
    """Moves run back to back (each stops before the next starts), e.g. approach + arc; the
    settling comes once, after the last."""

    motions: tuple[CartesianMotion, ...]

    @property
    def duration(self) -> float:
        return float(sum(m.duration for m in self.motions))

    @property
    def kind(self) -> str:
        return "cartesian"

    def sample(self, t: ArrayLike) -> FloatArray:
        t_arr = np.asarray(t, dtype=np.float64)
        starts = np.cumsum([0.0] + [m.duration for m in self.motions[:-1]])
        index = np.clip(np.searchsorted(starts, t_arr, side="right") - 1, 0, len(self.motions) - 1)
        out = np.empty(t_arr.shape + (4, 4))
        for k, motion in enumerate(self.motions):
            mask = index == k
            if np.any(mask):
                out[mask] = motion.sample(t_arr[mask] - starts[k])
        return out

    def sample_xyzabc(self, t: ArrayLike) -> FloatArray:
        return matrix_to_xyzabc(self.sample(t))


def timed_path(path: LinePath | ArcPath, params: MotionParams, max_spd: float | None, timing: MotionTiming,
           last: bool = True) -> CartesianMotion:
    """Run ``path`` as fast as both the linear speed and the rotation speed allow; the
    ``last`` part of a move settles at its end."""
    t_acc, t_dec = timing.ramp_times(params)
    linear_rate = path.length / params.linear_speed(max_spd)  # seconds per unit s at cruise
    rotation_rate = path.orientation.max_rate() / math.radians(params.rotation_speed())
    seconds_per_unit = max(linear_rate, rotation_rate)
    if seconds_per_unit == 0.0:  # nothing to do: over at once, no settling
        return CartesianMotion(path, TrapezoidProfile(0.0, 1.0, t_acc, t_dec))
    profile = TrapezoidProfile(1.0, 1.0 / seconds_per_unit, t_acc, t_dec)
    return CartesianMotion(path, profile, timing.settle_s if last else 0.0)


def _max_spd(robot) -> float | None:
    return None if robot is None else float(robot.max_spd)


def plan_mvs(T_from: ArrayLike, T_to: ArrayLike, params: MotionParams = DEFAULT_PARAMS, robot=None) -> CartesianMotion:
    """Straight-line move between tool poses (4x4 or MELFA vectors); ``robot`` caps SPD at its
    max_spd and gives the timing (``timing_of``)."""
    path = LinePath.between(as_transform(T_from, what="T_from"), as_transform(T_to, what="T_to"))
    return timed_path(path, params, _max_spd(robot), timing_of(robot))


def _arc_path(kind: str, T1: FloatArray, T2: FloatArray, T3: FloatArray) -> ArcPath:
    p1, p2, p3 = T1[:3, 3], T2[:3, 3], T3[:3, 3]
    R = np.stack([T1[:3, :3], T2[:3, :3], T3[:3, :3]])
    if kind == "mvr3":
        centre = p2
        r1, r3 = float(np.linalg.norm(p1 - centre)), float(np.linalg.norm(p3 - centre))
        if r1 == 0.0 or abs(r1 - r3) > _MVR3_RADIUS_TOL:
            raise ValueError(f"MVR3: P1 and P3 must be equidistant from the centre P2 (radii {r1:.3f}, {r3:.3f} mm)")
        axis = np.cross(p1 - centre, p3 - centre)
        if np.linalg.norm(axis) <= 1e-9 * r1 * r3:
            raise ValueError("MVR3: P1, P2, P3 are collinear: the arc's side is undefined")
        axis /= np.linalg.norm(axis)
        u = (p1 - centre) / r1
        v = np.cross(axis, u)
        sweep = angle_on_circle(p3, centre, u, v)  # < pi by the choice of axis
        keys = OrientationKeys.from_matrices([0.0, 1.0], R[[0, 2]])
        return ArcPath(centre, r1, u, v, sweep, keys)
    centre, radius, axis = circle_through(p1, p2, p3)
    u = (p1 - centre) / radius
    v = np.cross(axis, u)
    a2, a3 = angle_on_circle(p2, centre, u, v), angle_on_circle(p3, centre, u, v)
    if kind == "mvr":  # P1 -> P2 -> P3
        keys = OrientationKeys.from_matrices([0.0, a2 / a3, 1.0], R)
        return ArcPath(centre, radius, u, v, a3, keys)
    if kind == "mvr2":  # P1 -> P3 the other way, away from P2
        keys = OrientationKeys.from_matrices([0.0, 1.0], R[[0, 2]])
        return ArcPath(centre, radius, u, v, a3 - 2.0 * math.pi, keys)
    if kind == "mvc":  # P1 -> P2 -> P3 -> P1
        full = 2.0 * math.pi
        keys = OrientationKeys.from_matrices([0.0, a2 / full, a3 / full, 1.0], R[[0, 1, 2, 0]])
        return ArcPath(centre, radius, u, v, full, keys)
    raise ValueError(f"unknown arc kind {kind!r}; expected one of {ARC_KINDS}")


def plan_arc(
    kind: str,
    T_start: ArrayLike,
    P1: ArrayLike,
    P2: ArrayLike,
    P3: ArrayLike,
    params: MotionParams = DEFAULT_PARAMS,
    robot=None,
) -> MotionSequence:
    """An arc move from the current pose ``T_start`` (poses: 4x4 or MELFA vectors).

    ``kind``: "mvr" (P1 through P2 to P3), "mvr2" (P1 to P3 on the side without P2),
    "mvr3" (P2 is the centre; P1 to P3 the short way), "mvc" (full circle P1-P2-P3-P1).
    If ``T_start`` is not P1 the tool first moves to P1 on a straight line and stops there.
    """
    kind = kind.lower()
    if kind not in ARC_KINDS:
        raise ValueError(f"unknown arc kind {kind!r}; expected one of {ARC_KINDS}")
    T0 = as_transform(T_start, what="T_start")
    T1, T2, T3 = (as_transform(P, what=name) for P, name in ((P1, "P1"), (P2, "P2"), (P3, "P3")))
    max_spd, timing = _max_spd(robot), timing_of(robot)
    motions = []
    dp, dr = transform_error(T0, T1)
    if dp > _SAME_POSITION_MM or dr > _SAME_ORIENTATION_RAD:
        motions.append(timed_path(LinePath.between(T0, T1), params, max_spd, timing, last=False))
    motions.append(timed_path(_arc_path(kind, T1, T2, T3), params, max_spd, timing))
    return MotionSequence(tuple(motions))
