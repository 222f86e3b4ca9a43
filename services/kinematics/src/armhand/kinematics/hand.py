"""The TALOS hand: fingertip FK, generalised coordinates and closed-form finger IK.

Joint values are a 4x5 matrix J in degrees: row = joint q1..q4, column = finger 1..5
(index, middle, ring, little, thumb); q1 (abduction) is always 0 for fingers 1-4.
Fingertip frames are in the palm frame {p} (x from the wrist towards the fingers, y from the
back of the hand into the palm). Every method also takes a batch of hands (a leading axis N).
"""

from __future__ import annotations

from os import PathLike

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .hand_description import HandDescription
from .transforms import invert_transform, transform_error, wrap_degrees

FloatArray = NDArray[np.float64]

# Same slack as the arm: a joint within this of its limit is clamped onto it (degrees).
_LIMIT_TOL_DEG = 1e-9
# A finger cosine this close outside [-1, 1] is rounding (a finger at full stretch).
_COS_TOL = 1e-12
# With 1 - cos q3 below this the finger is straight: both elbow solutions are the same
# configuration (q3 ~ 1e-7 rad is below what the target resolves) and it is reported once.
_STRAIGHT_COS = 1e-14


class Talos:
    """TALOS hand kinematics built from a description (default ``data/talos.toml``)."""

    def __init__(self, description: HandDescription | None = None) -> None:
        self.description = description if description is not None else HandDescription.from_file()
        self._bases_inv = invert_transform(self.description.bases)

    @classmethod
    def from_file(cls, path: str | PathLike[str]) -> Talos:
        return cls(HandDescription.from_file(path))

    @property
    def handhub(self) -> FloatArray:
        """F_p: the palm frame relative to the arm's flange (use it as the arm's TOOL)."""
        return self.description.handhub

    @property
    def lower(self) -> FloatArray:
        return self.description.lower

    @property
    def upper(self) -> FloatArray:
        return self.description.upper

    def within_limits(self, J: ArrayLike) -> bool | NDArray[np.bool_]:
        """Whether joint matrices (4, 5) / (N, 4, 5) lie inside every finger's limits."""
        J = _joint_matrix(J)
        ok = np.all((J >= self.lower) & (J <= self.upper), axis=(-2, -1))
        return bool(ok) if J.ndim == 2 else ok

    def limit_violations(self, J: ArrayLike) -> list[str]:
        """One sentence per joint of a single (4, 5) joint matrix outside its finger's
        limits, e.g. 'finger 5 q2 = 50 deg is outside -90..30 deg'."""
        J = _joint_matrix(J)
        lower, upper = self.lower, self.upper
        return [
            f"finger {f + 1} q{j + 1} = {J[j, f]:g} deg is outside {lower[j, f]:g}..{upper[j, f]:g} deg"
            for f in range(5)
            for j in range(4)
            if not lower[j, f] <= J[j, f] <= upper[j, f]
        ]

    # -- forward ------------------------------------------------------------------------

    def finger_frames(self, J: ArrayLike) -> FloatArray:
        """0_5 of every finger in its own base frame: (4, 5) -> (5, 4, 4), batched."""
        J = np.deg2rad(_joint_matrix(J))
        q1, q2, q3, q4 = J[..., 0, :], J[..., 1, :], J[..., 2, :], J[..., 3, :]
        L1, L2, L3 = (self.description.links[:, k] for k in range(3))
        c1, s1 = np.cos(q1), np.sin(q1)
        phi = q2 + q3 + q4
        cphi, sphi = np.cos(phi), np.sin(phi)
        radial = L1 * np.cos(q2) + L2 * np.cos(q2 + q3) + L3 * cphi
        height = L1 * np.sin(q2) + L2 * np.sin(q2 + q3) + L3 * sphi
        T = np.zeros(J.shape[:-2] + (5, 4, 4))
        T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = c1 * cphi, -c1 * sphi, s1, c1 * radial
        T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = s1 * cphi, -s1 * sphi, -c1, s1 * radial
        T[..., 2, 0], T[..., 2, 1], T[..., 2, 3] = sphi, cphi, height
        T[..., 3, 3] = 1.0
        return T

    def fk(self, J: ArrayLike) -> FloatArray:
        """Fingertip frames p_5j in the palm frame: J (4, 5) -> (5, 4, 4); (N, 4, 5) -> (N, 5, 4, 4)."""
        return self.description.bases @ self.finger_frames(J)

    def gencoords(self, J: ArrayLike) -> FloatArray:
        """Generalised coordinates: J (4, 5) -> (5, 5), rows [X, Y, Z, f1, f2], one column per finger.

        X, Y, Z: fingertip position in {p} (mm); f1 = q1; f2 = q2 + q3 + q4 (degrees).
        """
        J = _joint_matrix(J)
        tips = self.fk(J)
        gen = np.empty(J.shape[:-2] + (5, 5))
        gen[..., 0:3, :] = np.swapaxes(tips[..., :3, 3], -1, -2)
        gen[..., 3, :] = J[..., 0, :]
        gen[..., 4, :] = J[..., 1, :] + J[..., 2, :] + J[..., 3, :]
        return gen

    # -- inverse ------------------------------------------------------------------------

    def ik(
        self, target: ArrayLike, pos_tol: float = 1e-6, rot_tol: float = 1e-9
    ) -> tuple[FloatArray, FloatArray]:
        """Joint matrices ``(below, above)`` reaching fingertip targets.

        ``target`` is five fingertip frames in {p} (5, 4, 4) or the generalised coordinates
        (5, 5), or a batch of either ((N, 5, 4, 4) / (N, 5, 5) -> two (N, 4, 5)). BELOW has
        q3 > 0, ABOVE q3 < 0; a straight finger (q3 = 0) is reported once, as BELOW. A
        column is NaN where that configuration cannot reach the target or breaks a limit;
        a returned column reproduces its target to ``pos_tol`` mm and ``rot_tol`` rad (the
        finger has only 3 or 4 joints, so a target outside its reachable set of
        orientations or off its plane is unreachable).
        """
        arr = np.asarray(target, dtype=np.float64)
        if arr.ndim >= 3 and arr.shape[-3:] == (5, 4, 4):
            from_frames = True
            local = self._bases_inv @ arr
            R = local[..., :3, :3]
            q1 = np.arctan2(R[..., 0, 2], -R[..., 1, 2])
            phi = np.arctan2(R[..., 2, 0], R[..., 2, 1])
            tip = local[..., :3, 3]
        elif arr.ndim >= 2 and arr.shape[-2:] == (5, 5):
            from_frames = False
            position = np.swapaxes(arr[..., 0:3, :], -1, -2)  # (..., 5, 3) in {p}
            tip = np.einsum("fij,...fj->...fi", self._bases_inv[:, :3, :3], position) + self._bases_inv[:, :3, 3]
            q1 = np.deg2rad(arr[..., 3, :])
            phi = np.deg2rad(arr[..., 4, :])
        else:
            raise ValueError(f"target must be (5, 4, 4) frames or a (5, 5) gen matrix (or batches), got {arr.shape}")
        below, above = self._solve(q1, phi, tip)
        for J in (below, above):
            self._reject_mismatch(J, arr, from_frames, pos_tol, rot_tol)
        return below, above

    def _solve(self, q1, phi, tip) -> tuple[FloatArray, FloatArray]:
        """Both elbow solutions in joint-matrix layout, limits applied (no reach check yet)."""
        L1, L2, L3 = (self.description.links[:, k] for k in range(3))
        c1, s1 = np.cos(q1), np.sin(q1)
        # Wrist point 0_4: the tip moved back along the last link (0_4d = 0_5 · Trans_x(L3)^-1).
        radial = c1 * tip[..., 0] + s1 * tip[..., 1] - L3 * np.cos(phi)
        height = tip[..., 2] - L3 * np.sin(phi)
        c3 = (radial**2 + height**2 - L1**2 - L2**2) / (2.0 * L1 * L2)
        reachable = np.abs(c3) <= 1.0 + _COS_TOL
        c3 = np.clip(c3, -1.0, 1.0)
        c3 = np.where(1.0 - c3 < _STRAIGHT_COS, 1.0, c3)
        s3 = np.sqrt((1.0 - c3) * (1.0 + c3))
        results = []
        for sign in (1.0, -1.0):  # BELOW (q3 > 0), then ABOVE (q3 < 0)
            q3 = np.arctan2(sign * s3, c3)
            q2 = np.arctan2(height, radial) - np.arctan2(L2 * sign * s3, L1 + L2 * c3)
            q4 = phi - q2 - q3
            J = wrap_degrees(np.rad2deg(np.stack([q1, q2, q3, q4], axis=-2)))
            ok = reachable if sign > 0 else reachable & (s3 > 0.0)
            J = np.where(ok[..., None, :], J, np.nan)
            results.append(self._apply_limits(J))
        return results[0], results[1]

    def _apply_limits(self, J: FloatArray) -> FloatArray:
        lo, hi = self.lower, self.upper
        inside = (J >= lo - _LIMIT_TOL_DEG) & (J <= hi + _LIMIT_TOL_DEG)
        J = np.clip(J, lo, hi)
        return np.where(np.all(inside, axis=-2, keepdims=True), J, np.nan)

    def _reject_mismatch(self, J, target, from_frames, pos_tol, rot_tol) -> None:
        """NaN (in place) the columns whose FK does not reproduce the target."""
        filled = np.nan_to_num(J)
        if from_frames:
            dp, dr = transform_error(self.fk(filled), target)
        else:
            gen = self.gencoords(filled)
            dp = np.linalg.norm(gen[..., 0:3, :] - target[..., 0:3, :], axis=-2)
            dr = np.deg2rad(np.abs(wrap_degrees(gen[..., 3:5, :] - target[..., 3:5, :]))).max(axis=-2)
        bad = ~((dp <= pos_tol) & (dr <= rot_tol))
        J[np.broadcast_to(bad[..., None, :], J.shape)] = np.nan


def _joint_matrix(J: ArrayLike) -> FloatArray:
    J = np.asarray(J, dtype=np.float64)
    if J.ndim < 2 or J.shape[-2:] != (4, 5):
        raise ValueError(f"a hand joint matrix is 4x5 (rows q1..q4, columns fingers), got {J.shape}")
    return J
