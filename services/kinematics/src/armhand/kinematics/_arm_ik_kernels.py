"""Compiled closed-form inverse kinematics of the arm (all eight postures per pose).

Decoupling (the three wrist axes meet at the wrist centre): the wrist centre gives J1
(RIGHT / LEFT), a planar two-link problem in the plane of links 2-3 gives J2, J3
(ABOVE / BELOW), and the wrist rotation ``3_6 = 0_3^T · 0_6`` gives J4..J6 and its flip.
See _arm_params for the parameter layout.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._arm_params import K_POST, K_PRE
from ._kernel_common import (
    _D2R,
    _R2D,
    COS_TOL,
    LIMIT_TOL_DEG,
    ORTHONORMAL_TOL,
    WRIST_CLAMP_ORIENTATION_TOL,
    _fit_limit,
    _wrap_deg,
    _xyzabc_to_matrix_into,
)


@njit(cache=True, error_model="numpy")
def _store_wrist(out, row, q0, q1, q2, t4, t5, t6, P):
    """Write one posture's row (t4..t6 model angles in rad), or leave it NaN if J4..J6 break a limit."""
    q3 = _fit_limit(_wrap_deg(t4 * _R2D - P[8]), P[14], P[20])
    q4 = _fit_limit(_wrap_deg(t5 * _R2D - P[9]), P[15], P[21])
    q5 = _fit_limit(_wrap_deg(t6 * _R2D - P[10]), P[16], P[22])
    if math.isnan(q3) or math.isnan(q4) or math.isnan(q5):
        return
    out[row, 0] = q0
    out[row, 1] = q1
    out[row, 2] = q2
    out[row, 3] = q3
    out[row, 4] = q4
    out[row, 5] = q5


@njit(cache=True, error_model="numpy")
def _clamp_j4(t4, s5, P):
    """Model angle t4 moved onto J4's range if the orientation cost |d sin t5| allows it.

    Returns t4 unchanged when it is inside the range (after wrapping) or too far out.
    """
    q3 = _wrap_deg(t4 * _R2D - P[8])
    lo, hi = P[14], P[20]
    if lo <= q3 <= hi:
        return t4
    excess = (lo - q3) if q3 < lo else (q3 - hi)
    # The other way round the circle may be closer to the range.
    other = 360.0 - (hi - lo) - excess
    target = lo if q3 < lo else hi
    if other < excess:
        excess = other
        target = hi if q3 < lo else lo
    if excess * _D2R * abs(s5) <= WRIST_CLAMP_ORIENTATION_TOL and excess > LIMIT_TOL_DEG:
        return (target + P[8]) * _D2R
    return t4


@njit(cache=True, error_model="numpy")
def _solve_t6(c4, s4, c5, s5, r11, r12, r21, r22, r31, r32):
    """J6's model angle given J4 and J5: from 5R6 = (3R5)^T · 3R6, free of any 1/sin q5."""
    cos6 = c4 * c5 * r11 + s5 * r21 - s4 * c5 * r31
    sin6 = -(c4 * c5 * r12 + s5 * r22 - s4 * c5 * r32)
    return math.atan2(sin6, cos6)


@njit(cache=True, error_model="numpy")
def _wrist(out, row_base, q0, q1, q2, c1, s1, t23, R00, R01, R02, R10, R11, R12, R20, R21, R22, P):
    """The two wrist solutions (non-flip into row_base + 1, flip into row_base)."""
    c23, s23 = math.cos(t23), math.sin(t23)
    # Columns of 0R3 = Rz(t1) Rx(-90) Rz(t23); 3R6 = 0R3^T · R.
    k0x, k0y, k0z = c1 * c23, s1 * c23, -s23
    k1x, k1y, k1z = -c1 * s23, -s1 * s23, -c23
    k2x, k2y = -s1, c1
    r11 = k0x * R00 + k0y * R10 + k0z * R20
    r12 = k0x * R01 + k0y * R11 + k0z * R21
    r13 = k0x * R02 + k0y * R12 + k0z * R22
    r21 = k1x * R00 + k1y * R10 + k1z * R20
    r22 = k1x * R01 + k1y * R11 + k1z * R21
    r23 = k1x * R02 + k1y * R12 + k1z * R22
    r31 = k2x * R00 + k2y * R10
    r32 = k2x * R01 + k2y * R11
    r33 = k2x * R02 + k2y * R12
    # 3R6 has r13 = -c4 s5, r23 = c5, r33 = s4 s5.
    s5 = math.hypot(r13, r33)
    c5 = r23
    t5 = math.atan2(s5, c5)
    if s5 * math.pi <= WRIST_CLAMP_ORIENTATION_TOL:
        # |sin q5| is at rounding level: J4 is free (any value costs < 1e-11 rad), so both
        # wrist rows take J4 = 0 rather than whatever atan2 makes of noise. Exactly 0 is a
        # flip posture only (q5 <= 0), so the non-flip row then stays NaN.
        t4 = P[8] * _D2R
        c4, s4 = math.cos(t4), math.sin(t4)
        if s5 > 0.0:
            t6 = _solve_t6(c4, s4, c5, s5, r11, r12, r21, r22, r31, r32)
            _store_wrist(out, row_base + 1, q0, q1, q2, t4, t5, t6, P)
        t6 = _solve_t6(c4, s4, c5, -s5, r11, r12, r21, r22, r31, r32)
        _store_wrist(out, row_base, q0, q1, q2, t4, -t5, t6, P)
    else:
        t4 = math.atan2(r33, -r13)
        c4, s4 = -r13 / s5, r33 / s5
        t6 = _solve_t6(c4, s4, c5, s5, r11, r12, r21, r22, r31, r32)
        # Non-flip (q5 > 0).
        t4n = _clamp_j4(t4, s5, P)
        t6n = t6 if t4n == t4 else _solve_t6(math.cos(t4n), math.sin(t4n), c5, s5, r11, r12, r21, r22, r31, r32)
        _store_wrist(out, row_base + 1, q0, q1, q2, t4n, t5, t6n, P)
        # Flip: (t4 + 180, -t5, t6 + 180).
        t4f = t4 + math.pi
        t4fc = _clamp_j4(t4f, s5, P)
        if t4fc == t4f:
            t6f = t6 + math.pi
        else:
            t6f = _solve_t6(math.cos(t4fc), math.sin(t4fc), c5, -s5, r11, r12, r21, r22, r31, r32)
        _store_wrist(out, row_base, q0, q1, q2, t4fc, -t5, t6f, P)


