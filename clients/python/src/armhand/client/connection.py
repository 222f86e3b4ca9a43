"""A client's connection to the cell: one Zenoh session, requests with decoded replies.

`Cell` is the async API; `BlockingCell` (blocking.py) wraps it for scripts and notebooks.

The identity a connection acts under (`open_node(identity=...)`, else env ARMHAND_IDENTITY,
else the user name or certificate CN of its Zenoh config) picks the keys: with one, arm and
hand commands go to P/<device>/cmd/as/<identity> and lease tokens to
P/lease/<identity>/<id>; without, to the plain keys."""

from __future__ import annotations

from typing import Any

from armhand.runtime import Node, Refused
from armhand.runtime.identity import resolve
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import DEFAULT_PREFIX, BadRequest, KeySpace, decode, decode_plain, encode


def plain(value: Any) -> Any:
    """numpy arrays and tuples into the lists the wire carries."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


class Connection:
    """Sends commands as MessagePack maps and returns the decoded ok reply.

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

    async def call(self, key: str, body: dict[str, Any], timeout: float | None = None, *, kind: Any = None,
                   ops: tuple[str, ...] = ()) -> dict[str, Any]:
        """Send `body` (None values left out) and return the decoded ok reply. With `kind` (a
        command type of armhand.schemas) the request first passes the decoder the server
        uses: a field error is refused `bad_request` here, and nothing is sent."""
        cleaned = {k: plain(v) for k, v in body.items() if v is not None}
        payload = encode(cleaned)
        if kind is not None:
            try:
                decode(payload, kind, ops=ops)
            except BadRequest as error:
                raise Refused("bad_request", f"{error} (refused before sending: nothing reached {key})") from None
        reply = await self.node.request(key, payload, timeout=timeout or self.timeout)
        return decode_plain(reply)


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
        config_file=zenoh_config, mode=mode,
    )  # fmt: skip
    keys = KeySpace(prefix)
    return await Node.open(config, keys, name, identity=resolve(identity, config))
