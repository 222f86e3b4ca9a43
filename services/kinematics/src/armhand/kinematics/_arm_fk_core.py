"""The arm's forward kinematics of one joint vector, in scalars: plain Python that the FK
kernels compile (_arm_fk_kernels) and that also runs as it is, uncompiled, about ten times
slower, while a service's kernels are still loading in the background (see RV2A.fk). One
formula for both.

numba's cache checks only the source file of the kernel it caches: after editing this file,
touch _arm_fk_kernels.py and _arm_pose_cfuncs.py too (or clear the cache), as for every
helper a kernel calls from another module (tests/kinematics/test_single_pose_calls.py fails
if the single-pose cfunc kept an old formula). See _arm_params for the parameter layout.
"""

from __future__ import annotations

import math

from ._arm_params import _D2R, K_POST, K_PRE


def fk_core(q0, q1, q2, q3, q4, q5, K, T):
    """Tool pose of one joint vector into T (4, 4); returns FL1. K: P, pre, post flattened
    (_arm_params.pack_frames; ``K[K_POST + 4 * i + j]`` is post[i, j])."""
    P = K  # K starts with the parameter vector P
    t1 = (q0 + P[5]) * _D2R
    t2 = (q1 + P[6]) * _D2R
    t3 = (q2 + P[7]) * _D2R
    t4 = (q3 + P[8]) * _D2R
    t5 = (q4 + P[9]) * _D2R
    t6 = (q5 + P[10]) * _D2R
    a1, a2, a3, d1, d4 = P[0], P[1], P[2], P[3], P[4]
    c1, s1 = math.cos(t1), math.sin(t1)
    c2, s2 = math.cos(t2), math.sin(t2)
    c3, s3 = math.cos(t3), math.sin(t3)
    # cos/sin(t2 + t3) by the angle-sum identities: two transcendental calls fewer, within an ulp.
    c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
    c4, s4 = math.cos(t4), math.sin(t4)
    c5, s5 = math.cos(t5), math.sin(t5)
    c6, s6 = math.cos(t6), math.sin(t6)
    # Wrist centre: in the plane of links 2-3 (x along frame 1's x, y downwards).
    xp = a2 * c2 + a3 * c23 - d4 * s23
    yp = a2 * s2 + a3 * s23 + d4 * c23
    reach = a1 + xp  # wrist x in frame {1}
    wx, wy, wz = c1 * reach, s1 * reach, d1 - yp
    # 0R3 = Rz(t1) Rx(-90) Rz(t23).
    a00, a01, a02 = c1 * c23, -c1 * s23, -s1
    a10, a11, a12 = s1 * c23, -s1 * s23, c1
    a20, a21, a22 = -s23, -c23, 0.0
    # 3R6 (derived from the three wrist link transforms).
    b00 = c4 * c5 * c6 - s4 * s6
    b01 = -c4 * c5 * s6 - s4 * c6
    b02 = -c4 * s5
    b10, b11, b12 = s5 * c6, -s5 * s6, c5
    b20 = -s4 * c5 * c6 - c4 * s6
    b21 = s4 * c5 * s6 - c4 * c6
    b22 = s4 * s5
    r00 = a00 * b00 + a01 * b10 + a02 * b20
    r01 = a00 * b01 + a01 * b11 + a02 * b21
    r02 = a00 * b02 + a01 * b12 + a02 * b22
    r10 = a10 * b00 + a11 * b10 + a12 * b20
    r11 = a10 * b01 + a11 * b11 + a12 * b21
    r12 = a10 * b02 + a11 * b12 + a12 * b22
    r20 = a20 * b00 + a21 * b10 + a22 * b20
    r21 = a20 * b01 + a21 * b11 + a22 * b21
    r22 = a20 * b02 + a21 * b12 + a22 * b22
    # M = 0_6 · post
    m00 = r00 * K[K_POST + 0] + r01 * K[K_POST + 4] + r02 * K[K_POST + 8]
    m01 = r00 * K[K_POST + 1] + r01 * K[K_POST + 5] + r02 * K[K_POST + 9]
    m02 = r00 * K[K_POST + 2] + r01 * K[K_POST + 6] + r02 * K[K_POST + 10]
    m03 = r00 * K[K_POST + 3] + r01 * K[K_POST + 7] + r02 * K[K_POST + 11] + wx
    m10 = r10 * K[K_POST + 0] + r11 * K[K_POST + 4] + r12 * K[K_POST + 8]
    m11 = r10 * K[K_POST + 1] + r11 * K[K_POST + 5] + r12 * K[K_POST + 9]
    m12 = r10 * K[K_POST + 2] + r11 * K[K_POST + 6] + r12 * K[K_POST + 10]
    m13 = r10 * K[K_POST + 3] + r11 * K[K_POST + 7] + r12 * K[K_POST + 11] + wy
    m20 = r20 * K[K_POST + 0] + r21 * K[K_POST + 4] + r22 * K[K_POST + 8]
    m21 = r20 * K[K_POST + 1] + r21 * K[K_POST + 5] + r22 * K[K_POST + 9]
    m22 = r20 * K[K_POST + 2] + r21 * K[K_POST + 6] + r22 * K[K_POST + 10]
    m23 = r20 * K[K_POST + 3] + r21 * K[K_POST + 7] + r22 * K[K_POST + 11] + wz
    # T = pre · M
    for i in range(3):
        r = K_PRE + 4 * i
        p0, p1, p2, p3 = K[r], K[r + 1], K[r + 2], K[r + 3]
        T[i, 0] = p0 * m00 + p1 * m10 + p2 * m20
        T[i, 1] = p0 * m01 + p1 * m11 + p2 * m21
        T[i, 2] = p0 * m02 + p1 * m12 + p2 * m22
        T[i, 3] = p0 * m03 + p1 * m13 + p2 * m23 + p3
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0
    # FL1: right = wrist at +x of frame {1}; above = wrist at +y of frame {2}
    # (y2 = a3 s3 + d4 c3); non-flip = q5 > 0.
    flag = 0
    if reach > 0.0:
        flag += 4
    if a3 * s3 + d4 * c3 > 0.0:
        flag += 2
    if q4 > 0.0:
        flag += 1
    return flag
