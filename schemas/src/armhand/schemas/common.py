"""Pieces every message shares: the schema version, the publication stamp, error codes,
refusals and the numeric field types.

Matrices travel as lists of rows. Shapes are checked by the decoder (``Meta`` lengths), and
finiteness by ``__post_init__`` so the error names the field and says what is accepted.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import msgspec
from msgspec import Meta

SCHEMA_VERSION = 1

ErrorCode = Literal[
    "bad_request",
    "out_of_range",
    "unreachable",
    "busy",
    "not_ready",
    "device_error",
    "timeout",
    "forbidden",
    "internal",
]
ERROR_CODES: tuple[str, ...] = ErrorCode.__args__  # type: ignore[attr-defined]

Mode = Annotated[
    Literal["now", "wait"],
    Meta(description="now: stop the running move first; wait: start once it has ended "
         "(left out: refused busy while the device moves)"),
]

Vec6 = Annotated[list[float], Meta(min_length=6, max_length=6, description="6 numbers")]
Row4 = Annotated[list[float], Meta(min_length=4, max_length=4)]
Mat4 = Annotated[list[Row4], Meta(min_length=4, max_length=4, description="4x4 homogeneous transform, list of rows")]
Row5 = Annotated[list[float], Meta(min_length=5, max_length=5)]
Mat5x5 = Annotated[list[Row5], Meta(min_length=5, max_length=5)]
OptRow5 = Annotated[list[float | None], Meta(min_length=5, max_length=5)]
HandJoints = Annotated[
    list[OptRow5],
    Meta(min_length=4, max_length=4, description="4x5 joint matrix: rows q1..q4, columns fingers 1..5 (deg)"),
]
Flag = Annotated[int, Meta(ge=0, le=7, description="posture flag FL1, 0..7")]

# A position target: a variable name ("P1", "P1*P3", "P_CURR"), a MELFA vector
# [x, y, z, a, b, c] or a 4x4 matrix. msgspec allows one array type per union, so the
# vector/matrix distinction is made in checks.position_target.
PositionTarget = str | list[float | list[float]]


class Message(msgspec.Struct, kw_only=True, forbid_unknown_fields=False):
    """Base of every publication: stamped by the publisher, not by the author."""

    v: int = SCHEMA_VERSION
    seq: int = 0
    run: str = ""
    t: float = 0.0


class Reply(msgspec.Struct, kw_only=True):
    """Base of every successful command reply (sent with ``reply``).

    Clients decode a reply into the struct its command names (``Command.reply``); fields the
    client does not know are ignored, so a newer server's additions do not break it.
    ``reply["field"]`` reads a field as when replies were plain maps."""

    ok: bool = True

    def __getitem__(self, name: str) -> Any:
        try:
            return getattr(self, name)
        except AttributeError:
            raise KeyError(name) from None

    def get(self, name: str, default: Any = None) -> Any:
        return getattr(self, name, default)

    def to_dict(self) -> dict[str, Any]:
        """The reply as the plain map the wire carries."""
        plain: dict[str, Any] = msgspec.to_builtins(self)
        return plain


class Refusal(msgspec.Struct, kw_only=True):
    """A refused command (sent with ``reply_err``). Nothing moved."""

    ok: bool = False
    code: ErrorCode
    message: str


class Command(msgspec.Struct, kw_only=True, forbid_unknown_fields=True, omit_defaults=True, tag_field="op"):
    """Base of every command. Unknown fields are refused so a typo never goes unnoticed.

    What a server and its clients need to know about an op beyond its fields lives here, once:
    ``reply`` (the struct the server answers with), ``motion`` (it moves the device, so a held
    motion lease gates it), ``reads`` (it only reads: no ``accepted`` event, and it stays open
    to callers without an identity) and ``reply_timeout_s`` (how long a client waits for the
    answer when the op itself may take long)."""

    reply: ClassVar[type[Reply]] = Reply
    motion: ClassVar[bool] = False
    reads: ClassVar[bool] = False

    @classmethod
    def op_name(cls) -> str:
        return str(cls.__struct_config__.tag)

    def reply_timeout_s(self) -> float | None:
        """Seconds a client should wait for the reply; None: the connection's default."""
        return None


class Request(msgspec.Struct, kw_only=True, forbid_unknown_fields=True):
    """Base of an untagged query body (kinematics)."""
