"""The motion lease (dead-man, issue 8 item 4), shared by the arm and hand servers.

A client that wants exclusive motion control declares the liveliness token P/lease/<id> and
sends `acquire` to each device server. While it holds the lease, only motion commands that
carry `client: <id>` are taken; everything else that moves is refused `forbidden` before
any byte goes to the device. The token is the dead-man switch: Zenoh withdraws it when the
holder's session ends or its link times out (the transport lease, ~1 s in deploy/), and
then the server stops the device and frees the lease. `stop` is never gated (safety).

Nobody holding a lease means no gating at all: clients that know nothing of leases work
as before."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable

from armhand.runtime.errors import Refused
from armhand.runtime.node import Node

# A token declared just before the acquire may still be on its way through the router: a
# loaded CI machine once took over 1 s to carry one to the second device.
_TOKEN_WAIT_S = 3.0
# on_lost(client, why): stop the device and say so; awaited on the event loop.
LostHandler = Callable[[str, str], Awaitable[None]]
Emit = Callable[..., None]


class MotionLease:
    def __init__(self, node: Node, device_name: str, on_lost: LostHandler, *, emit: Emit | None = None) -> None:
        self.node = node
        self.device = device_name
        self.on_lost = on_lost
        self.emit = emit
        self.holder: str | None = None
        # The lease tokens alive now, as the watch reports them (in the order Zenoh saw them
        # come and go), and an event set at each arrival for acquires waiting on one.
        self._present: set[str] = set()
        self._arrival = asyncio.Event()
        self._lost_tasks: set[asyncio.Task] = set()
        self._watch = None

    def start(self) -> None:
        """Watch every lease token; call once the loop runs (watch_alive delivers on it)."""
        if self._watch is None:
            self._watch = self.node.watch_alive(self.node.keys.lease("*"), self._token_changed)

    # -- the ops ------------------------------------------------------------------------

    async def acquire(self, client: str) -> dict:
        key = self.node.keys.lease(client)
        if self.holder is not None and self.holder != client:
            raise Refused("forbidden", f"the {self.device} is leased to {self.holder!r}; it must release it "
                                       f"(or its token {self.node.keys.lease(self.holder)} go away) first")
        if not await self._token_present(key):
            raise Refused("not_ready", f"no liveliness token {key}: declare it before acquiring the {self.device} "
                                       "(it is what stops the device if you vanish)")
        if self.holder is not None and self.holder != client:  # someone else won while we waited
            raise Refused("forbidden", f"the {self.device} is leased to {self.holder!r}")
        again = self.holder == client
        self.holder = client
        if not again:
            self._say(f"{self.device} leased to {client!r}", "info", client)
        return {"holder": client}

    async def release(self, client: str) -> dict:
        if self.holder is None:
            return {"holder": None}  # nothing to give back: releasing twice is harmless
        if self.holder != client:
            raise Refused("forbidden", f"the {self.device} is leased to {self.holder!r}, not to {client!r}")
        self.holder = None
        self._say(f"{self.device} lease released by {client!r}", "info", client)
        return {"holder": None}

    def check(self, client: str | None, op: str) -> None:
        """Raise forbidden unless `client` may run motion op `op` now."""
        if self.holder is None or client == self.holder:
            return
        who = "a command without client" if client is None else f"client {client!r}"
        raise Refused("forbidden", f"{op}: the {self.device} is leased to {self.holder!r} (exclusive motion "
                                   f"control); {who} may not move it; stop stays open to everyone")

    # -- the dead-man -------------------------------------------------------------------

    async def _token_present(self, key: str) -> bool:
        """Whether `key` is alive, waiting up to _TOKEN_WAIT_S for it to arrive."""
        try:
            async with asyncio.timeout(_TOKEN_WAIT_S):
                while key not in self._present:
                    await self._arrival.wait()
        except TimeoutError:
            return False
        return True

    def _token_changed(self, key: str, alive: bool) -> None:  # event loop (Node.watch_alive)
        if alive:
            self._present.add(key)
            arrival, self._arrival = self._arrival, asyncio.Event()
            arrival.set()  # every waiting acquire looks again
            return
        self._present.discard(key)
        holder = self.holder
        if holder is None or key != self.node.keys.lease(holder):
            return
        # Free the lease at once (nobody should wait on a dead holder), then stop the device.
        self.holder = None
        task = asyncio.get_running_loop().create_task(self._lost(holder, key))
        self._lost_tasks.add(task)
        task.add_done_callback(self._lost_tasks.discard)

    async def _lost(self, holder: str, key: str) -> None:
        why = f"lease holder {holder!r} vanished (token {key} gone)"
        try:
            await self.on_lost(holder, why)
            outcome = f"{why}: {self.device} stopped, lease released"
        except Exception as error:  # the stop failed (no link, ...): still say what happened
            self.node.log.error("lease_stop_failed", client=holder, error=str(error))
            outcome = f"{why}: lease released, but stopping the {self.device} failed: {error}"
        self._say(outcome, "error", holder)

    def _say(self, message: str, level: str, client: str) -> None:
        self.node.log.info("lease", device=self.device, message=message)
        if self.emit is not None:
            self.emit("lease", message, level=level, data={"client": client, "holder": self.holder})
