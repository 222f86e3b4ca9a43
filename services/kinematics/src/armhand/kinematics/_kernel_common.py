"""Shared pieces of the compiled arm kernels: angle helpers and the MELFA-vector matrix (the
parameter vector and tolerances are in _arm_params, which needs no numba).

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

from numba import njit, prange

from ._arm_params import (  # noqa: F401  (re-exported for the kernels)  # noqa: F401
    _D2R,
    _R2D,
    COS_TOL,
    LIMIT_TOL_DEG,
    N_PARAMS,
    ORTHONORMAL_TOL,
    WRIST_CLAMP_ORIENTATION_TOL,
    pack_params,
)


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


@njit(cache=True, error_model="numpy")
def xyzabc_to_matrix_serial(V, Ms):
    for n in range(V.shape[0]):
        _xyzabc_to_matrix_into(V[n], Ms[n])


@njit(cache=True, error_model="numpy", parallel=True)
def xyzabc_to_matrix_batch(V, Ms):
    for n in prange(V.shape[0]):
        _xyzabc_to_matrix_into(V[n], Ms[n])
