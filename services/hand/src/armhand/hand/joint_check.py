"""The outcome of checking a 4x5 joint matrix against the hand's usable ranges.

Produced by `HandCalibration.check_joints`; the hand server turns `violations` into an
`out_of_range` (or `invalid`) refusal before anything goes on the wire, and reports
`clamped` back to the caller when it asked for clamping.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

from armhand.hand.joint_matrix import joint_label

__all__ = ["JointCheck", "JointViolation", "ViolationReason"]

# out_of_range: outside the joint's usable range (clamping can fix it);
# not_actuated: a non-zero q1 on fingers 1-4, which have no abduction joint;
# not_finite: +-inf (NaN is not a violation: it means "leave that joint").
ViolationReason = Literal["out_of_range", "not_actuated", "not_finite"]


@dataclass(frozen=True)
class JointViolation:
    """One joint whose requested angle cannot be sent as asked."""

    finger: int
    joint: int
    angle_deg: float
    usable_deg: tuple[float, float]
    reason: ViolationReason = "out_of_range"
    clamped_deg: float | None = None  # set when clamp=True moved it into range

    def describe(self) -> str:
        """e.g. 'finger 1 (index) q2: 90 deg asked, usable -20..72 deg'."""
        lo, hi = self.usable_deg
        text = (f"{joint_label(self.finger, self.joint)}: {self.angle_deg:g} deg asked, "
                f"usable {lo:.4g}..{hi:.4g} deg")
        if self.reason == "not_actuated":
            text += " (fingers 1-4 have no q1: use 0 or NaN)"
        elif self.reason == "not_finite":
            text += " (not a finite number)"
        if self.clamped_deg is not None:
            text += f", clamped to {self.clamped_deg:.4g} deg"
        return text

    def as_dict(self) -> dict[str, object]:
        """Plain fields for a wire message (the server's refusal / clamp report)."""
        return {
            "finger": self.finger,
            "joint": self.joint,
            "angle_deg": self.angle_deg,
            "usable_deg": list(self.usable_deg),
            "reason": self.reason,
            "clamped_deg": self.clamped_deg,
        }


@dataclass(frozen=True)
class JointCheck:
    """Either pulses to send (`ok`) or the violations that refuse the whole move.

    `pulses`: channel -> pulse width in µs for every joint that is to move (NaN joints are
    absent), in finger-then-joint order; empty when refused.
    `clamped`: with clamp=True, the joints that were moved into their usable range.
    """

    pulses: Mapping[int, int] = field(default_factory=dict)
    violations: tuple[JointViolation, ...] = ()
    clamped: tuple[JointViolation, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "pulses", MappingProxyType(dict(self.pulses)))

    @property
    def ok(self) -> bool:
        return not self.violations

    def describe(self) -> str:
        if self.violations:
            return "; ".join(violation.describe() for violation in self.violations)
        if self.clamped:
            return "clamped: " + "; ".join(violation.describe() for violation in self.clamped)
        return f"ok: {len(self.pulses)} joints"
