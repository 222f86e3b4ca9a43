"""Compiled quaternion kernels behind `rotations` (flat batches: (n, 3, 3), (n, 4), (n,)).

Why numba here too: every MVS or arc is checked before the wire by sampling its path, a
dozen to a few thousand poses; batched numpy spends ~0.3 ms per call on a dozen poses in
temporaries and dispatch, which a move's reply waits for. Scalars in a loop cost
microseconds at any batch size. Same choices as the arm kernels (_kernel_common): cached
machine code, IEEE arithmetic, numpy's error model."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, error_model="numpy")
def matrices_to_quaternions(R, out):
    """Shepperd's method: the largest of the four squared components comes from the
    diagonal, so no component is divided by a small number; w >= 0."""
    for i in range(R.shape[0]):
        m00, m01, m02 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
        m10, m11, m12 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
        m20, m21, m22 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
        squares = (1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22)
        pick = 0
        for k in range(1, 4):  # the first of equal largest, as argmax picks
            if squares[k] > squares[pick]:
                pick = k
        big = 0.5 * math.sqrt(squares[pick])
        inv = 0.25 / big
        d21, d02, d10 = m21 - m12, m02 - m20, m10 - m01
        s21, s02, s10 = m21 + m12, m02 + m20, m10 + m01
        if pick == 0:
            w, x, y, z = big, d21 * inv, d02 * inv, d10 * inv
        elif pick == 1:
            w, x, y, z = d21 * inv, big, s10 * inv, s02 * inv
        elif pick == 2:
            w, x, y, z = d02 * inv, s10 * inv, big, s21 * inv
        else:
            w, x, y, z = d10 * inv, s02 * inv, s21 * inv, big
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        sign = -1.0 if w / norm < 0.0 else 1.0
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = sign * w / norm, sign * x / norm, sign * y / norm, sign * z / norm


@njit(cache=True, error_model="numpy")
def rotation_into(q, R):
    """One unit quaternion (4,) -> its rotation written into R (3, 3) (or a 4x4's top left)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True, error_model="numpy")
def quaternions_to_matrices(q, out):
    for i in range(q.shape[0]):
        rotation_into(q[i], out[i])


@njit(cache=True, error_model="numpy")
def quaternion_angles(q0, q1, out):
    """The quaternions are 2*beta apart on the unit sphere with beta = angle / 4; from the
    chord lengths, 4*atan2(|q1 - q0|, |q1 + q0|) stays accurate for tiny angles (acos does not)."""
    for i in range(q0.shape[0]):
        dot = q0[i, 0] * q1[i, 0] + q0[i, 1] * q1[i, 1] + q0[i, 2] * q1[i, 2] + q0[i, 3] * q1[i, 3]
        sign = -1.0 if dot < 0.0 else 1.0
        minus = 0.0
        plus = 0.0
        for k in range(4):
            a, b = sign * q0[i, k], q1[i, k]
            minus += (b - a) * (b - a)
            plus += (b + a) * (b + a)
        out[i] = 4.0 * math.atan2(math.sqrt(minus), math.sqrt(plus))


@njit(cache=True, error_model="numpy")
def slerp_into(q0, q1, t, out):
    """One slerp (4,) at `t`: rotation about one fixed axis at a constant rate, the short way round."""
    dot = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3]
    sign = -1.0 if dot < 0.0 else 1.0
    half_angle = math.acos(min(1.0, abs(dot)))
    sin_half = math.sin(half_angle)
    if sin_half < 1e-9:
        w0, w1 = 1.0 - t, t
    else:
        w0, w1 = math.sin((1.0 - t) * half_angle) / sin_half, math.sin(t * half_angle) / sin_half
    norm = 0.0
    for k in range(4):
        out[k] = w0 * q0[k] + w1 * sign * q1[k]
        norm += out[k] * out[k]
    norm = math.sqrt(norm)
    for k in range(4):
        out[k] /= norm


@njit(cache=True, error_model="numpy")
def slerps(q0, q1, s, out):
    for i in range(q0.shape[0]):
        slerp_into(q0[i], q1[i], s[i], out[i])
