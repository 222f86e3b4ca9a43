"""Picking one IK solution the way the controller does (compiled; see RV2A.ik_best)."""

from __future__ import annotations

import math

from numba import njit

from ._kernel_common import LIMIT_TOL_DEG


@njit(cache=True, error_model="numpy")
def _nearest_turn(value, reference, lo, hi):
    """value, or value +- 360 if that stays in [lo, hi] and is nearer to reference."""
    best = value
    for shift in (-360.0, 360.0):
        candidate = value + shift
        if lo - LIMIT_TOL_DEG <= candidate <= hi + LIMIT_TOL_DEG and abs(candidate - reference) < abs(best - reference):
            best = min(max(candidate, lo), hi)
    return best


@njit(cache=True, error_model="numpy")
def choose_solution(solutions, q_now, want, lower, upper, out):
    """Row of ``solutions`` (8, 6) to move to from ``q_now``; -1 if none. Writes it to ``out``.

    ``want`` is the FL1 asked for, or -1 for least joint travel (smallest max |dq|, then
    smallest sum |dq|, then lowest FL1).
    """
    best_row = -1
    best_max = math.inf
    best_sum = math.inf
    for row in range(8):
        if want >= 0 and row != want:
            continue
        if math.isnan(solutions[row, 0]):
            continue
        worst = 0.0
        total = 0.0
        for j in range(6):
            d = abs(_nearest_turn(solutions[row, j], q_now[j], lower[j], upper[j]) - q_now[j])
            worst = max(worst, d)
            total += d
        if worst < best_max or (worst == best_max and total < best_sum):
            best_row, best_max, best_sum = row, worst, total
    if best_row >= 0:
        for j in range(6):
            out[j] = _nearest_turn(solutions[best_row, j], q_now[j], lower[j], upper[j])
    return best_row


@njit(cache=True, error_model="numpy")
def choose_solutions(solutions, q_now, want, lower, upper, out, rows):
    """choose_solution over a batch: solutions (N, 8, 6), q_now (N, 6) -> out (N, 6), rows (N,)."""
    for n in range(solutions.shape[0]):
        rows[n] = choose_solution(solutions[n], q_now[n], want, lower, upper, out[n])
