"""The arm and hand as the envelope sees them: capsules (segments with a radius), for a
batch of arm poses and a few hand postures."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..arm_description import ArmDescription
from ..hand_description import HandDescription

FloatArray = NDArray[np.float64]

__all__ = ["ARM_LINKS", "HAND_PARTS", "BodyModel", "Capsules"]

# The moving links, each a capsule between two points of the DH chain (the base column
# stands on the table and is not checked).
ARM_LINKS = ("shoulder", "upper arm", "elbow", "forearm", "wrist")
FINGERS = ("index finger", "middle finger", "ring finger", "little finger", "thumb")
HAND_PARTS = ("palm", "knuckles", *FINGERS)


@dataclass(frozen=True)
class Capsules:
    """Every body's capsules for N arm poses: segment ends `a`, `b` (N, S, 3), `radius` (S,),
    the body each belongs to, and the hand posture it was built for (-1: an arm link)."""

    a: FloatArray
    b: FloatArray
    radius: FloatArray
    body: tuple[str, ...]
    posture: NDArray[np.int64]


class BodyModel:
    """Bodies of an RV-2A (`arm`) carrying a TALOS hand (`hand`), with capsule radii in mm
    by body name (ARM_LINKS and HAND_PARTS)."""

    def __init__(self, arm: ArmDescription, hand: HandDescription, radii: dict[str, float]) -> None:
        missing = [name for name in (*ARM_LINKS, *HAND_PARTS) if name not in radii]
        if missing:
            raise ValueError(f"no radius for {', '.join(missing)}")
        self.arm = arm
        self.hand = hand
        self.radii = dict(radii)
        self._alpha = np.deg2rad(np.asarray(arm.dh_alpha))
        self._a = np.asarray(arm.dh_a)
        self._d = np.asarray(arm.dh_d)
        self._offset = np.asarray(arm.theta_offset)
        # What the compiled check reads: per joint (alpha rad, a, d, theta offset deg), and
        # the palm frame relative to the flange frame {6}.
        self.dh_rows = np.ascontiguousarray(np.column_stack([self._alpha, self._a, self._d, self._offset]))
        self.flange = np.ascontiguousarray(arm.flange, dtype=np.float64)
        self.flange_palm = np.ascontiguousarray(arm.flange @ hand.handhub, dtype=np.float64)

    # -- the chains -----------------------------------------------------------------------

    def arm_chain(self, q: FloatArray, base: FloatArray) -> tuple[list[FloatArray], FloatArray]:
        """Origins of frames 1..4 and the elbow offset point (each (N, 3)), and the flange
        (N, 4, 4), in the world, for joint vectors q (N, 6)."""
        theta = np.deg2rad(q + self._offset)
        n = q.shape[0]
        T = np.broadcast_to(base, (n, 4, 4)).copy()
        origins: list[FloatArray] = []
        for i in range(6):
            T = T @ _dh(self._alpha[i], self._a[i], theta[:, i], self._d[i])
            if i == 2:
                elbow_offset = T @ np.array([self._a[3], 0.0, 0.0, 1.0])
            if i < 4:
                origins.append(T[:, :3, 3].copy())
        o1, o2, o3, o4 = origins
        return [o1, o2, o3, elbow_offset[:, :3], o4], T @ self.arm.flange

    def hand_points(self, J: FloatArray) -> dict[str, tuple[FloatArray, FloatArray]]:
        """For postures J (M, 4, 5): each finger's joint points in the palm frame
        (M, 4, 3) = base, after L1, after L2, tip."""
        J = np.deg2rad(J)
        q1, q2, q3, q4 = J[:, 0, :], J[:, 1, :], J[:, 2, :], J[:, 3, :]
        L = self.hand.links  # (5, 3)
        angles = (q2, q2 + q3, q2 + q3 + q4)
        radial = np.zeros((J.shape[0], 5, 4))
        height = np.zeros((J.shape[0], 5, 4))
        for k in range(3):
            radial[..., k + 1] = radial[..., k] + L[:, k] * np.cos(angles[k])
            height[..., k + 1] = height[..., k] + L[:, k] * np.sin(angles[k])
        local = np.stack([np.cos(q1)[..., None] * radial, np.sin(q1)[..., None] * radial, height,
                          np.ones_like(radial)], axis=-1)  # (M, 5, 4, 4) homogeneous points
        in_palm = (self.hand.bases[None] @ np.swapaxes(local, -1, -2))  # (M, 5, 4, 4): columns are points
        in_palm = np.swapaxes(in_palm, -1, -2)[..., :3]
        return {finger: in_palm[:, k] for k, finger in enumerate(FINGERS)}  # type: ignore[misc]

    # -- capsules -------------------------------------------------------------------------

    def hand_segments(self, J: FloatArray) -> tuple[FloatArray, FloatArray, tuple[str, ...], NDArray[np.int64]]:
        """The hand's segments in the palm frame for postures J (M, 4, 5): ends (M*H, 3),
        posture-major, with each one's body and posture. Per posture: the palm (flange ->
        palm origin), the knuckles (index base -> little base), then three phalanges a finger."""
        m = J.shape[0]
        bases = self.hand.bases[:, :3, 3]
        flange_in_palm = np.linalg.inv(self.hand.handhub)[:3, 3]
        joints = self.hand_points(J)  # finger -> (M, 4, 3)
        starts = [np.broadcast_to(flange_in_palm, (m, 3)), np.broadcast_to(bases[0], (m, 3))]
        ends = [np.zeros((m, 3)), np.broadcast_to(bases[3], (m, 3))]
        hand_body = ["palm", "knuckles"]
        for finger, points in joints.items():
            for k in range(3):
                starts.append(points[:, k])
                ends.append(points[:, k + 1])
                hand_body.append(finger)
        local_a = np.stack(starts, axis=1).reshape(-1, 3)
        local_b = np.stack(ends, axis=1).reshape(-1, 3)
        posture = np.repeat(np.arange(m), len(hand_body))
        return local_a, local_b, tuple(hand_body * m), posture

    def capsules(self, q: FloatArray, J: FloatArray, base: FloatArray) -> Capsules:
        """Capsules for arm poses q (N, 6) and hand postures J (M, 4, 5)."""
        (o1, o2, o3, e, o4), flange = self.arm_chain(q, base)
        chain = [o1, o2, o3, e, o4, flange[:, :3, 3]]
        arm_a = np.stack(chain[:-1], axis=1)  # (N, 5, 3): shoulder, upper arm, elbow, forearm, wrist
        arm_b = np.stack(chain[1:], axis=1)
        local_a, local_b, hand_body, hand_posture = self.hand_segments(J)
        palm = flange @ self.hand.handhub  # (N, 4, 4)
        R, t = palm[:, :3, :3], palm[:, None, :3, 3]
        hand_a = np.swapaxes(R @ local_a.T, 1, 2) + t  # (N, M*H, 3)
        hand_b = np.swapaxes(R @ local_b.T, 1, 2) + t
        bodies = (*ARM_LINKS, *hand_body)
        radius = np.array([self.radii[name] for name in bodies])
        posture = np.concatenate([np.full(len(ARM_LINKS), -1), hand_posture])
        return Capsules(np.concatenate([arm_a, hand_a], axis=1), np.concatenate([arm_b, hand_b], axis=1),
                        radius, bodies, posture)


def _dh(alpha: float, a: float, theta: FloatArray, d: float) -> FloatArray:
    """Modified-DH transforms {i-1}g{i} for a batch of joint angles theta (N,) (radians)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[:, 0, 0], T[:, 0, 1], T[:, 0, 3] = ct, -st, a
    T[:, 1, 0], T[:, 1, 1], T[:, 1, 2], T[:, 1, 3] = st * ca, ct * ca, -sa, -sa * d
    T[:, 2, 0], T[:, 2, 1], T[:, 2, 2], T[:, 2, 3] = st * sa, ct * sa, ca, ca * d
    T[:, 3, 3] = 1.0
    return T
