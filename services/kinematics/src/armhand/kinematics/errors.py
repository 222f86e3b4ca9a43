"""Refusals the kinematics raises; both are ValueErrors so callers may treat them alike.

They map onto the service's refusal codes (each class's ``code``, sent back as
``{"ok": false, "code": ...}``).
"""


class UnreachableError(ValueError):
    """No joint solution reaches the pose (code ``unreachable``)."""

    code = "unreachable"


class OutOfRangeError(ValueError):
    """A joint vector or setting lies outside its limits (code ``out_of_range``)."""

    code = "out_of_range"
