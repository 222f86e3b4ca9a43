"""Peer kinematics libraries set up as the RV-2A, for `armhand bench kin` (optional extra
`bench`: py-opw-kinematics, EAIK, roboticstoolbox-python).

Each adapter takes the arm's own description (modified-DH table, joint offsets) into the
peer's convention, and converts inputs into the peer's native form before timing
(`native_q`, `native_T`), so only the peer's own call is timed. `check_against` compares the
peer's FK with ours on random joints, and feeds its IK solutions back through our FK: a peer
that does not model the same arm is reported as such, not timed as if it did."""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from armhand.kinematics.arm import RV2A

FK_TOLERANCE = 1e-6  # mm (and unitless for the rotation part)
PEER_PACKAGES = {  # name -> (import name, PyPI name)
    "py-opw-kinematics (Rust)": ("py_opw_kinematics", "py-opw-kinematics"),
    "EAIK (C++)": ("eaik", "eaik"),
    "roboticstoolbox (Python/C)": ("roboticstoolbox", "roboticstoolbox-python"),
}


class Peer:
    name: str
    ik_label: str  # what its IK returns, next to our "ik (8 postures)"
    ik_batch_max: int | None = None  # batches above this are too slow to time here
    # Its IK solutions through our FK, largest matrix entry off (mm / unitless): closed-form
    # solvers are exact to rounding; a numerical one stops at its own convergence tolerance.
    ik_tolerance: float = 1e-6

    def native_q(self, q_deg: np.ndarray): ...
    def native_T(self, T: np.ndarray): ...
    def fk_one(self, q) -> object: ...
    def fk_batch(self, q) -> object: ...
    def ik_one(self, T) -> object: ...
    def ik_batch(self, T) -> object: ...
    def fk_matrices(self, q_deg: np.ndarray) -> np.ndarray: ...  # (N, 4, 4) tool in world, our frames
    def ik_solutions(self, T: np.ndarray) -> np.ndarray: ...  # (k, 6) our degrees, exact solutions only


class OpwPeer(Peer):
    """py-opw-kinematics' Rust core (`_internal.Robot`, numpy 4x4 in and out; the package's
    wrapper adds scipy conversions that would be timed too)."""

    name, ik_label = "py-opw-kinematics (Rust)", "ik (all postures)"

    def __init__(self, arm: RV2A) -> None:
        from py_opw_kinematics import KinematicModel
        from py_opw_kinematics._internal import Robot

        d = arm.description
        model = KinematicModel(
            a1=float(d.dh_a[1]),
            a2=-float(d.dh_a[3]),
            b=0.0,
            c1=float(d.dh_d[0]),
            c2=float(d.dh_a[2]),
            c3=float(d.dh_d[3]),
            c4=float(d.flange[2, 3]),
            offsets=(0.0,) * 6,
            flip_axes=(False,) * 6,
        )
        self.robot = Robot(model, degrees=True)
        self.limits = [(float(lo), float(hi)) for lo, hi in zip(arm.lower, arm.upper, strict=True)]

    def native_q(self, q_deg):
        return tuple(float(x) for x in q_deg) if q_deg.ndim == 1 else np.ascontiguousarray(q_deg)

    def native_T(self, T):
        return np.array(T) if T.ndim == 2 else np.ascontiguousarray(T.reshape(len(T), 16))

    def fk_one(self, q):
        return self.robot.forward(q, None)

    def fk_batch(self, q):
        return self.robot.batch_forward(q, None)

    def ik_one(self, T):
        return self.robot.inverse(T, None, None)

    def ik_batch(self, T):
        return self.robot.reach(T, self.limits, None, 0)

    def fk_matrices(self, q_deg):
        return np.asarray(self.robot.batch_forward(np.ascontiguousarray(q_deg), None)).reshape(-1, 4, 4)

    def ik_solutions(self, T):
        return np.asarray(self.robot.inverse(np.array(T), None, None), dtype=float).reshape(-1, 6)


class EaikPeer(Peer):
    """EAIK's closed-form solver from standard DH: our modified-DH table regrouped
    (alpha_i, a_i move to the link before), angles theta = q + offset in radians, and the
    flange outside the chain."""

    name, ik_label = "EAIK (C++)", "ik (all postures)"

    def __init__(self, arm: RV2A) -> None:
        from eaik.IK_DH import DhRobot

        d = arm.description
        self.offset = np.asarray(d.theta_offset, dtype=float)
        self.flange = np.asarray(d.flange, dtype=float)
        self.flange_inv = np.linalg.inv(self.flange)
        self.robot = DhRobot(
            np.radians(np.r_[d.dh_alpha[1:], 0.0]), np.r_[d.dh_a[1:], 0.0], np.asarray(d.dh_d, dtype=float)
        )
        self.threads = max(1, len(os.sched_getaffinity(0)))  # our batch IK uses every core too

    def native_q(self, q_deg):
        return np.radians(q_deg + self.offset)

    def native_T(self, T):
        return T @ self.flange_inv if T.ndim == 2 else np.ascontiguousarray(T @ self.flange_inv)

    def fk_one(self, q):
        return self.robot.fwdKin(q)

    def fk_batch(self, q):  # EAIK has no batched FK: one call per pose, as a user would
        return [self.robot.fwdKin(row) for row in q]

    def ik_one(self, T):
        return self.robot.IK(T)

    def ik_batch(self, T):
        return self.robot.IK_batched(T, self.threads)

    def fk_matrices(self, q_deg):
        return np.array([self.robot.fwdKin(row) @ self.flange for row in self.native_q(q_deg)])

    def ik_solutions(self, T):
        solution = self.robot.IK(T @ self.flange_inv)
        exact = ~np.asarray(solution.is_LS, dtype=bool)
        return np.degrees(np.asarray(solution.Q, dtype=float).reshape(-1, 6)[exact]) - self.offset


