"""MessagePack encoding and validating decoding with a payload size cap.

Everything encodes to plain MessagePack maps (string keys, lists of rows for matrices),
so any msgpack library decodes it. Decoding validates types, shapes, finite numbers and
sizes, and turns every failure into a BadRequest naming the field."""

from __future__ import annotations

import re
from typing import Any, TypeVar

import msgspec

from armhand.schemas.common import Refusal

DEFAULT_MAX_PAYLOAD = 1 << 20  # 1 MiB
T = TypeVar("T")

_encoder = msgspec.msgpack.Encoder()
_decoders: dict[Any, msgspec.msgpack.Decoder[Any]] = {}


class BadRequest(ValueError):
    """A payload that cannot be accepted; str(self) is the sentence for the reply."""

    code = "bad_request"


def encode(message: Any) -> bytes:
    return _encoder.encode(message)


def decode_plain(payload: bytes) -> Any:
    return msgspec.msgpack.decode(payload)


def _decoder(kind: Any) -> msgspec.msgpack.Decoder[Any]:
    decoder = _decoders.get(kind)
    if decoder is None:
        decoder = _decoders[kind] = msgspec.msgpack.Decoder(kind)
    return decoder


def decode(
    payload: bytes | bytearray | memoryview | None,
    kind: type[T] | Any,
    *,
    max_bytes: int = DEFAULT_MAX_PAYLOAD,
    ops: tuple[str, ...] = (),
) -> T:
    """Decode and validate ``payload`` as ``kind``; raise BadRequest with a clear sentence.

    ``ops``, when given, lists the accepted ``op`` values so an unknown op's refusal says
    what would have been accepted."""
    if payload is None or len(payload) == 0:
        raise BadRequest("empty request; a MessagePack map is required" + _ops_hint(ops))
    if len(payload) > max_bytes:
        raise BadRequest(f"payload is {len(payload)} bytes; the limit is {max_bytes} bytes")
    try:
        message: T = _decoder(kind).decode(payload)
        return message
    except msgspec.ValidationError as error:
        raise BadRequest(_explain(str(error), ops)) from None
    except msgspec.DecodeError as error:
        raise BadRequest(f"payload is not valid MessagePack ({error}); a MessagePack map is required") from None
    except RecursionError:
        raise BadRequest("payload is nested too deeply") from None


_PATH = re.compile(r" - at `(?:\$\.?)?([^`]*)`(?: in `\$\.?([^`]*)`)?$")


def _explain(text: str, ops: tuple[str, ...]) -> str:
    """Rephrase msgspec's 'X - at `$.field`' as 'field: X', with the accepted ops where useful."""
    match = _PATH.search(text)
    where = ""
    if match:
        # "at `key` in `$.pw`" names a map key inside the field pw.
        where = f"{match.group(2)} ({match.group(1)})" if match.group(2) is not None else match.group(1)
    body = _PATH.sub("", text)
    if where == "op" or "missing required field `op`" in body:
        return f"op: {body}{_ops_hint(ops)}"
    if where:
        return f"{where}: {body}"
    if body.startswith("Expected `object`"):
        return body + "; a MessagePack map with an 'op' field is required" if ops else body
    return body


def _ops_hint(ops: tuple[str, ...]) -> str:
    return f" (accepted ops: {', '.join(ops)})" if ops else ""


def checked(command: msgspec.Struct, kind: Any, *, ops: tuple[str, ...] = ()) -> bytes:
    """``command`` encoded, once it has passed the decoder its server uses (``kind``): a
    client that sends these bytes knows the server will not refuse them as malformed.
    BadRequest names the field otherwise."""
    payload = encode(command)
    decode(payload, kind, ops=ops)
    return payload


def refusal(code: str, message: str) -> bytes:
    return encode(Refusal(code=code, message=message))  # type: ignore[arg-type]


def ops_of(*commands: type[msgspec.Struct]) -> tuple[str, ...]:
    """The 'op' tags of command classes, for error hints."""
    return tuple(str(c.__struct_config__.tag) for c in commands)  # every command has a string tag
