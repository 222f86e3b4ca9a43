"""Independent reference constructions for the kinematics tests (plain numpy, no shortcuts).

Nothing here shares code with armhand.kinematics: the chain is built link by link from the
modified-DH definition (Rot_x(alpha) · Trans_x(a) · Rot_z(theta) · Trans_z(d)), so it checks
the closed forms.
"""

from __future__ import annotations

import numpy as np

ARM_ALPHA = np.array([0.0, -90.0, 0.0, -90.0, 90.0, -90.0])
ARM_A = np.array([0.0, 100.0, 250.0, 130.0, 0.0, 0.0])
ARM_D = np.array([350.0, 0.0, 0.0, 250.0, 0.0, 0.0])
ARM_OFFSET = np.array([0.0, -90.0, -90.0, 0.0, 0.0, 180.0])
FLANGE = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 85.0], [0, 0, 0, 1.0]])
LOWER = np.array([-160.0, -45.0, 50.0, -160.0, -120.0, -200.0])
UPPER = np.array([160.0, 135.0, 170.0, 160.0, 120.0, 200.0])


def mdh(alpha_deg, a, theta_rad, d):
    """Rot_x(alpha) · Trans_x(a) · Rot_z(theta) · Trans_z(d), batched over theta."""
    theta = np.asarray(theta_rad, dtype=float)
    al = np.deg2rad(alpha_deg)
    ca, sa = np.cos(al), np.sin(al)
    ct, st = np.cos(theta), np.sin(theta)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 3] = ct, -st, a
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st * ca, ct * ca, -sa, -sa * d
    T[..., 2, 0], T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = st * sa, ct * sa, ca, ca * d
    T[..., 3, 3] = 1.0
    return T


def arm_frames(q):
    """0_1 .. 0_6 for joint vectors q (..., 6) in controller degrees -> list of (..., 4, 4)."""
    theta = np.deg2rad(np.asarray(q, dtype=float) + ARM_OFFSET)
    frames, M = [], np.broadcast_to(np.eye(4), theta.shape[:-1] + (4, 4))
    for i in range(6):
        M = M @ mdh(ARM_ALPHA[i], ARM_A[i], theta[..., i], ARM_D[i])
        frames.append(M)
    return frames


def arm_fk(q, tool=None, base=None):
    tool = np.eye(4) if tool is None else tool
    base = np.eye(4) if base is None else base
    return base @ arm_frames(q)[-1] @ FLANGE @ tool


def arm_flag(q):
    """FL1 from its definition: wrist centre (origin of frame 4) in frames {1} and {2}."""
    q = np.asarray(q, dtype=float)
    f = arm_frames(q)
    wrist = f[3][..., :, 3]
    in1 = np.einsum("...ij,...j->...i", np.linalg.inv(f[0]), wrist)
    in2 = np.einsum("...ij,...j->...i", np.linalg.inv(f[1]), wrist)
    right = in1[..., 0] > 0
    above = in2[..., 1] > 0
    nonflip = q[..., 4] > 0
    return 4 * right + 2 * above + nonflip


def melfa(x, y, z, a, b, c):
    """Trans · Rz(C) · Ry(B) · Rx(A), written out independently."""
    def rz(t):
        t = np.deg2rad(t)
        return np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])

    def ry(t):
        t = np.deg2rad(t)
        return np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])

    def rx(t):
        t = np.deg2rad(t)
        return np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])

    T = np.eye(4)
    T[:3, :3] = rz(c) @ ry(b) @ rx(a)
    T[:3, 3] = (x, y, z)
    return T


def pose_errors(Ta, Tb):
    """(position error mm, rotation error rad) via the rotation angle of Ra^T Rb."""
    dp = np.linalg.norm(Ta[..., :3, 3] - Tb[..., :3, 3], axis=-1)
    Rd = np.swapaxes(Ta[..., :3, :3], -1, -2) @ Tb[..., :3, :3]
    skew = np.stack([Rd[..., 2, 1] - Rd[..., 1, 2], Rd[..., 0, 2] - Rd[..., 2, 0], Rd[..., 1, 0] - Rd[..., 0, 1]], -1)
    trace = np.trace(Rd, axis1=-2, axis2=-1)
    return dp, np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), 0.5 * (trace - 1.0))


# TALOS finger model: link lengths, joint limits, finger bases in the palm frame.
FINGER_LINKS = np.array([[46.0, 35.0, 25.7]] * 4 + [[46.0, 44.6, 30.0]])
FINGER_LOWER = np.array([[0.0, -20, -20, -20]] * 4 + [[-60.0, -90, -20, -20]]).T  # (4, 5)
FINGER_UPPER = np.array([[0.0, 120, 120, 120]] * 4 + [[90.0, 30, 120, 120]]).T


def finger_base(k):
    if k == 4:
        return np.array([[0.0, 0, 1, -45.8], [1, 0, 0, 0], [0, 1, 0, 34.4], [0, 0, 0, 1]])
    dx, dz = [(45.8, 34.4), (56.5, 0.0), (35.8, -34.4), (32.0, -68.8)][k]
    return np.array([[1.0, 0, 0, dx], [0, 0, 1, 0], [0, -1, 0, dz], [0, 0, 0, 1]])


def finger_tip(k, q):
    """p_5 of finger k (0..4) for q (..., 4) in degrees, by the DH chain."""
    q = np.deg2rad(np.asarray(q, dtype=float))
    L1, L2, L3 = FINGER_LINKS[k]
    M = mdh(0.0, 0.0, q[..., 0], 0.0)
    M = M @ mdh(90.0, 0.0, q[..., 1], 0.0)
    M = M @ mdh(0.0, L1, q[..., 2], 0.0)
    M = M @ mdh(0.0, L2, q[..., 3], 0.0)
    M = M @ mdh(0.0, L3, np.zeros_like(q[..., 0]), 0.0)
    return finger_base(k) @ M


HANDHUB = np.array([[0.0, 1, 0, 0], [0, 0, 1, 51.6], [1, 0, 0, 110], [0, 0, 0, 1]])
