"""Compiled forward kinematics of the arm (see _arm_params for the parameter layout)."""

from __future__ import annotations

from numba import njit, prange

from ._arm_fk_core import fk_core

# The one formula (plain Python, see _arm_fk_core), compiled; cached like the others.
_fk_core = njit(cache=True, error_model="numpy")(fk_core)


@njit(cache=True, error_model="numpy")
def fk_serial(q, K, T, flags):
    for n in range(q.shape[0]):
        flags[n] = _fk_core(q[n, 0], q[n, 1], q[n, 2], q[n, 3], q[n, 4], q[n, 5], K, T[n])


@njit(cache=True, error_model="numpy", parallel=True)
def fk_parallel(q, K, T, flags):
    for n in prange(q.shape[0]):
        flags[n] = _fk_core(q[n, 0], q[n, 1], q[n, 2], q[n, 3], q[n, 4], q[n, 5], K, T[n])


@njit(cache=True, error_model="numpy")
def fk_one_into(q, K, T):
    """FL1 of one joint vector q (6,), its pose written into T (4, 4): the single-pose fast
    path (a call unboxes three arrays and boxes an int, nothing else)."""
    return _fk_core(q[0], q[1], q[2], q[3], q[4], q[5], K, T)
