"""The arm kernels' parameter vector and tolerances (plain Python: no numba needed to build them).

Parameter vector ``P`` (built by ``pack_params``), all lengths in mm, angles in degrees:
  0 a1, 1 a2, 2 a3, 3 d1, 4 d4, 5..10 theta offsets, 11..16 lower, 17..22 upper,
  23 L = hypot(a3, d4) (effective elbow link), 24 phi = atan2(d4, a3) in rad.
The single-pose kernels read one vector ``K`` = ``P`` then ``pre`` and ``post`` flattened
(``pack_frames``): one array to unbox per call instead of three.
"""

from __future__ import annotations

import math

import numpy as np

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


# Offsets of ``pre`` and ``post`` (4x4 each, row-major) in the single-pose vector K.
K_PRE = N_PARAMS
K_POST = N_PARAMS + 16
N_SINGLE = N_PARAMS + 32


def pack_frames(P: np.ndarray, pre: np.ndarray, post: np.ndarray) -> np.ndarray:
    """The single-pose kernels' vector K: P, then pre and post row-major."""
    return np.concatenate([P, np.asarray(pre, dtype=np.float64).ravel(), np.asarray(post, dtype=np.float64).ravel()])
