"""MELFA R-protocol of the CR1-571 controller, sans-I/O (`1;1;<COMMAND>` CR out,
`QoK<answer>` / `QeR<no.>` CR back).

Commands are values that encode themselves (`Move("P1").encode() == b"1;1;EXECMOV P1\\r"`)
and refuse, with `LocalProtocolError`, anything the controller would reject; answers parse
into typed results; `Conversation` keeps the one command in flight and matches answers to it.
Nothing here opens a port or reads a clock.
"""

from armhand.arm.protocol.command_base import EDIT_SLOT, EXECUTION_SLOT, Command
from armhand.arm.protocol.control_commands import Control, ResetAlarm, Servo, Stop
from armhand.arm.protocol.conversation import (
    Conversation,
    ConversationBusy,
    Exchange,
    GarbledReply,
)
from armhand.arm.protocol.errors import LocalProtocolError, RemoteProtocolError
from armhand.arm.protocol.motion_commands import (
    ARC_KINDS,
    ArcKind,
    ArcMove,
    Move,
    MoveLinear,
)
from armhand.arm.protocol.query_commands import (
    QueryAlarm,
    QueryErrorMessage,
    QueryJoints,
    QueryPosition,
    QueryState,
)
from armhand.arm.protocol.replies import (
    RUN_MOVING,
    RUN_OPERATION_ENABLED,
    RUN_SERVO_ON,
    STOP_EMERGENCY,
    STOP_STOPPED,
    AlarmReport,
    ControllerState,
    ErrorMessage,
    JointsReport,
    PositionReport,
    Reply,
    parse_alarm,
    parse_error_message,
    parse_joints,
    parse_position,
    parse_reply,
    parse_state,
)
from armhand.arm.protocol.setting_commands import (
    ACCEL_RANGE,
    MAX_SPEED_MM_S,
    PERCENT_RANGE,
    Acceleration,
    Base,
    JointOverride,
    Override,
    Speed,
    Tool,
)
from armhand.arm.protocol.variable_commands import (
    CopyJoints,
    CopyPosition,
    SetJoints,
    SetPosition,
)
from armhand.arm.protocol.wire_format import MAX_LINE_BYTES, TERMINATOR

__all__ = [
    "ACCEL_RANGE", "ARC_KINDS", "EDIT_SLOT", "EXECUTION_SLOT", "MAX_LINE_BYTES", "MAX_SPEED_MM_S",
    "PERCENT_RANGE", "RUN_MOVING", "RUN_OPERATION_ENABLED", "RUN_SERVO_ON", "STOP_EMERGENCY",
    "STOP_STOPPED", "TERMINATOR",
    "Acceleration", "AlarmReport", "ArcKind", "ArcMove", "Base", "Command", "Control",
    "ControllerState", "Conversation", "ConversationBusy", "CopyJoints", "CopyPosition",
    "ErrorMessage", "Exchange", "GarbledReply", "JointOverride", "JointsReport",
    "LocalProtocolError", "Move", "MoveLinear", "Override", "PositionReport", "QueryAlarm",
    "QueryErrorMessage", "QueryJoints", "QueryPosition", "QueryState", "RemoteProtocolError",
    "Reply", "ResetAlarm", "Servo", "SetJoints", "SetPosition", "Speed", "Stop", "Tool",
    "parse_alarm", "parse_error_message", "parse_joints", "parse_position", "parse_reply",
    "parse_state",
]