@njit(cache=True, error_model="numpy")
def _ik_core(M, K, out):
    """All eight postures of the pose M (4x4, tool in world) into out (8x6), NaN where none.
    K: P, A = W_0^-1, B = ({6}g{F} · F_T)^-1 flattened (_arm_params.pack_frames)."""
    for row in range(8):
        for j in range(6):
            out[row, j] = math.nan
    # Reject a rotation that is not orthonormal: no joint vector reproduces it.
    ax, ay, az = M[0, 0], M[1, 0], M[2, 0]
    bx, by, bz = M[0, 1], M[1, 1], M[2, 1]
    cx, cy, cz = M[0, 2], M[1, 2], M[2, 2]
    tol = ORTHONORMAL_TOL
    if (
        abs(ax * ax + ay * ay + az * az - 1.0) > tol
        or abs(bx * bx + by * by + bz * bz - 1.0) > tol
        or abs(ax * bx + ay * by + az * bz) > tol
        or abs(ay * bz - az * by - cx) > tol
        or abs(az * bx - ax * bz - cy) > tol
        or abs(ax * by - ay * bx - cz) > tol
    ):
        return
    # Wrist frame 0_6 = A · M · B  (A = W_0^-1, B = ({6}g{F} · F_T)^-1), in scalars.
    g00 = K[K_PRE + 0] * M[0, 0] + K[K_PRE + 1] * M[1, 0] + K[K_PRE + 2] * M[2, 0]
    g01 = K[K_PRE + 0] * M[0, 1] + K[K_PRE + 1] * M[1, 1] + K[K_PRE + 2] * M[2, 1]
    g02 = K[K_PRE + 0] * M[0, 2] + K[K_PRE + 1] * M[1, 2] + K[K_PRE + 2] * M[2, 2]
    g03 = K[K_PRE + 0] * M[0, 3] + K[K_PRE + 1] * M[1, 3] + K[K_PRE + 2] * M[2, 3] + K[K_PRE + 3]
    g10 = K[K_PRE + 4] * M[0, 0] + K[K_PRE + 5] * M[1, 0] + K[K_PRE + 6] * M[2, 0]
    g11 = K[K_PRE + 4] * M[0, 1] + K[K_PRE + 5] * M[1, 1] + K[K_PRE + 6] * M[2, 1]
    g12 = K[K_PRE + 4] * M[0, 2] + K[K_PRE + 5] * M[1, 2] + K[K_PRE + 6] * M[2, 2]
    g13 = K[K_PRE + 4] * M[0, 3] + K[K_PRE + 5] * M[1, 3] + K[K_PRE + 6] * M[2, 3] + K[K_PRE + 7]
    g20 = K[K_PRE + 8] * M[0, 0] + K[K_PRE + 9] * M[1, 0] + K[K_PRE + 10] * M[2, 0]
    g21 = K[K_PRE + 8] * M[0, 1] + K[K_PRE + 9] * M[1, 1] + K[K_PRE + 10] * M[2, 1]
    g22 = K[K_PRE + 8] * M[0, 2] + K[K_PRE + 9] * M[1, 2] + K[K_PRE + 10] * M[2, 2]
    g23 = K[K_PRE + 8] * M[0, 3] + K[K_PRE + 9] * M[1, 3] + K[K_PRE + 10] * M[2, 3] + K[K_PRE + 11]
    R00 = g00 * K[K_POST + 0] + g01 * K[K_POST + 4] + g02 * K[K_POST + 8]
    R01 = g00 * K[K_POST + 1] + g01 * K[K_POST + 5] + g02 * K[K_POST + 9]
    R02 = g00 * K[K_POST + 2] + g01 * K[K_POST + 6] + g02 * K[K_POST + 10]
    R10 = g10 * K[K_POST + 0] + g11 * K[K_POST + 4] + g12 * K[K_POST + 8]
    R11 = g10 * K[K_POST + 1] + g11 * K[K_POST + 5] + g12 * K[K_POST + 9]
    R12 = g10 * K[K_POST + 2] + g11 * K[K_POST + 6] + g12 * K[K_POST + 10]
    R20 = g20 * K[K_POST + 0] + g21 * K[K_POST + 4] + g22 * K[K_POST + 8]
    R21 = g20 * K[K_POST + 1] + g21 * K[K_POST + 5] + g22 * K[K_POST + 9]
    R22 = g20 * K[K_POST + 2] + g21 * K[K_POST + 6] + g22 * K[K_POST + 10]
    wx = g00 * K[K_POST + 3] + g01 * K[K_POST + 7] + g02 * K[K_POST + 11] + g03
    wy = g10 * K[K_POST + 3] + g11 * K[K_POST + 7] + g12 * K[K_POST + 11] + g13
    wz = g20 * K[K_POST + 3] + g21 * K[K_POST + 7] + g22 * K[K_POST + 11] + g23
    _ik_wrist_frame(R00, R01, R02, R10, R11, R12, R20, R21, R22, wx, wy, wz, K, out)


