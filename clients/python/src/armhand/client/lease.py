"""Exclusive motion control: hold the arm's and the hand's motion lease.

    async with lease(cell, "operator-1"):
        await cell.arm.mvj(q)          # carries client="operator-1"
        await cell.hand.move(J)

The liveliness token P/lease/<id> (P/lease/<identity>/<id> when the connection has an
identity, see connection.py) is the dead-man switch: if this process dies or loses its
link, Zenoh withdraws the token and both servers stop their device and free the lease.
While the block runs, this connection's moves carry `client=<id>`; others' are refused
`forbidden`. `stop` stays open to everyone."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager, suppress

from armhand.client.cell import Cell
from armhand.runtime import NoService, Refused, RequestTimeout


@asynccontextmanager
async def lease(
    cell: Cell, client_id: str | None = None, devices: tuple[str, ...] = ("arm", "hand")
) -> AsyncIterator[str]:
    """Hold the motion lease of `devices` as `client_id` (default: this node's run id);
    yields the id. Released, and the token undeclared, on exit whatever happened."""
    connection = cell.connection
    client_id = client_id or connection.node.run_id
    # The token first: the servers refuse an acquire whose token they cannot see.
    keys, identity = connection.keys, connection.identity
    token = connection.node.declare_token(keys.lease_of(identity, client_id) if identity else keys.lease(client_id))
    held: list[str] = []
    try:
        for device in devices:
            await getattr(cell, device).acquire(client_id)
            held.append(device)
        connection.lease_client = client_id
        yield client_id
    finally:
        connection.lease_client = None
        for device in reversed(held):
            # A server that is gone or refuses cannot keep us: the undeclare below frees it anyway.
            with suppress(Refused, NoService, RequestTimeout):
                await getattr(cell, device).release(client_id)
        with suppress(Exception):  # already undeclared when the session closed
            token.undeclare()
