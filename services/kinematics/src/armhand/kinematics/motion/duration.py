"""How long a move takes: the one-call entry point for the coordinator and the service."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..arm import default_rv2a
from ..errors import OutOfRangeError, UnreachableError
from .cartesian_motion import ARC_KINDS, plan_arc, plan_mvs
from .joint_motion import plan_mov
from .params import DEFAULT_PARAMS, MotionParams

OPS = ("mov", "mvj", "mvs") + ARC_KINDS


def plan(
    op: str,
    from_q: ArrayLike,
    target,
    params: MotionParams = DEFAULT_PARAMS,
    robot=None,
    tool: ArrayLike | None = None,
    base: ArrayLike | None = None,
    flag: int | None = None,
):
    """The planned motion of one move from joints ``from_q``.

    - ``"mov"``: ``target`` a pose (4x4 or MELFA vector of the tool in the world); the end
      joints are ``ik_best(target, from_q, flag)``, the controller's choice.
    - ``"mvj"``: ``target`` a joint vector (6).
    - ``"mvs"``: ``target`` a pose, reached on a straight line in the start posture.
    - ``"mvr"``, ``"mvr2"``, ``"mvr3"``, ``"mvc"``: ``target`` three poses (P1, P2, P3).

    Raises UnreachableError if the end pose has no solution (for mvs: in the start
    posture), OutOfRangeError if ``from_q`` or an mvj target breaks a joint limit, and
    ValueError for anything malformed.
    """
    robot = default_rv2a() if robot is None else robot
    op = op.lower()
    if op not in OPS:
        raise ValueError(f"unknown op {op!r}; expected one of {OPS}")
    q0 = np.asarray(from_q, dtype=np.float64)
    if q0.shape != (6,) or not np.all(np.isfinite(q0)):
        raise ValueError("from_q must be 6 finite joint angles")
    if not robot.within_limits(q0):
        raise OutOfRangeError(f"from_q {q0.tolist()} is outside the joint limits")
    if op == "mvj":
        q1 = np.asarray(target, dtype=np.float64)
        if q1.shape != (6,) or not np.all(np.isfinite(q1)):
            raise ValueError("an mvj target must be 6 finite joint angles")
        if not robot.within_limits(q1):
            raise OutOfRangeError(f"mvj target {q1.tolist()} is outside the joint limits")
        return plan_mov(q0, q1, params, robot)
    if op == "mov":
        best = robot.ik_best(target, q0, flag=flag, tool=tool, base=base)
        if best is None:
            raise UnreachableError(
                "no joint solution reaches the mov target" + ("" if flag is None else f" with FL1 {flag}")
            )
        return plan_mov(q0, best[0], params, robot)
    T0, _ = robot.fk(q0, tool=tool, base=base)
    if op == "mvs":
        keep = robot.flag(q0) if flag is None else flag
        if robot.ik_best(target, q0, flag=keep, tool=tool, base=base) is None:
            raise UnreachableError(f"the mvs target cannot be reached in posture FL1 {keep}")
        return plan_mvs(T0, target, params, robot)
    if not isinstance(target, Sequence | np.ndarray) or len(target) != 3:
        raise ValueError(f"an {op} target is three poses (P1, P2, P3)")
    return plan_arc(op, T0, target[0], target[1], target[2], params, robot)


def duration(
    op: str,
    from_q: ArrayLike,
    target,
    params: MotionParams = DEFAULT_PARAMS,
    robot=None,
    tool: ArrayLike | None = None,
    base: ArrayLike | None = None,
    flag: int | None = None,
) -> float:
    """Seconds the move ``op`` from joints ``from_q`` to ``target`` takes (see ``plan``)."""
    return plan(op, from_q, target, params, robot, tool, base, flag).duration
