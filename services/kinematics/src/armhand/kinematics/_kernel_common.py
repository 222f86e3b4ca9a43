"""Shared pieces of the compiled arm kernels: the parameter vector, tolerances, angle helpers.

Why numba: the IK is ~35 transcendental calls per pose in eight branches; numpy would
allocate a temporary per branch and per step and cannot get near the 1.35 M poses/s target.
The kernels are written in scalars (no small temporary arrays) so LLVM keeps everything in
registers; ``cache=True`` stores the machine code next to these files, so only the first run
on a machine pays the compile; ``fastmath`` stays off because the IK's accuracy contract
(1e-6 mm / 1e-9 rad) relies on IEEE rounding of atan2/sqrt near the singularities;
``error_model="numpy"`` drops Python's division-by-zero checks from the inner loops.

Parameter vector ``P`` (built by ``pack_params``), all lengths in mm, angles in degrees:
  0 a1, 1 a2, 2 a3, 3 d1, 4 d4, 5..10 theta offsets, 11..16 lower, 17..22 upper,
  23 L = hypot(a3, d4) (effective elbow link), 24 phi = atan2(d4, a3) in rad.
``pre`` / ``post`` are the 4x4 transforms around the DH chain: for FK ``pre = W_0`` and
``post = {6}g{F} · F_T``; for IK their inverses.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

_D2R = math.pi / 180.0
_R2D = 180.0 / math.pi

# Joint limits are checked with this slack (degrees), and a value inside the slack is
# clamped onto the limit: a pose exactly on a limit must not be lost to rounding, and the
# clamp moves the tool by < 2e-8 mm / 2e-11 rad.
LIMIT_TOL_DEG = 1e-9
# Cosines this close outside [-1, 1] are rounding (the elbow on the reach boundary) and
# are clipped; the point is at most ~1e-9 mm out of reach, well inside the accuracy contract.
COS_TOL = 1e-12
# Near q5 = 0 the split of a rotation between J4 and J6 is ill-conditioned. Moving J4 by
# d (rad) and re-solving J6 exactly changes the orientation by about |d sin q5|, so J4 may
# be clamped onto its limit when that product stays below this (rad).
WRIST_CLAMP_ORIENTATION_TOL = 1e-11
# A target whose rotation is not orthonormal to this tolerance has no exact solution.
ORTHONORMAL_TOL = 1e-9

N_PARAMS = 25


def pack_params(a1, a2, a3, d1, d4, theta_offset, lower, upper) -> np.ndarray:
    """The float64 parameter vector the kernels read (see the module docstring)."""
    P = np.empty(N_PARAMS)
    P[0:5] = (a1, a2, a3, d1, d4)
    P[5:11] = theta_offset
    P[11:17] = lower
    P[17:23] = upper
    P[23] = math.hypot(a3, d4)
    P[24] = math.atan2(d4, a3)
    return P


@njit(cache=True, error_model="numpy")
def _wrap_deg(x):
    return x - 360.0 * math.floor((x + 180.0) / 360.0)


@njit(cache=True, error_model="numpy")
def _fit_limit(q, lo, hi):
    """q clamped onto [lo, hi] if within LIMIT_TOL_DEG of it, NaN if further out."""
    if q < lo:
        return lo if q >= lo - LIMIT_TOL_DEG else math.nan
    if q > hi:
        return hi if q <= hi + LIMIT_TOL_DEG else math.nan
    return q


@njit(cache=True, error_model="numpy")
def _xyzabc_to_matrix_into(v, M):
    a, b, c = v[3] * _D2R, v[4] * _D2R, v[5] * _D2R
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    M[0, 0] = cc * cb
    M[0, 1] = cc * sb * sa - sc * ca
    M[0, 2] = cc * sb * ca + sc * sa
    M[1, 0] = sc * cb
    M[1, 1] = sc * sb * sa + cc * ca
    M[1, 2] = sc * sb * ca - cc * sa
    M[2, 0] = -sb
    M[2, 1] = cb * sa
    M[2, 2] = cb * ca
    M[0, 3], M[1, 3], M[2, 3] = v[0], v[1], v[2]
    M[3, 0], M[3, 1], M[3, 2], M[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True, error_model="numpy")
def xyzabc_to_matrix_one(v, M):
    _xyzabc_to_matrix_into(v, M)


@njit(cache=True, error_model="numpy", parallel=True)
def xyzabc_to_matrix_batch(V, Ms):
    for n in prange(V.shape[0]):
        _xyzabc_to_matrix_into(V[n], Ms[n])