@njit(cache=True, error_model="numpy")
def _ik_wrist_frame(R00, R01, R02, R10, R11, R12, R20, R21, R22, wx, wy, wz, P, out):
    a1, a2, d1, L, phi = P[0], P[1], P[3], P[23], P[24]
    rho = math.hypot(wx, wy)
    t1_right = math.atan2(wy, wx)
    if rho > 0.0:
        c1r, s1r = wx / rho, wy / rho
    else:
        c1r, s1r = 1.0, 0.0  # wrist on the J1 axis: any J1 works, atan2 gave 0
    y_plane = d1 - wz
    two_a2_L = 2.0 * a2 * L
    for right in (1, 0):
        if right == 1:
            t1, c1, s1, x1 = t1_right, c1r, s1r, rho
        else:
            t1, c1, s1, x1 = t1_right + math.pi, -c1r, -s1r, -rho
        q0_raw = _wrap_deg(t1 * _R2D - P[5])
        q0 = _fit_limit(q0_raw, P[11], P[17])
        if math.isnan(q0):
            continue
        if q0 != q0_raw:  # clamped onto the limit: use the clamped angle downstream
            t1c = (q0 + P[5]) * _D2R
            c1, s1 = math.cos(t1c), math.sin(t1c)
        x_plane = x1 - a1
        cpsi = (x_plane * x_plane + y_plane * y_plane - a2 * a2 - L * L) / two_a2_L
        if cpsi > 1.0:
            if cpsi > 1.0 + COS_TOL:
                continue
            cpsi = 1.0
        elif cpsi < -1.0:
            if cpsi < -1.0 - COS_TOL:
                continue
            cpsi = -1.0
        spsi_abs = math.sqrt((1.0 - cpsi) * (1.0 + cpsi))
        gamma = math.atan2(y_plane, x_plane)
        for above in (1, 0):
            # ABOVE: wrist at +y of frame {2}, y2 = L sin(psi) > 0. At sin(psi) = 0 both
            # elbow solutions coincide and that arm is on the BELOW side (y2 = 0 is not > 0).
            if above == 1:
                if spsi_abs == 0.0:
                    continue
                spsi = spsi_abs
            else:
                spsi = -spsi_abs
            psi = math.atan2(spsi, cpsi)
            t2 = gamma - math.atan2(L * spsi, a2 + L * cpsi)
            t3 = psi - phi
            q1 = _fit_limit(_wrap_deg(t2 * _R2D - P[6]), P[12], P[18])
            q2 = _fit_limit(_wrap_deg(t3 * _R2D - P[7]), P[13], P[19])
            if math.isnan(q1) or math.isnan(q2):
                continue
            # The wrist solves against the (possibly clamped) angles actually returned.
            t23 = (q1 + P[6] + q2 + P[7]) * _D2R
            _wrist(out, 4 * right + 2 * above, q0, q1, q2, c1, s1, t23,
                   R00, R01, R02, R10, R11, R12, R20, R21, R22, P)


@njit(cache=True, error_model="numpy")
def ik_one_into(M, K, out):
    """All eight postures of one 4x4 pose into out (8, 6): the single-pose fast path. K is
    P, A and B in one vector (_arm_params.pack_frames)."""
    _ik_core(M, K, out)


@njit(cache=True, error_model="numpy")
def ik_one_xyzabc_into(v, K, out):
    """ik_one_into of one MELFA vector v (6,)."""
    M = np.empty((4, 4))
    _xyzabc_to_matrix_into(v, M)
    ik_one_into(M, K, out)


@njit(cache=True, error_model="numpy")
def ik_serial(Ms, K, out):
    for n in range(Ms.shape[0]):
        _ik_core(Ms[n], K, out[n])


@njit(cache=True, error_model="numpy", parallel=True)
def ik_parallel(Ms, K, out):
    for n in prange(Ms.shape[0]):
        _ik_core(Ms[n], K, out[n])


