"""Motion-time model of the CR1 controller: how long a move takes and where the arm is meanwhile.

Used by the CR1 simulator (which moves its joints in real time) and the coordinator (which
needs predicted durations). Units: degrees, mm, seconds.

The model (the CR1's SPD, OVRD, JOVRD and ACCEL semantics) and its assumptions:

- **Timing of the arm** (``MotionTiming``, ``timing.py``): each joint's top speed, the ramp
  times at ACCEL 100 (nominally 0.2 s) and a settling time; nominal values from the manual
  unless the arm object carries a calibration (``timed_arm``, a TOML overlay written by
  `armhand calibrate arm-timing`; ``timing_fit`` is the fit).
- **Profile.** Every move follows one trapezoidal velocity profile over its path: it ramps
  from standstill to cruise speed in ``t_acc = accel_s * 100 / ACCEL_acc`` and from cruise to
  standstill in ``t_dec = decel_s * 100 / ACCEL_dec``, i.e. constant acceleration and
  deceleration rates (cruise speed / ramp time). Ramp times do not depend on OVRD or
  distance. A move too short to reach cruise speed is a triangle: the same rates, a lower
  peak speed, shorter ramps (``peak = sqrt(2 D v / (t_acc + t_dec))``).
  A long move takes ``D / v + (t_acc + t_dec) / 2``, and then ``settle_s`` (the arm holds
  the target) before the controller's RUN bit clears: ``duration`` includes it.
- **MOV / MVJ** (joint interpolation, ``plan_mov``): joint j may go at
  ``joint_speed_j x JOVRD% x OVRD%``; the joint needing the longest time at its speed sets the
  cruise time, and all joints follow the same normalised profile, so they start and stop
  together. The tool path is not a line. For a pose target the end joints are those the
  controller picks (``RV2A.ik_best``: the given FL1, or least joint travel).
- **MVS** (``plan_mvs``): the tool moves on the straight line at ``min(SPD, max_spd) x OVRD%``;
  the orientation is interpolated by slerp (rotation about one fixed axis, at a rate
  proportional to the distance covered). Assumption: orientation may turn at most
  ``rot_spd x OVRD%`` (default 180 deg/s), so a move that is mostly rotation still takes time.
- **Arcs** (``plan_arc``): MVR (P1 through P2 to P3), MVR2 (P1 to P3 along the part of the
  circle without P2), MVR3 (P2 the centre, P1 to P3 the short way), MVC (full circle
  P1 -> P2 -> P3 -> P1), at the same speed as MVS. The orientation is slerped between the
  poses the path passes, in proportion to arc length: P1 -> P2 -> P3 for MVR, P1 -> P2 ->
  P3 -> P1 for MVC, P1 -> P3 for MVR2 and MVR3 (P2 is not on those paths). If the start
  pose is not P1 the tool first moves to P1 in a straight line and stops there (two
  profiles back to back).
- **Joints along a Cartesian move** (``track_joints``): the posture of the start is kept, as
  the controller does; a sample without a solution in that posture (or a J6 continued past
  its range) ends the track, which is how a simulator detects a path leaving the workspace;
  a joint step over ``MAX_JUMP_DEG`` between samples (``first_jump``) is a wrist flip the arm
  cannot follow. ``path_times`` is the controller's sampling grid (every 4 ms).

Not modelled: the controller's internal speed limiting near singularities, jerk limits,
path blending (CNT), and servo lag; ``duration`` is the commanded profile's length plus the
settling.
"""

from .cartesian_motion import ARC_KINDS, CartesianMotion, MotionSequence, plan_arc, plan_mvs
from .duration import OPS, duration, plan
from .joint_motion import JointMotion, plan_mov
from .params import MotionParams
from .paths import ArcPath, LinePath, OrientationKeys
from .profile import TrapezoidProfile
from .timing import MotionTiming, TimedRV2A, load_timing, timed_arm, timing_of
from .tracking import GRID_STEP_S, MAX_JUMP_DEG, JointTrack, path_points, path_times, track_joints

__all__ = [
    "ARC_KINDS",
    "GRID_STEP_S",
    "MAX_JUMP_DEG",
    "OPS",
    "ArcPath",
    "CartesianMotion",
    "JointMotion",
    "JointTrack",
    "LinePath",
    "MotionParams",
    "MotionSequence",
    "MotionTiming",
    "OrientationKeys",
    "TimedRV2A",
    "TrapezoidProfile",
    "duration",
    "load_timing",
    "path_points",
    "path_times",
    "plan",
    "plan_arc",
    "plan_mov",
    "plan_mvs",
    "timed_arm",
    "timing_of",
    "track_joints",
]
