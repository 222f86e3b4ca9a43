"""Error numbers and texts of the simulated CR1 (what QeR, ERROR and ERRORMES report).

The command refusals are the ones seen on the real controller (5600, 5630, 5640, 6010,
6020). The alarm numbers are this simulator's choice, modelled on the MELFA ranges (2xxx
servo and joint range, 3xxx program statements, 4xxx positions and paths): a driver must
read the number from the answer and the text from ERRORMES, never hard-code them.

Refusals answer `QeR<no.>` and change nothing. Alarms answer `QeR<no.>` too, but stay
pending (DSTATE shows the number, ERROR reports it, answers turn lower-case) until RSTALRM.
"""

from __future__ import annotations

__all__ = ["ALARM_LEVEL", "MESSAGES", "Alarm", "Refusal", "joint_limit_alarm", "message_for"]

# -- refusals: the command is not executed, no alarm --------------------------------------
CANNOT_EXECUTE_DURING_ALARM = 5600
SERVO_OFF = 5630
BUSY_RUNNING = 5640
ILLEGAL_COMMAND = 6010
OPERATION_DISABLED = 6020
ARGUMENT_OUT_OF_RANGE = 3110  # SPD/OVRD/JOVRD/ACCEL outside their ranges
UNDEFINED_VARIABLE = 3320  # a variable used before it was assigned

# -- alarms: pending until RSTALRM --------------------------------------------------------
COLLISION_DETECTED = 1010  # raised from outside the command stream (the fault switch)
JOINT_LIMIT_BASE = 2600  # 2601..2606: joint Jn would leave its limits (target or path)
POSITION_OUT_OF_RANGE = 4220  # no posture (or not the requested FL1) reaches the target
PATH_OUT_OF_RANGE = 4230  # an MVS line or an arc leaves the workspace or changes posture
POSTURE_MISMATCH = 4240  # MVS target whose FL1 differs from the current posture
ARC_UNDEFINED = 4270  # arc points coincide or lie on one line

ALARM_LEVEL = "L"  # low level: motion stops, servo stays on

MESSAGES: dict[int, str] = {
    CANNOT_EXECUTE_DURING_ALARM: "Cannot execute during an error (reset the alarm first)",
    SERVO_OFF: "Cannot execute during servo off",
    BUSY_RUNNING: "Cannot execute during RUN (the robot is moving)",
    ILLEGAL_COMMAND: "Illegal command",
    OPERATION_DISABLED: "Operation disabled (no CNTLON)",
    ARGUMENT_OUT_OF_RANGE: "Argument out of range",
    UNDEFINED_VARIABLE: "Variable not defined",
    POSITION_OUT_OF_RANGE: "Position is out of the operating range",
    PATH_OUT_OF_RANGE: "Path leaves the operating range",
    POSTURE_MISMATCH: "Structure flag of the target differs from the current one",
    ARC_UNDEFINED: "Arc cannot be calculated from the given points",
    COLLISION_DETECTED: "Collision detected",
}
for _joint in range(1, 7):
    MESSAGES[JOINT_LIMIT_BASE + _joint] = f"J{_joint} joint is out of its operating range"


def message_for(no: int) -> str:
    return MESSAGES.get(no, f"Error {no:04d} (no description in the simulator)")


def joint_limit_alarm(joint_index: int) -> int:
    """Alarm number for joint index 0..5."""
    return JOINT_LIMIT_BASE + joint_index + 1


class Refusal(Exception):
    """Raised inside the simulator to answer QeR<no> without changing anything."""

    def __init__(self, no: int, detail: str = "") -> None:
        super().__init__(f"{no}: {detail or message_for(no)}")
        self.no = no
        self.detail = detail


class Alarm(Exception):
    """Raised inside the simulator to answer QeR<no> and leave the alarm pending."""

    def __init__(self, no: int, detail: str = "") -> None:
        super().__init__(f"{no}: {detail or message_for(no)}")
        self.no = no
        self.detail = detail
