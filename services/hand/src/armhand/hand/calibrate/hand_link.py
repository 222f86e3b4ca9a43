"""The calibration tool's side of the hand server: its commands as typed structs over Zenoh,
with the motion lease held for the whole session.

The hand distribution has no client library (a hand PC installs none), so this speaks the
contract directly: armhand.schemas builds and checks each command as the server will decode
it, armhand.runtime's Node carries it. The lease is the client library's recipe: a
liveliness token P/lease/[<identity>/]<id> first, then `acquire`; every move names the id.
The token is the dead-man switch: if this tool dies, the server stops the hand."""

from __future__ import annotations

import asyncio
import contextlib
from typing import Any, TypeVar

from armhand.runtime import Node, NoService, Refused, RequestTimeout
from armhand.schemas import BadRequest, checked, decode
from armhand.schemas import hand as msg
from armhand.schemas.arm import Acquire, LeaseReply, Release, StopReply
from armhand.schemas.common import Command, Reply
from armhand.schemas.hand import HAND

__all__ = ["HandLink", "LeaseRefused"]

R = TypeVar("R", bound=Reply)
# How long the tool waits for a hand server that has just started (its liveliness token
# comes before its queryable answers).
FIND_SERVER_S = 10.0


class LeaseRefused(Exception):
    """The hand's motion lease cannot be had; the sentence says why and what to do."""


class HandLink:
    def __init__(self, node: Node, client_id: str) -> None:
        self.node = node
        self.client_id = client_id
        keys, identity = node.keys, node.identity
        self.cmd_key = keys.cmd_as("hand", identity) if identity else keys.device_key("hand", "cmd")
        self._token_key = keys.lease_of(identity, client_id) if identity else keys.lease(client_id)
        self._token: Any = None
        self.leased = False

    async def send(self, command: Command, reply: type[R], timeout: float = 10.0) -> R:
        """`command` (checked as the server decodes it) -> its reply struct; Refused, NoService
        or RequestTimeout otherwise."""
        try:
            payload = checked(command, HAND.union, ops=HAND.ops)
        except BadRequest as error:
            raise Refused("bad_request", f"{error} (not sent)") from None
        wait = command.reply_timeout_s() or timeout
        answer: R = decode(await self.node.request(self.cmd_key, payload, timeout=wait), reply)
        return answer

    async def find_server(self) -> msg.HandStateReply:
        """The hand's state, waiting up to FIND_SERVER_S for a server that is starting."""
        loop = asyncio.get_running_loop()
        give_up = loop.time() + FIND_SERVER_S
        while True:
            try:
                return await self.send(msg.HandGetState(), msg.HandStateReply, timeout=3.0)
            except (NoService, RequestTimeout):
                if loop.time() > give_up:
                    raise
                await asyncio.sleep(0.2)

    async def acquire(self) -> None:
        """Hold the hand's motion lease; LeaseRefused says who has it instead."""
        self._token = self.node.declare_token(self._token_key)
        try:
            await self.send(Acquire(client=self.client_id), LeaseReply)
        except Refused as error:
            self._drop_token()
            if error.code == "forbidden":
                raise LeaseRefused(
                    f"{error.message}. This tool moves the hand only while it holds the hand's motion lease: "
                    "wait until that holder is done (a coordinator run ends, another tool exits), then run it "
                    "again") from None
            raise LeaseRefused(f"the hand refused the lease ({error.code}): {error.message}") from None
        self.leased = True

    async def release(self) -> None:
        if self.leased:
            with contextlib.suppress(Refused, NoService, RequestTimeout):
                await self.send(Release(client=self.client_id), LeaseReply, timeout=3.0)
            self.leased = False
        self._drop_token()

    def _drop_token(self) -> None:
        if self._token is not None:
            with contextlib.suppress(Exception):  # gone already with the session
                self._token.undeclare()
            self._token = None

    # -- the ops the tool uses ------------------------------------------------------------

    async def move_pulse(self, channel: int, pulse_us: int, ms: int) -> msg.HandMoveReply:
        """One servo to `pulse_us`; ms 0 positions it (no time: it goes at its own speed)."""
        return await self.send(msg.MovePulses(pw={str(channel): pulse_us}, ms=ms, client=self.client_id),
                               msg.HandMoveReply)

    async def wait_stop(self, timeout_s: float) -> None:
        await self.send(msg.HandWaitStop(timeout_s=timeout_s), msg.HandWaitStopReply)

    async def stop(self) -> None:
        await self.send(msg.HandStop(), StopReply, timeout=3.0)

    async def state(self) -> msg.HandStateReply:
        return await self.send(msg.HandGetState(), msg.HandStateReply)
