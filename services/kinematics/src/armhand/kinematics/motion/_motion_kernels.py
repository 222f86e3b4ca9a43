"""Compiled pieces of the motion model: the trapezoid's position, a straight line's poses,
and keeping one posture along a sampled path.

Why compiled: every MVS and arc is followed through IK before the server sends a byte, and
the simulator samples moves as they run. In numpy each of these is a dozen calls with their
temporaries; on the dozen-pose paths of a short move that overhead was most of a move's
reply time. Scalars in a loop keep the cost at microseconds (same choices as the arm
kernels: cached machine code, IEEE arithmetic, numpy's error model)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._rotation_kernels import rotation_into, slerp_into


@njit(cache=True, error_model="numpy")
def trapezoid_positions(t, out, distance, peak, t1, t2, t3, total):
    """Distance travelled at each time of `t`: ramp up in t1, cruise for t2 at `peak`, ramp
    down in t3 (see TrapezoidProfile), clamped to [0, distance]; NaN stays NaN."""
    for i in range(t.shape[0]):
        ti = t[i]
        if distance == 0.0:
            out[i] = 0.0
            continue
        if ti <= 0:
            x = 0.0
        elif ti < t1:
            x = 0.5 * peak / t1 * (ti * ti)
        elif ti < t1 + t2:
            x = 0.5 * peak * t1 + peak * (ti - t1)
        else:
            remaining = total - ti
            if remaining < 0.0:
                remaining = 0.0
            x = distance - (0.5 * peak / t3 * (remaining * remaining) if t3 > 0 else 0.0)
        if ti >= total:
            x = distance
        if x < 0.0:
            x = 0.0
        elif x > distance:
            x = distance
        out[i] = x


@njit(cache=True, error_model="numpy")
def line_poses(p0, p1, q0, q1, s, out):
    """Poses (n, 4, 4) along the line p0 -> p1 at parameters s (clamped to [0, 1]), the
    orientation slerped from q0 to q1."""
    quaternion = np.empty(4)
    for i in range(s.shape[0]):
        si = s[i]
        if si < 0.0:
            si = 0.0
        elif si > 1.0:
            si = 1.0
        slerp_into(q0, q1, si, quaternion)
        rotation_into(quaternion, out[i])
        for k in range(3):
            out[i, k, 3] = p0[k] + si * (p1[k] - p0[k])
            out[i, 3, k] = 0.0
        out[i, 3, 3] = 1.0


@njit(cache=True, error_model="numpy")
def keep_posture(solutions, flag, q_start, multi_turn, lower, upper, max_step, q):
    """Joints q (n, 6) of posture `flag` from all-posture IK `solutions` (n, 8, 6), the
    multi-turn joints continued from q_start (numpy.unwrap's rule, period 360) and checked
    against their limits. Returns the first sample the arm cannot follow, from which on
    every row of q is NaN, and the first sample before it that a joint reaches by a step
    over `max_step` degrees from the previous one (the first step counted from q_start);
    each is n if there is none."""
    n = solutions.shape[0]
    first_bad = n
    for i in range(n):
        for j in range(6):
            q[i, j] = solutions[i, flag, j]
        if first_bad == n and math.isnan(q[i, 0]):
            first_bad = i
    first_invalid = first_bad
    for j in range(6):
        if not multi_turn[j]:
            continue
        previous = q_start[j]
        correction = 0.0
        for i in range(first_bad):
            value = q[i, j]
            step = value - previous
            wrapped = (step + 180.0) % 360.0 - 180.0
            if wrapped == -180.0 and step > 0:
                wrapped = 180.0
            if abs(step) >= 180.0:
                correction += wrapped - step
            previous = value
            q[i, j] = value + correction
            if (q[i, j] < lower[j] - 1e-9 or q[i, j] > upper[j] + 1e-9) and i < first_invalid:
                first_invalid = i
    for i in range(first_invalid, n):
        for j in range(6):
            q[i, j] = np.nan
    first_jump = n
    for i in range(1, first_invalid):
        for j in range(6):
            previous = q_start[j] if i == 1 else q[i - 1, j]
            if abs(q[i, j] - previous) > max_step:
                first_jump = i
                break
        if first_jump < n:
            break
    return first_invalid, first_jump
