"""A small Levenberg-Marquardt solver for the timing fit (numpy only).

Why not scipy: the kinematics library keeps its dependencies to numpy and numba, and the
fit has a handful of unknowns and a few hundred residuals, which a damped Gauss-Newton loop
with a finite-difference Jacobian solves in milliseconds."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# Relative step of the finite differences: residuals are piecewise smooth (a trapezoid's
# segments), so a small step keeps samples on the side of a kink they are on.
_STEP = 1e-6


@dataclass(frozen=True)
class LeastSquares:
    x: FloatArray
    cost: float  # sum of squared residuals at x
    jacobian: FloatArray  # at x
    iterations: int

    def determined(self, tolerance: float = 1e-9) -> NDArray[np.bool_]:
        """Which unknowns the residuals depend on at all (a zero column: not measured)."""
        norms = np.linalg.norm(self.jacobian, axis=0)
        return norms > tolerance * max(1.0, float(norms.max(initial=0.0)))


def jacobian(residuals: Callable[[FloatArray], FloatArray], x: FloatArray, r0: FloatArray) -> FloatArray:
    J = np.empty((r0.size, x.size))
    for k in range(x.size):
        h = _STEP * max(1.0, abs(float(x[k])))
        shifted = x.copy()
        shifted[k] += h
        J[:, k] = (residuals(shifted) - r0) / h
    return J


def levenberg_marquardt(residuals: Callable[[FloatArray], FloatArray], x0: FloatArray, *,
                        lower: FloatArray, upper: FloatArray, max_iterations: int = 100,
                        tolerance: float = 1e-12) -> LeastSquares:
    """Minimise |residuals(x)|^2 from x0, x kept within [lower, upper]; unknowns the residuals
    do not depend on stay where they started."""
    x = np.clip(np.asarray(x0, dtype=np.float64), lower, upper)
    r = residuals(x)
    cost = float(r @ r)
    damping = 1e-3
    J = jacobian(residuals, x, r)
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 - the count is returned
        active = np.linalg.norm(J, axis=0) > 0
        if not active.any():
            break
        Ja = J[:, active]
        normal = Ja.T @ Ja
        gradient = Ja.T @ r
        improved = False
        while damping < 1e12:
            step = np.linalg.solve(normal + damping * np.diag(np.diag(normal) + 1e-12), -gradient)
            candidate = x.copy()
            candidate[active] = np.clip(x[active] + step, lower[active], upper[active])
            r_new = residuals(candidate)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                converged = cost - cost_new <= tolerance * max(cost, 1e-300)
                x, r, cost = candidate, r_new, cost_new
                damping = max(damping / 3.0, 1e-12)
                improved = True
                break
            damping *= 4.0
        if not improved:
            break
        J = jacobian(residuals, x, r)
        if converged:
            break
    return LeastSquares(x, cost, J, iterations)
