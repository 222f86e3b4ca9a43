"""The motion lease (dead-man), and who may command a device, shared by the arm and hand servers.

A client that wants exclusive motion control declares a liveliness token and sends
`acquire` to each device server. The holder is the pair (identity, client): the identity
the command arrived under (`P/<dev>/cmd/as/<identity>`, see armhand.runtime.identity; None
on the plain key) and the `client` id it names. Its token is `P/lease/<identity>/<client>`
(`P/lease/<client>` without an identity). While a lease is held, only motion commands from
the same identity that carry `client: <id>` are taken; every other move is refused
`forbidden` before any byte goes to the device, and only the holder may release. The
token is the dead-man switch: Zenoh withdraws it when the holder's session ends or its
link times out (the transport lease, ~1 s in deploy/), and then the server stops the
device and frees the lease. `stop` is never gated (safety).

`require_identity` (on when the server's own Zenoh config is secured: the router then
authenticates every caller, and the ACL lets each send only on its own identity key): an
anonymous request may only stop and read (`open_ops`); anything else is refused
`forbidden`, naming the key to send it on.

Nobody holding a lease, and no require_identity, means no gating at all: clients that know
nothing of leases or identities work as before."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable, Iterable
from typing import Any

import zenoh

from armhand.runtime.errors import Refused
from armhand.runtime.identity import caller, display
from armhand.runtime.node import Node

# A token declared just before the acquire may still be on its way through the router: a
# loaded CI machine once took over 1 s to carry one to the second device.
_TOKEN_WAIT_S = 3.0
# on_lost(holder, why): stop the device and say so; awaited on the event loop. `holder` is
# how messages name it (`alice/run-1`, or `run-1` without an identity).
LostHandler = Callable[[str, str], Awaitable[None]]
Emit = Callable[..., None]
Holder = tuple[str | None, str]  # (identity, client)


class MotionLease:
    def __init__(self, node: Node, device_name: str, on_lost: LostHandler, *, emit: Emit | None = None,
                 require_identity: bool = False, open_ops: Iterable[str] = ()) -> None:
        self.node = node
        self.device = device_name
        self.on_lost = on_lost
        self.emit = emit
        self.require_identity = require_identity
        self.open_ops = frozenset(open_ops)
        self.holder: Holder | None = None
        # The lease tokens alive now, as the watch reports them (in the order Zenoh saw them
        # come and go), and an event set at each arrival for acquires waiting on one.
        self._present: set[str] = set()
        self._arrival = asyncio.Event()
        self._lost_tasks: set[asyncio.Task[None]] = set()
        self._watch: zenoh.Subscriber[Any] | None = None

    def start(self) -> None:
        """Watch every lease token, with and without identity (P/lease/**); call once the
        loop runs (watch_alive delivers on it)."""
        if self._watch is None:
            self._watch = self.node.watch_alive(self.node.keys.lease("**"), self._token_changed)
            self.node.log.info("commands", device=self.device, require_identity=self.require_identity)

    def token_key(self, identity: str | None, client: str) -> str:
        keys = self.node.keys
        return keys.lease(client) if identity is None else keys.lease_of(identity, client)

    @property
    def present(self) -> frozenset[str]:
        """The lease tokens alive now, as this server's watch sees them."""
        return frozenset(self._present)

    @property
    def holder_name(self) -> str | None:
        return None if self.holder is None else display(*self.holder)

    # -- the gate, before anything reaches the line ---------------------------------------

    def admit(self, op: str, client: str | None, *, motion: bool) -> None:
        """Raise forbidden unless the current caller may run `op` now (`client`: the
        command's client field; `motion`: whether `op` moves the device)."""
        identity = caller()
        if identity is None and self.require_identity and op not in self.open_ops:
            keys = self.node.keys
            raise Refused(
                "forbidden",
                f"{op}: the {self.device} takes only {', '.join(sorted(self.open_ops))} from "
                f"anonymous callers; send it on {keys.cmd_as(self.device, '*')[:-1]}<your identity> "
                "(the client does with --identity or an mTLS/user-password Zenoh config)",
            )
        if motion:
            self.check(client, op)

    def check(self, client: str | None, op: str) -> None:
        """Raise forbidden unless the current caller with `client` may run motion op `op`."""
        if self.holder is None or (caller(), client) == self.holder:
            return
        identity = caller()
        if client is None:
            who = "a command without client" + ("" if identity is None else f" from {identity!r}")
        else:
            who = f"client {display(identity, client)!r}"
        raise Refused("forbidden", f"{op}: the {self.device} is leased to {self.holder_name!r} (exclusive motion "
                                   f"control); {who} may not move it; stop stays open to everyone")

    # -- the ops ------------------------------------------------------------------------

    async def acquire(self, client: str) -> dict[str, Any]:
        mine: Holder = (caller(), client)
        key = self.token_key(*mine)
        if self.holder is not None and self.holder != mine:
            raise Refused("forbidden", f"the {self.device} is leased to {self.holder_name!r}; it must release it "
                                       f"(or its token {self.token_key(*self.holder)} go away) first")
        if not await self._token_present(key):
            raise Refused("not_ready", f"no liveliness token {key}: declare it before acquiring the {self.device} "
                                       "(it is what stops the device if you vanish)")
        if self.holder is not None and self.holder != mine:  # someone else won while we waited
            raise Refused("forbidden", f"the {self.device} is leased to {self.holder_name!r}")
        again = self.holder == mine
        self.holder = mine
        if not again:
            self._say(f"{self.device} leased to {self.holder_name!r}", "info", mine)
        return {"holder": client, "identity": mine[0]}

    async def release(self, client: str) -> dict[str, Any]:
        if self.holder is None:
            return {"holder": None}  # nothing to give back: releasing twice is harmless
        asking: Holder = (caller(), client)
        if self.holder != asking:
            raise Refused("forbidden", f"the {self.device} is leased to {self.holder_name!r}, "
                                       f"not to {display(*asking)!r}; only the holder may release it")
        self.holder = None
        self._say(f"{self.device} lease released by {display(*asking)!r}", "info", asking)
        return {"holder": None}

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
        if holder is None or key != self.token_key(*holder):
            return
        # Free the lease at once (nobody should wait on a dead holder), then stop the device.
        self.holder = None
        task = asyncio.get_running_loop().create_task(self._lost(holder, key))
        self._lost_tasks.add(task)
        task.add_done_callback(self._lost_tasks.discard)

    async def _lost(self, holder: Holder, key: str) -> None:
        name = display(*holder)
        why = f"lease holder {name!r} vanished (token {key} gone)"
        try:
            await self.on_lost(name, why)
            outcome = f"{why}: {self.device} stopped, lease released"
        except Exception as error:  # the stop failed (no link, ...): still say what happened
            self.node.log.error("lease_stop_failed", holder=name, error=str(error))
            outcome = f"{why}: lease released, but stopping the {self.device} failed: {error}"
        self._say(outcome, "error", holder)

    def _say(self, message: str, level: str, about: Holder) -> None:
        self.node.log.info("lease", device=self.device, message=message)
        if self.emit is not None:
            self.emit("lease", message, level=level,
                      data={"client": about[1], "identity": about[0], "holder": self.holder_name})
