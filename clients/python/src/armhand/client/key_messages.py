"""What a key carries, and any payload turned into a JSON-able value.

The key space (armhand.schemas.keys) fixes which message a publication key carries:
`P/arm/state` an ArmState, `P/<device>/event` an Event, `P/vision/<camera>/objects`
VisionObjects, and so on. `decode_payload` reads a payload through that schema first, then
falls back to plain MessagePack, JSON text, UTF-8 text and finally hex, so any key can be
shown (`armhand echo`, `armhand hz`, recordings' exports).

`jsonable` turns the decoded value into what JSON can carry: NaN and infinities become
null (JSON has no NaN; the contract's NaN means "no value"), bytes become base64 strings
(as the contract's JSON Schema says of bytes fields)."""

from __future__ import annotations

import base64
import json
import math
from dataclasses import dataclass
from typing import Any

import msgspec

from armhand.schemas import BadRequest, KeySpace, decode
from armhand.schemas.arm import ArmState
from armhand.schemas.coord import CoordState
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState
from armhand.schemas.vision import VisionImage, VisionObjects

# What a payload that is not a schema message was read as.
MSGPACK = "msgpack"
JSON = "json"
TEXT = "text"
HEX = "hex"
EMPTY = "empty"

# Exact publication keys below the prefix, and their message type.
_EXACT: dict[str, type[msgspec.Struct]] = {
    "arm/state": ArmState, "arm/event": Event,
    "hand/state": HandState, "hand/event": Event,
    "coord/state": CoordState, "coord/event": Event,
}  # fmt: skip
# P/vision/<camera>/<part>: the part names the type, whatever the camera.
_VISION: dict[str, type[msgspec.Struct]] = {"objects": VisionObjects, "image": VisionImage}

# What each service declares, from the key space (relative to the prefix): what `armhand
# list` shows for a service whose declarations the admin space does not give.
SERVICE_KEYS: dict[str, dict[str, tuple[str, ...]]] = {
    "arm": {"publishes": ("arm/state", "arm/event"), "serves": ("arm/cmd", "arm/cmd/as/*")},
    "hand": {"publishes": ("hand/state", "hand/event"), "serves": ("hand/cmd", "hand/cmd/as/*")},
    "kin": {"publishes": (), "serves": tuple(f"kin/{q}" for q in
                                              ("arm/fk", "arm/ik", "arm/duration", "hand/fk", "hand/ik", "system/fk"))},
    "coord": {"publishes": ("coord/state", "coord/event"), "serves": ("coord/cmd",)},
    "monitor": {"publishes": (), "serves": (), "subscribes": ("arm/**", "hand/**", "coord/**", "vision/**")},
}  # fmt: skip


def service_keys(service: str) -> dict[str, tuple[str, ...]]:
    """What the key space gives `service` (a P/alive/<service> name) to declare, relative to
    the prefix; empty for a service it does not know. A camera's token is `vision-<camera>`."""
    if service.startswith("vision-") and len(service) > len("vision-"):
        camera = service[len("vision-"):]
        return {"publishes": (f"vision/{camera}/objects", f"vision/{camera}/image")}
    return SERVICE_KEYS.get(service, {})


def message_type(keys: KeySpace, key: str) -> type[msgspec.Struct] | None:
    """The schema message `key` (a concrete key) carries under `keys`' prefix, or None."""
    head = keys.prefix + "/"
    if not key.startswith(head):
        return None
    relative = key[len(head):]
    exact = _EXACT.get(relative)
    if exact is not None:
        return exact
    parts = relative.split("/")
    if len(parts) == 3 and parts[0] == "vision":
        return _VISION.get(parts[2])
    return None


@dataclass(frozen=True)
class Decoded:
    """A payload as read: `type` is the schema message's name, or MSGPACK / JSON / TEXT /
    HEX / EMPTY; `value` holds plain Python values (bytes kept as bytes, NaN as NaN);
    `schema_error` says why a key's own schema did not accept it, when it did not."""

    type: str
    value: Any
    schema_error: str | None = None


def decode_payload(keys: KeySpace, key: str, payload: bytes) -> Decoded:
    kind = message_type(keys, key)
    schema_error = None
    if kind is not None and payload:
        try:
            message: msgspec.Struct = decode(payload, kind)
            return Decoded(kind.__name__, msgspec.to_builtins(message, builtin_types=(bytes,)))
        except BadRequest as error:
            schema_error = f"not a valid {kind.__name__}: {error}"
    plain = _fallback(payload)
    return Decoded(plain.type, plain.value, schema_error)


def _fallback(payload: bytes) -> Decoded:
    if not payload:
        return Decoded(EMPTY, None)
    unpacked = _msgpack(payload)
    # A map or an array is MessagePack for sure (their first byte is no UTF-8 lead byte);
    # text such as "42" also reads as a MessagePack number, so text is tried before scalars.
    if isinstance(unpacked, dict | list):
        return Decoded(MSGPACK, unpacked)
    text = _printable_text(payload)
    if text is not None:
        try:
            return Decoded(JSON, json.loads(text))
        except ValueError:
            return Decoded(TEXT, text)
    if unpacked is not _NOT_MSGPACK:
        return Decoded(MSGPACK, unpacked)
    return Decoded(HEX, payload.hex())


_NOT_MSGPACK = object()


def _msgpack(payload: bytes) -> Any:
    try:
        return msgspec.msgpack.decode(payload)
    except (msgspec.DecodeError, RecursionError):
        return _NOT_MSGPACK


def _printable_text(payload: bytes) -> str | None:
    try:
        text = payload.decode("utf-8")
    except UnicodeDecodeError:
        return None
    return text if all(c.isprintable() or c in "\n\r\t" for c in text) else None


def jsonable(value: Any) -> Any:
    """`value` with only what JSON carries: NaN/inf -> None, bytes -> base64, keys -> str."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, bytes | bytearray | memoryview):
        return base64.b64encode(bytes(value)).decode("ascii")
    return value


def json_line(document: Any) -> str:
    """One line of strict JSON (no NaN), for JSON-lines output."""
    return json.dumps(jsonable(document), separators=(",", ":"), allow_nan=False)
