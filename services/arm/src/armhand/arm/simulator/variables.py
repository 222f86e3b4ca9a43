"""The simulated controller's P and J variables, and the values of MELFA expressions.

Positions are kept as MELFA vectors with their flags (FL1 None = "not given": MOV then
picks the posture of least joint travel). `Pa*Pb` is the homogeneous product, Pb seen
from Pa; the product keeps Pa's flags, so `P_CURR*P9` keeps the current posture.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from armhand.arm.simulator.alarms import ILLEGAL_COMMAND, UNDEFINED_VARIABLE, Refusal
from armhand.arm.simulator.melfa_syntax import Expression, Literal, Name, Product
from armhand.kinematics import matrix_to_xyzabc, xyzabc_to_matrix

__all__ = ["ZERO_POSE", "PoseValue", "SystemValues", "Variables"]

ZERO_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PoseValue:
    xyzabc: tuple[float, ...]
    flag1: int | None = None
    flag2: int | None = None

    def matrix(self) -> np.ndarray:
        return xyzabc_to_matrix(np.array(self.xyzabc))


@dataclass(frozen=True)
class SystemValues:
    """The read-only system variables, computed when an expression needs them."""

    current_pose: Callable[[], PoseValue]  # P_CURR
    current_joints: Callable[[], tuple[float, ...]]  # J_CURR
    tool: Callable[[], PoseValue]  # P_TOOL
    base: Callable[[], PoseValue]  # P_BASE


class Variables:
    """User P/J variables plus the system ones."""

    def __init__(self, system: SystemValues) -> None:
        self.system = system
        self.positions: dict[str, PoseValue] = {}
        self.joints: dict[str, tuple[float, ...]] = {}

    def _system_position(self, name: str) -> PoseValue | None:
        readers = {
            "P_CURR": self.system.current_pose,
            "P_TOOL": self.system.tool,
            "P_BASE": self.system.base,
            "P_NTOOL": lambda: PoseValue(ZERO_POSE, 0, 0),
            "P_NBASE": lambda: PoseValue(ZERO_POSE, 0, 0),
        }
        reader = readers.get(name)
        return None if reader is None else reader()

    def position(self, expression: Expression) -> PoseValue:
        """The pose an expression denotes (a P name, a literal, or a product)."""
        if isinstance(expression, Literal):
            return PoseValue(expression.values, expression.flag1, expression.flag2)
        if isinstance(expression, Product):
            left, right = self.position(expression.left), self.position(expression.right)
            xyzabc = matrix_to_xyzabc(left.matrix() @ right.matrix())
            return PoseValue(tuple(float(v) for v in xyzabc), left.flag1, left.flag2)
        name = expression.text
        if name[0] != "P":
            raise Refusal(ILLEGAL_COMMAND, f"{name} is not a position variable")
        value = self._system_position(name)
        if value is None:
            value = self.positions.get(name)
        if value is None:
            raise Refusal(UNDEFINED_VARIABLE, f"{name} has not been assigned")
        return value

    def joint_values(self, expression: Expression) -> tuple[float, ...]:
        """The joint vector an expression denotes (a J name or a literal without flags)."""
        if isinstance(expression, Literal):
            if expression.flag1 is not None:
                raise Refusal(ILLEGAL_COMMAND, "a joint literal has no flags")
            return expression.values
        if isinstance(expression, Product):
            raise Refusal(ILLEGAL_COMMAND, "joint variables cannot be multiplied")
        name = expression.text
        if name[0] != "J":
            raise Refusal(ILLEGAL_COMMAND, f"{name} is not a joint variable")
        if name == "J_CURR":
            return self.system.current_joints()
        value = self.joints.get(name)
        if value is None:
            raise Refusal(UNDEFINED_VARIABLE, f"{name} has not been assigned")
        return value

    def is_joint_target(self, expression: Expression) -> bool:
        return isinstance(expression, Name) and expression.text[0] == "J"

    def assign(self, name: str, expression: Expression) -> None:
        if name[1] == "_":
            raise Refusal(ILLEGAL_COMMAND, f"{name} is a read-only system variable")
        if name[0] == "P":
            self.positions[name] = self.position(expression)
        else:
            self.joints[name] = tuple(float(v) for v in self.joint_values(expression))
