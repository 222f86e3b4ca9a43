"""The hand on the arm: palm and fingertips in the world, and arm IK for a palm target.

The arm's TOOL is the HANDHUB F_p (the palm frame relative to the flange), so the arm's
tool frame is the palm frame {p}: ``W_p = W_T(q_arm)`` and ``W_5j = W_p · p_5j(J)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arm import RV2A
from .hand import Talos

FloatArray = NDArray[np.float64]


class ArmHand:
    """An RV2A carrying a Talos hand (defaults: the packaged descriptions)."""

    def __init__(self, arm: RV2A | None = None, hand: Talos | None = None) -> None:
        self.arm = arm if arm is not None else RV2A()
        self.hand = hand if hand is not None else Talos()

    @property
    def tool(self) -> FloatArray:
        """The arm TOOL this pairing uses: the hand's HANDHUB F_p."""
        return self.hand.handhub

    def palm(self, q_arm: ArrayLike, base: ArrayLike | None = None) -> FloatArray:
        """Palm frame(s) in the world: q_arm (6,) -> (4, 4); (N, 6) -> (N, 4, 4)."""
        return self.arm.fk(q_arm, tool=self.tool, base=base)[0]

    def tips(self, q_arm: ArrayLike, J: ArrayLike, base: ArrayLike | None = None) -> FloatArray:
        """Fingertip frames in the world: (6,), (4, 5) -> (5, 4, 4); batches broadcast to (N, 5, 4, 4)."""
        palm = self.palm(q_arm, base=base)
        return palm[..., None, :, :] @ self.hand.fk(J)

    def arm_ik_for_palm(self, palm_target: ArrayLike, base: ArrayLike | None = None) -> FloatArray:
        """All eight arm postures putting the palm at ``palm_target`` (4x4 or MELFA vector; batched)."""
        return self.arm.ik(palm_target, tool=self.tool, base=base)

    def arm_ik_best_for_palm(
        self,
        palm_target: ArrayLike,
        q_now: ArrayLike,
        flag: int | None = None,
        base: ArrayLike | None = None,
    ):
        """RV2A.ik_best for a palm target: ``(q, flag)`` or None (batched as in ik_best)."""
        return self.arm.ik_best(palm_target, q_now, flag=flag, tool=self.tool, base=base)
