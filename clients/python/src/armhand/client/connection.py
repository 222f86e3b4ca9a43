"""A client's connection to the cell: one Zenoh session, commands checked against the contract
before they leave and answered with the reply struct their command names.

`Cell` is the async API; `BlockingCell` (blocking.py) wraps it for scripts and notebooks.

The identity a connection acts under (`open_node(identity=...)`, else env ARMHAND_IDENTITY,
else the user name or certificate CN of its Zenoh config) picks the keys: with one, arm and
hand commands go to P/<device>/cmd/as/<identity> and lease tokens to
P/lease/<identity>/<id>; without, to the plain keys."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, TypeVar

import msgspec

from armhand.runtime import Node, Refused
from armhand.runtime.identity import resolve
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import DEFAULT_PREFIX, BadRequest, KeySpace, checked, decode_plain, encode
from armhand.schemas.common import Command, Reply

__all__ = ["ArrayLike", "Connection", "UnexpectedReply", "build", "expect", "open_node", "plain"]

C = TypeVar("C", bound=Command)
R = TypeVar("R", bound=Reply)


class ArrayLike(Protocol):
    """What `plain` turns into lists: numpy arrays (and numpy scalars), anything with `tolist`."""

    def tolist(self) -> Any: ...


class UnexpectedReply(Exception):
    """The service accepted the command but its answer is not the reply the contract names
    (a service of another contract version): the command may have taken effect."""


def plain(value: Any) -> Any:
    """numpy arrays and tuples into the lists the wire carries."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def before_sending(error: object, key: str) -> Refused:
    """The refusal for a request the client will not send: the same code a server gives."""
    return Refused("bad_request", f"{error} (refused before sending: nothing reached {key})")


def build(make: Callable[..., C], op: str, key: str, **fields: Any) -> C:
    """`make(**fields)` (a command struct, or `DeviceCommands.build` bound to `op`) with the
    values as the wire carries them. A field given as None is left out: None means "not
    given", so the field's default applies. A command that cannot be built (an unknown op,
    an unknown or missing field, a value its checks refuse) is refused `bad_request` naming
    `key`, as its server would refuse it."""
    try:
        return make(**{name: plain(value) for name, value in fields.items() if value is not None})
    except KeyError as error:  # str() of a KeyError is its repr: the sentence is its argument
        raise before_sending(error.args[0] if error.args else error, key) from None
    except (TypeError, ValueError) as error:
        raise before_sending(f"{op}: {error}", key) from None


def expect(kind: type[R], reply: Reply) -> R:
    """`reply` as the reply type a client method promises (it is its command's `reply`)."""
    if not isinstance(reply, kind):  # the schema names another reply for that op: fix the method
        raise TypeError(f"the reply is a {type(reply).__name__}, not a {kind.__name__}")
    return reply


_reply_decoders: dict[type[Reply], msgspec.msgpack.Decoder[Any]] = {}


def _decode_reply(payload: bytes, kind: type[Reply], command: Command, key: str) -> Reply:
    decoder = _reply_decoders.get(kind)
    if decoder is None:
        decoder = _reply_decoders[kind] = msgspec.msgpack.Decoder(kind)
    try:
        reply: Reply = decoder.decode(payload)
    except (msgspec.ValidationError, msgspec.DecodeError) as error:
        raise UnexpectedReply(
            f"{key} accepted {command.op_name()} but answered {_shown(payload)}, not a {kind.__name__}: {error}"
        ) from None
    return reply


def _shown(payload: bytes) -> str:
    try:
        return repr(decode_plain(payload))
    except msgspec.DecodeError:
        return f"{len(payload)} bytes that are not MessagePack"


class Connection:
    """Sends commands and returns their typed replies; plain queries (kinematics) with maps.

    Refusals raise armhand.runtime.Refused (with .code and .message); a missing service
    raises NoService; no answer in time raises RequestTimeout."""

    def __init__(self, node: Node, timeout: float = 10.0) -> None:
        self.node = node
        self.keys = node.keys
        self.identity = node.identity
        self.timeout = timeout
        # Set while this connection holds a motion lease (client/lease.py): moves then carry
        # it as `client`, which is how the servers tell the holder's moves from others'.
        self.lease_client: str | None = None

    async def send(self, key: str, command: Command, union: Any, *, ops: tuple[str, ...] = (),
                   timeout: float | None = None) -> Reply:
        """Send `command` to `key` once it has passed the decoder its server uses (`union`),
        and return its reply as `type(command).reply`. A field the server would refuse is
        refused `bad_request` here, and nothing is sent. The wait: `timeout`, else the
        command's own (`reply_timeout_s()`: moves in mode 'wait', wait_stop, run), else the
        connection's."""
        try:
            payload = checked(command, union, ops=ops)
        except BadRequest as error:
            raise before_sending(error, key) from None
        wait = timeout or command.reply_timeout_s() or self.timeout
        answer = await self.node.request(key, payload, timeout=wait)
        return _decode_reply(answer, type(command).reply, command, key)

    async def call(self, key: str, body: dict[str, Any], timeout: float | None = None) -> dict[str, Any]:
        """Send `body` (None values left out) as a plain map; return the decoded ok reply map.
        For the untagged queries (kinematics), whose servers check them."""
        cleaned = {k: plain(v) for k, v in body.items() if v is not None}
        reply = await self.node.request(key, encode(cleaned), timeout=timeout or self.timeout)
        answer: dict[str, Any] = decode_plain(reply)
        return answer


async def open_node(
    prefix: str = DEFAULT_PREFIX,
    connect: list[str] | tuple[str, ...] = (),
    listen: list[str] | tuple[str, ...] = (),
    multicast_scouting: bool = True,
    zenoh_config: str | None = None,
    mode: str | None = None,
    name: str = "client",
    identity: str | None = None,
) -> Node:
    """A client node; `identity` as in the module docstring (ValueError if not one key chunk)."""
    config = build_config(
        connect=connect, listen=listen, multicast_scouting=multicast_scouting,
        config_file=Path(zenoh_config) if zenoh_config else None, mode=mode,
    )  # fmt: skip
    keys = KeySpace(prefix)
    return await Node.open(config, keys, name, identity=resolve(identity, config))
