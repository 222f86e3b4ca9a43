"""armhand wire contract: every message, command and reply, the key space and the codec.

Plain MessagePack decodes everything here; ``decode`` validates on the way in. The key
space, with its identity keys (a contract extension), is in ``keys``."""

from armhand.schemas.codec import (
    DEFAULT_MAX_PAYLOAD,
    BadRequest,
    checked,
    decode,
    decode_plain,
    encode,
    ops_of,
    refusal,
)
from armhand.schemas.common import ERROR_CODES, SCHEMA_VERSION, Message, Refusal, Reply
from armhand.schemas.keys import DEFAULT_PREFIX, KeySpace

__all__ = [
    "DEFAULT_MAX_PAYLOAD", "DEFAULT_PREFIX", "ERROR_CODES", "SCHEMA_VERSION",
    "BadRequest", "KeySpace", "Message", "Refusal", "Reply",
    "checked", "decode", "decode_plain", "encode", "ops_of", "refusal",
]  # fmt: skip
