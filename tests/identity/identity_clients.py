"""Clients under an identity for the identity-key tests, and raw queries that count replies.

On loopback there is no router ACL: a test session simply claims an identity by the key it
sends on, which is what the server sees (the ACL, tested in tests/deploy, is what makes the
claim trustworthy in a lab)."""

from __future__ import annotations

import asyncio

import msgspec
import pytest
import zenoh

from armhand.client import Cell
from armhand.runtime import NoService, Refused

QUERY_TIMEOUT_S = 5.0


async def client_as(endpoint: str, prefix: str, identity: str | None, *, mode: str | None = None) -> Cell:
    """A client session on `endpoint` acting under `identity` (None: anonymous)."""
    return await Cell.open(prefix=prefix, connect=[endpoint], multicast_scouting=False, mode=mode,
                           identity=identity, name=f"client-{identity}")


async def until_served(device, timeout: float = 10.0) -> None:
    """Wait until `device` (cell.arm / cell.hand) answers on this client's key (a refusal,
    e.g. not_ready before its serial line is up, is an answer too)."""
    async with asyncio.timeout(timeout):
        while True:
            try:
                await device.get_state()
                return
            except Refused:
                return
            except NoService:
                await asyncio.sleep(0.05)


async def refused(call, code: str = "forbidden") -> str:
    """The message of the refusal `call` must end in, with `code`."""
    with pytest.raises(Refused) as error:
        await call
    assert error.value.code == code, error.value.message
    return error.value.message


def _replies(session: zenoh.Session, key: str, payload: bytes) -> list[zenoh.Reply]:
    return list(session.get(key, payload=payload, timeout=QUERY_TIMEOUT_S, consolidation=zenoh.ConsolidationMode.NONE))


async def raw_replies(session: zenoh.Session, key: str, body: dict) -> list[dict]:
    """Every reply a query on `key` gets, decoded; `{"ok": True, ...}` or a refusal map."""
    payload = msgspec.msgpack.encode(body)
    replies = await asyncio.to_thread(_replies, session, key, payload)
    return [msgspec.msgpack.decode((r.ok or r.err).payload.to_bytes()) for r in replies]
