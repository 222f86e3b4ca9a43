"""The kinematics service: the queryables `P/kin/arm/fk`, `arm/ik`, `arm/duration`, `hand/fk`,
`hand/ik` and `system/fk` over Zenoh.

Stateless: every query carries what it needs (joints, targets, TOOL/BASE). Items may be
batched (one item or a list); a batch is answered in one reply. Single-item refusals:
`out_of_range` (joints outside their limits), `unreachable` (a single IK target no
posture reaches), `bad_request` (shapes, types, NaN: from the schema decoder). A batch IK
is never refused for unreachable items: their rows are NaN, as in `RV2A.ik`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from armhand.kinematics.arm import RV2A, default_rv2a
from armhand.kinematics.arm_hand import ArmHand
from armhand.kinematics.errors import OutOfRangeError, UnreachableError
from armhand.kinematics.hand import Talos
from armhand.kinematics.motion import MotionParams, duration
from armhand.kinematics.transforms import matrix_to_xyzabc
from armhand.runtime import Node, Refused
from armhand.schemas import kin

FL1_NAMES = ("LBF", "LBN", "LAF", "LAN", "RBF", "RBN", "RAF", "RAN")


def _array(value: Any) -> np.ndarray | None:
    return None if value is None else np.asarray(value, dtype=np.float64)


class KinematicsService:
    def __init__(self, arm: RV2A | None = None, hand: Talos | None = None) -> None:
        self.arm = arm or default_rv2a()
        self.hand = hand or Talos()
        self.chain = ArmHand(self.arm, self.hand)

    def declare(self, node: Node) -> None:
        keys = node.keys
        routes: dict[str, tuple[Callable, Any]] = {
            "arm/fk": (self.arm_fk, kin.ArmFkRequest),
            "arm/ik": (self.arm_ik, kin.ArmIkRequest),
            "arm/duration": (self.arm_duration, kin.ArmDurationRequest),
            "hand/fk": (self.hand_fk, kin.HandFkRequest),
            "hand/ik": (self.hand_ik, kin.HandIkRequest),
            "system/fk": (self.system_fk, kin.SystemFkRequest),
        }
        # Pure functions of the request: answered on Zenoh's thread, no event-loop hop.
        for query, (handler, kind) in routes.items():
            node.serve_pure(keys.kin(query), handler, kind)

    # -- arm ----------------------------------------------------------------------------

    def _check_arm_joints(self, q: np.ndarray) -> None:
        items = q.reshape(-1, 6)
        bad = np.flatnonzero(~np.asarray(self.arm.within_limits(items), dtype=bool).reshape(-1))
        if bad.size:
            where = f"q[{bad[0]}]: " if q.ndim == 2 else ""
            raise Refused("out_of_range", where + "; ".join(self.arm.limit_violations(items[bad[0]])))

    def arm_fk(self, request: kin.ArmFkRequest) -> kin.ArmFkReply:
        q = np.asarray(request.q, dtype=np.float64)
        self._check_arm_joints(q)
        T, flag = self.arm.fk(q, tool=_array(request.tool), base=_array(request.base))
        flags = flag if isinstance(flag, int) else flag.tolist()
        return kin.ArmFkReply(T=T.tolist(), pose=matrix_to_xyzabc(T).tolist(), flag=flags)

    def arm_ik(self, request: kin.ArmIkRequest) -> kin.ArmIkReply:
        target = np.asarray(request.target, dtype=np.float64)
        q = self.arm.ik(target, tool=_array(request.tool), base=_array(request.base))
        if q.ndim == 2 and np.isnan(q).all():
            raise Refused("unreachable", "no posture (FL1 0..7) reaches the target within the joint limits, with this TOOL and BASE")
        return kin.ArmIkReply(q=q.tolist())

    def arm_duration(self, request: kin.ArmDurationRequest) -> kin.ArmDurationReply:
        params = MotionParams(
            spd=request.spd if request.spd is not None else MotionParams().spd,
            ovrd=request.ovrd, jovrd=request.jovrd, acc=request.acc, dec=request.dec,
        )  # fmt: skip
        from_q = np.asarray(request.from_q, dtype=np.float64)
        self._check_arm_joints(from_q)
        try:
            seconds = duration(request.op, from_q, np.asarray(request.target, dtype=np.float64), params, self.arm,
                               _array(request.tool), _array(request.base), request.flag)
        except UnreachableError as error:
            posture = f" (posture {FL1_NAMES[request.flag]})" if request.flag is not None else ""
            raise Refused("unreachable", f"{error}{posture}") from None
        except OutOfRangeError as error:
            raise Refused("out_of_range", str(error)) from None
        return kin.ArmDurationReply(seconds=float(seconds))

    # -- hand -----------------------------------------------------------------------------

    def _check_hand_joints(self, J: np.ndarray, name: str = "q") -> None:
        problems = self.hand.limit_violations(J)
        if problems:
            raise Refused("out_of_range", f"{name}: " + "; ".join(problems))

    def hand_fk(self, request: kin.HandFkRequest) -> kin.HandFkReply:
        J = np.asarray(request.q, dtype=np.float64)
        self._check_hand_joints(J)
        return kin.HandFkReply(T=self.hand.fk(J).tolist(), gen=self.hand.gencoords(J).tolist())

    def hand_ik(self, request: kin.HandIkRequest) -> kin.HandIkReply:
        target = np.asarray(request.T if request.T is not None else request.gen, dtype=np.float64)
        below, above = self.hand.ik(target)
        return kin.HandIkReply(below=below.tolist(), above=above.tolist())

    def system_fk(self, request: kin.SystemFkRequest) -> kin.SystemFkReply:
        q = np.asarray(request.arm_q, dtype=np.float64)
        J = np.asarray(request.hand_q, dtype=np.float64)
        self._check_arm_joints(q)
        self._check_hand_joints(J, "hand_q")
        base = _array(request.base)
        return kin.SystemFkReply(palm=self.chain.palm(q, base).tolist(), tips=self.chain.tips(q, J, base).tolist())

