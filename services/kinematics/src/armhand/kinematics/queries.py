"""The answers to the wire contract's kinematics queries (`armhand.schemas.kin`), as plain
functions of a request struct: arm fk, ik, duration; hand fk, ik; system fk.

Stateless: every request carries what it needs (joints, targets, TOOL/BASE). Items may be
batched (one item or a list); a batch is answered in one reply. Single-item refusals raise
`OutOfRangeError` (joints outside their limits) or `UnreachableError` (a single IK target no
posture reaches); each carries the contract's refusal code as ``code``. A batch IK is never
refused for unreachable items: their rows are NaN, as in `RV2A.ik`.

Kept here, not in the kinematics service, so that `armhand kin --local` computes the same
answers on a machine with the library alone; the service (armhand-kinservice) serves these
over Zenoh and turns the two errors into refusals."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from armhand.schemas import kin

from . import FL1_NAMES
from .arm import RV2A, default_rv2a
from .arm_hand import ArmHand
from .errors import OutOfRangeError, UnreachableError
from .hand import Talos
from .motion import MotionParams, duration
from .transforms import matrix_to_xyzabc

# Query name (the key under P/kin/) -> (method of KinematicsQueries, request struct).
QUERIES: dict[str, tuple[str, Any]] = {
    "arm/fk": ("arm_fk", kin.ArmFkRequest),
    "arm/ik": ("arm_ik", kin.ArmIkRequest),
    "arm/duration": ("arm_duration", kin.ArmDurationRequest),
    "hand/fk": ("hand_fk", kin.HandFkRequest),
    "hand/ik": ("hand_ik", kin.HandIkRequest),
    "system/fk": ("system_fk", kin.SystemFkRequest),
}


def _array(value: Any) -> np.ndarray | None:
    return None if value is None else np.asarray(value, dtype=np.float64)


class KinematicsQueries:
    """One arm and one hand description; a method per query (request struct -> reply struct)."""

    def __init__(self, arm: RV2A | None = None, hand: Talos | None = None) -> None:
        self.arm = arm or default_rv2a()
        self.hand = hand or Talos()
        self.chain = ArmHand(self.arm, self.hand)

    def handlers(self) -> dict[str, tuple[Callable[[Any], Any], Any]]:
        """Query name -> (bound method, request struct), for whoever serves them."""
        return {name: (getattr(self, method), kind) for name, (method, kind) in QUERIES.items()}

    # -- arm ----------------------------------------------------------------------------

    def _check_arm_joints(self, q: np.ndarray) -> None:
        items = q.reshape(-1, 6)
        bad = np.flatnonzero(~np.asarray(self.arm.within_limits(items), dtype=bool).reshape(-1))
        if bad.size:
            where = f"q[{bad[0]}]: " if q.ndim == 2 else ""
            raise OutOfRangeError(where + "; ".join(self.arm.limit_violations(items[bad[0]])))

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
            raise UnreachableError(
                "no posture (FL1 0..7) reaches the target within the joint limits, with this TOOL and BASE"
            )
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
            raise UnreachableError(f"{error}{posture}") from None
        return kin.ArmDurationReply(seconds=float(seconds))

    # -- hand -----------------------------------------------------------------------------

    def _check_hand_joints(self, J: np.ndarray, name: str = "q") -> None:
        problems = self.hand.limit_violations(J)
        if problems:
            raise OutOfRangeError(f"{name}: " + "; ".join(problems))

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