class RtbPeer(Peer):
    """Robotics Toolbox for Python: RevoluteMDH links (Craig's convention, as ours) with the
    offsets, the flange as its tool, lengths in mm. FK through the compiled ETS `eval`
    (`fkine` wraps it in SE3 objects); IK is its numerical Levenberg-Marquardt `ik_LM`
    (C++), one solution per call and no batch form."""

    name, ik_label = "roboticstoolbox (Python/C)", "ik (1, numerical LM)"
    ik_batch_max = 100
    ik_tolerance = 1e-2  # its default convergence tolerance leaves about 1e-3 here

    def __init__(self, arm: RV2A) -> None:
        import roboticstoolbox as rtb
        from spatialmath import SE3

        d = arm.description
        links = [rtb.RevoluteMDH(d=float(d.dh_d[i]), a=float(d.dh_a[i]), alpha=float(np.radians(d.dh_alpha[i])),
                                 offset=float(np.radians(d.theta_offset[i]))) for i in range(6)]  # fmt: skip
        self.ets = rtb.DHRobot(links, tool=SE3(np.asarray(d.flange, dtype=float)), name="RV-2A").ets()

    def native_q(self, q_deg):
        return np.radians(q_deg)

    def native_T(self, T):
        return np.array(T)

    def fk_one(self, q):
        return self.ets.eval(q)

    def fk_batch(self, q):
        return self.ets.eval(q)

    def ik_one(self, T):
        return self.ets.ik_LM(T)

    def ik_batch(self, T):
        return [self.ets.ik_LM(pose) for pose in T]

    def fk_matrices(self, q_deg):
        return np.asarray(self.ets.eval(np.radians(q_deg))).reshape(-1, 4, 4)

    def ik_solutions(self, T):
        solution = self.ets.ik_LM(T)
        return np.degrees(np.asarray(solution.q, dtype=float)).reshape(1, 6) if solution.success else np.empty((0, 6))


_ADAPTERS: dict[str, Callable[[RV2A], Peer]] = {
    "py-opw-kinematics (Rust)": OpwPeer, "EAIK (C++)": EaikPeer, "roboticstoolbox (Python/C)": RtbPeer,
}  # fmt: skip


def load_peers(arm: RV2A) -> tuple[list[Peer], dict[str, str]]:
    """The peers installed here, and why each of the others is not measured."""
    peers, missing = [], {}
    for name, (module, package) in PEER_PACKAGES.items():
        if importlib.util.find_spec(module) is None:
            missing[name] = f"not installed (pip install {package}, or uv sync --extra bench)"
            continue
        try:
            peers.append(_ADAPTERS[name](arm))
        except Exception as error:  # an installed peer that cannot load must not stop the bench
            missing[name] = f"installed but failed to load: {type(error).__name__}: {error}"
    return peers, missing


@dataclass(frozen=True)
class PeerCheck:
    fk_max_error: float
    ik_max_residual: float  # of the peer's solutions, through our FK
    ik_found: float  # share of reachable targets the peer found a solution for
    agrees: bool

    def describe(self) -> str:
        verdict = "agrees" if self.agrees else "DISAGREES"
        return (f"{verdict} with armhand: FK max error {self.fk_max_error:.1e}, IK solutions through our FK "
                f"{self.ik_max_residual:.1e}, found {100 * self.ik_found:.0f} % of targets")


def check_against(peer: Peer, arm: RV2A, rng: np.random.Generator, n: int = 200) -> PeerCheck:
    q = rng.uniform(arm.lower, arm.upper, size=(n, 6))
    ours, _ = arm.fk(q)
    fk_error = float(np.abs(peer.fk_matrices(q) - ours).max())
    residual, found = 0.0, 0
    for target in ours[: n // 4]:
        solutions = peer.ik_solutions(target)
        if len(solutions):
            found += 1
            back, _ = arm.fk(solutions)
            residual = max(residual, float(np.abs(back - target).max()))
    share = found / (n // 4)
    return PeerCheck(
        fk_error, residual, share, fk_error < FK_TOLERANCE and residual < peer.ik_tolerance and share >= 0.9
    )
