"""The compiled envelope check: every capsule of the arm and hand, pose by pose, against
every volume, stopping at the first pose that breaks one.

Why compiled: a path is a few dozen to a few thousand poses of 5 + 17 x postures capsules,
checked on the arm server's event loop before every move; in numpy the temporaries cost
about 35 us a pose, here it is about 1 us. Scalars only in the inner loops (see
_kernel_common); ``cache=True`` keeps the machine code between runs.

Volumes are packed as a kind and six parameters each (``KIND_*``, see `pack_volume` in
check.py): a half-space n·x < h (n, h), a box (lo, hi), a vertical cylinder (cx, cy, r,
z_lo, z_hi) and the workspace box (lo, hi), whose outside is what is kept out."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .volume_kinds import KIND_BOX, KIND_HALF_SPACE, KIND_WORKSPACE

# A capsule near a box or cylinder is sampled at most this finely along its axis.
MAX_SAMPLES = 128
ARM_SEGMENTS = 5


@njit(cache=True, error_model="numpy")
def clearance(kind, p, x, y, z):
    """How far the point is from entering the volume (negative inside)."""
    if kind == KIND_HALF_SPACE:
        return p[0] * x + p[1] * y + p[2] * z - p[3]
    if kind == KIND_WORKSPACE:
        return min(x - p[0], p[3] - x, y - p[1], p[4] - y, z - p[2], p[5] - z)
    if kind == KIND_BOX:
        dx = max(p[0] - x, x - p[3], 0.0)
        dy = max(p[1] - y, y - p[4], 0.0)
        dz = max(p[2] - z, z - p[5], 0.0)
        distance = math.sqrt(dx * dx + dy * dy + dz * dz)
        if distance > 0.0:
            return distance
        depth = min(x - p[0], p[3] - x, y - p[1], p[4] - y, z - p[2], p[5] - z)
        return -max(depth, 0.0)
    radial = math.hypot(x - p[0], y - p[1]) - p[2]
    axial = max(p[3] - z, z - p[4])
    if radial > 0.0 or axial > 0.0:
        r, a = max(radial, 0.0), max(axial, 0.0)
        return math.sqrt(r * r + a * a)
    return max(radial, axial)


@njit(cache=True, error_model="numpy")
def segment_clearance(kind, p, ax, ay, az, bx, by, bz, radius, reach):
    """A lower bound of the segment's least clearance: exact where the volume's clearance
    is concave along a line (half-space, workspace: an end is nearest); elsewhere from
    samples every half radius, the clearance changing by at most the distance moved, so
    half the spacing is subtracted. Refined only when the crude bound is within `reach`."""
    if kind in (KIND_HALF_SPACE, KIND_WORKSPACE):
        return min(clearance(kind, p, ax, ay, az), clearance(kind, p, bx, by, bz))
    ux, uy, uz = bx - ax, by - ay, bz - az
    length = math.sqrt(ux * ux + uy * uy + uz * uz)
    bound = clearance(kind, p, ax + 0.5 * ux, ay + 0.5 * uy, az + 0.5 * uz) - 0.5 * length
    if bound >= reach:
        return bound
    count = min(MAX_SAMPLES, max(2, math.ceil(length / (0.5 * radius)) + 1))
    fine = np.inf
    for k in range(count):
        t = k / (count - 1)
        fine = min(fine, clearance(kind, p, ax + t * ux, ay + t * uy, az + t * uz))
    return max(bound, fine - 0.5 * length / (count - 1))


@njit(cache=True, error_model="numpy")
def _times(A, B, C):
    """C = A @ B for 4x4 (C must not be A or B)."""
    for i in range(4):
        for j in range(4):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j] + A[i, 3] * B[3, j]


@njit(cache=True, error_model="numpy")
def _dh_into(alpha, a, theta, d, D):
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    D[0, 0], D[0, 1], D[0, 2], D[0, 3] = ct, -st, 0.0, a
    D[1, 0], D[1, 1], D[1, 2], D[1, 3] = st * ca, ct * ca, -sa, -sa * d
    D[2, 0], D[2, 1], D[2, 2], D[2, 3] = st * sa, ct * sa, ca, ca * d
    D[3, 0], D[3, 1], D[3, 2], D[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True, error_model="numpy")
def segment_ends(q, dh, base, flange_palm, flange, hand_a, hand_b, ends_a, ends_b):
    """Every capsule's segment ends in the world for one joint vector q (degrees): the arm's
    five links (shoulder, upper arm, elbow, forearm, wrist), then the hand's segments given
    in the palm frame. `dh` rows are (alpha rad, a, d, theta offset deg) per joint;
    `flange_palm` = flange @ handhub."""
    T = base.copy()
    N = np.empty((4, 4))
    D = np.empty((4, 4))
    points = np.empty((6, 3))
    for i in range(6):
        _dh_into(dh[i, 0], dh[i, 1], math.radians(q[i] + dh[i, 3]), dh[i, 2], D)
        _times(T, D, N)
        # Element by element: a slice assignment would make numba compile its formatted
        # shape-mismatch error (string code, seconds of compile on an empty cache).
        for r in range(4):
            for c in range(4):
                T[r, c] = N[r, c]
        if i == 2:  # the elbow offset point, a3 along frame 3's x
            for r in range(3):
                points[3, r] = T[r, 0] * dh[3, 1] + T[r, 3]
        if i < 3:
            for r in range(3):
                points[i, r] = T[r, 3]
        elif i == 3:
            for r in range(3):
                points[4, r] = T[r, 3]
    _times(T, flange, N)
    for r in range(3):
        points[5, r] = N[r, 3]
    for s in range(ARM_SEGMENTS):
        for r in range(3):
            ends_a[s, r] = points[s, r]
            ends_b[s, r] = points[s + 1, r]
    _times(T, flange_palm, N)  # the palm frame in the world
    for h in range(hand_a.shape[0]):
        s = ARM_SEGMENTS + h
        for r in range(3):
            ends_a[s, r] = N[r, 0] * hand_a[h, 0] + N[r, 1] * hand_a[h, 1] + N[r, 2] * hand_a[h, 2] + N[r, 3]
            ends_b[s, r] = N[r, 0] * hand_b[h, 0] + N[r, 1] * hand_b[h, 1] + N[r, 2] * hand_b[h, 2] + N[r, 3]


@njit(cache=True, error_model="numpy")
def first_violation(q, dh, base, flange_palm, flange, hand_a, hand_b, radius, reach, kinds, params, found):
    """The index of the first pose of q (N, 6) where a capsule comes within its `reach` of a
    volume, or -1. Then `found` = (segment, volume, shortfall): at that pose, the first
    volume (in order) that is entered, and its deepest capsule."""
    segments = ARM_SEGMENTS + hand_a.shape[0]
    ends_a = np.empty((segments, 3))
    ends_b = np.empty((segments, 3))
    for n in range(q.shape[0]):
        segment_ends(q[n], dh, base, flange_palm, flange, hand_a, hand_b, ends_a, ends_b)
        for v in range(kinds.shape[0]):
            deepest, worst = -1, 0.0
            for s in range(segments):
                shortfall = reach[s] - segment_clearance(kinds[v], params[v], ends_a[s, 0], ends_a[s, 1], ends_a[s, 2],
                                                         ends_b[s, 0], ends_b[s, 1], ends_b[s, 2], radius[s], reach[s])
                if shortfall > worst:
                    deepest, worst = s, shortfall
            if deepest >= 0:
                found[0], found[1], found[2] = deepest, v, worst
                return n
    return -1


@njit(cache=True, error_model="numpy")
def segment_clearances(kind, p, a, b, radius, reach, out):
    """segment_clearance for segments a, b (K, 3) with radius, reach (K,), into out (K,)."""
    for k in range(a.shape[0]):
        out[k] = segment_clearance(kind, p, a[k, 0], a[k, 1], a[k, 2], b[k, 0], b[k, 1], b[k, 2], radius[k], reach[k])
