"""SSC-32 wire protocol, sans-I/O: commands to bytes, received bytes to replies.

Nothing here touches a port or a clock (in the style of h11/wsproto): the hand server
encodes a command, writes the bytes itself, and feeds whatever the port returns into a
`ReplyParser`, which knows which replies the commands in flight owe.

    commands  the commands and their bytes (`encode`), refusing what the SSC-32 must not get
    replies   the typed answers
    parser    `ReplyParser`: bytes in, replies out, in the order the commands were sent
    errors    LocalProtocolError (ours), RemoteProtocolError (the controller's bytes)
"""

from armhand.hand.protocol.commands import (
    CHANNELS,
    MAX_SPEED_US_PER_S,
    MAX_TIME_MS,
    PULSE_MAX_US,
    PULSE_MIN_US,
    PULSE_OFF,
    TERMINATOR,
    Command,
    GroupMove,
    QueryMoving,
    QueryPulses,
    QueryVersion,
    ServoMove,
    StopServo,
    encode,
    expected_reply_length,
)
from armhand.hand.protocol.errors import LocalProtocolError, RemoteProtocolError
from armhand.hand.protocol.parser import ReplyParser
from armhand.hand.protocol.replies import MovingReply, PulsesReply, Reply, VersionReply

__all__ = [
    "CHANNELS",
    "MAX_SPEED_US_PER_S",
    "MAX_TIME_MS",
    "PULSE_MAX_US",
    "PULSE_MIN_US",
    "PULSE_OFF",
    "TERMINATOR",
    "Command",
    "GroupMove",
    "LocalProtocolError",
    "MovingReply",
    "PulsesReply",
    "QueryMoving",
    "QueryPulses",
    "QueryVersion",
    "RemoteProtocolError",
    "Reply",
    "ReplyParser",
    "ServoMove",
    "StopServo",
    "VersionReply",
    "encode",
    "expected_reply_length",
]
