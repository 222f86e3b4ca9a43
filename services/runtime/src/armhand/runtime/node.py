"""One Zenoh session per process, bridged into asyncio.

Zenoh's Python API is synchronous and its callbacks run on Zenoh's threads. Everything
here hands work to the event loop with ``call_soon_threadsafe`` and never blocks a Zenoh
thread. Queryables run a coroutine per query and send exactly one reply, whatever the
handler does: ``reply`` for a result, ``reply_err`` for a refusal, ``internal`` (with the
traceback logged) when the handler raises.

A command queryable served with an ``identity_key`` (``P/<device>/cmd/as/*``) is declared
on that key too, and its handler runs with ``armhand.runtime.identity.CALLER`` set to the
identity the query's key carries (None on the plain key)."""

from __future__ import annotations

import asyncio
import contextlib
import secrets
import time
from collections.abc import Awaitable, Callable
from typing import Any

import msgspec
import zenoh

from armhand.runtime.errors import NoService, Refused, RequestTimeout
from armhand.runtime.get_replies import all_replies
from armhand.runtime.identity import CALLER
from armhand.runtime.latest_sample import LatestSample
from armhand.runtime.logs import EventLog
from armhand.runtime.publisher import StampedPublisher
from armhand.schemas import DEFAULT_MAX_PAYLOAD, BadRequest, KeySpace, decode, encode, refusal
from armhand.schemas.common import Refusal
from armhand.schemas.keys import check_identity

Handler = Callable[[Any], Awaitable[Any]]
# The caller's identity from the key a query arrived on (None: anonymous), or Refused.
CallerOf = Callable[[str], str | None]
SampleHandler = Callable[[str, bytes], None]
AliveHandler = Callable[[str, bool], None]

_REFUSAL = msgspec.msgpack.Decoder(Refusal)


# Samples and replies are handed to the loop from the Zenoh thread that received them, not
# from a Python thread per callback (zenoh-python's default): a device server publishes an
# event before it replies, and with a thread per callback the reply could reach the loop
# first. The callbacks only schedule work on the loop, so the network thread is not held.
_INDIRECT = False


class Node:
    """A process's Zenoh session plus the asyncio bridge to it."""

    def __init__(self, session: zenoh.Session, keys: KeySpace, name: str, loop: asyncio.AbstractEventLoop,
                 *, identity: str | None = None) -> None:
        self.session = session
        self.keys = keys
        self.name = name
        # The identity this process acts under (its certificate CN or user name), None when
        # anonymous: clients send on identity keys with it (armhand.runtime.identity).
        self.identity = identity
        self.run_id = secrets.token_hex(6)
        self.log = EventLog(name)
        self._loop = loop
        self._declared: list[Any] = []
        self._in_flight: set[asyncio.Task[None]] = set()
        self._closed = False
        # The liveliness token waiting for the first queryable (declare_alive_once_serving).
        self._alive_pending: str | None = None
        # Benchmarks time the server's own share of a request with this: called on the loop
        # with the monotonic times a query reached this process and its reply went to Zenoh.
        self.answer_clock: Callable[[float, float], None] | None = None

    @classmethod
    async def open(cls, config: zenoh.Config, keys: KeySpace, name: str, *, identity: str | None = None) -> Node:
        loop = asyncio.get_running_loop()
        session = await loop.run_in_executor(None, zenoh.open, config)
        return cls(session, keys, name, loop, identity=identity)

    # -- outgoing -----------------------------------------------------------------------

    def publisher(self, key: str, *, reliable: bool = False) -> StampedPublisher:
        publisher = StampedPublisher(self.session, key, self.run_id, reliable=reliable)
        self._declared.append(publisher)
        return publisher

    def declare_alive(self, service: str | None = None) -> zenoh.LivelinessToken:
        token = self.session.liveliness().declare_token(self.keys.alive(service or self.name))
        self._declared.append(token)
        return token

    def declare_alive_once_serving(self, service: str | None = None) -> None:
        """Declare P/alive/<service> once this node serves: on the loop turn after its first
        queryable is declared (at once if one already is), so every queryable a service
        declares in one go is there before the token. A client that sees a service alive then
        finds it answering."""
        name = service or self.name
        if any(isinstance(declared, zenoh.Queryable) for declared in self._declared):
            self.declare_alive(name)
        else:
            self._alive_pending = name

    def _now_serving(self) -> None:
        if self._alive_pending is not None:
            self._loop.call_soon(self._declare_pending_alive)

    def _declare_pending_alive(self) -> None:
        if self._alive_pending is not None and not self._closed:
            name, self._alive_pending = self._alive_pending, None
            self.declare_alive(name)

    def declare_token(self, key: str) -> zenoh.LivelinessToken:
        token = self.session.liveliness().declare_token(key)
        self._declared.append(token)
        return token

    async def request(self, key: str, body: Any, timeout: float = 10.0) -> bytes:
        """Query `key` and return the ok reply's payload.

        Raises NoService when nothing serves the key, Refused for a reply_err carrying a
        refusal, RequestTimeout when the service does not answer in time."""
        payload = body if isinstance(body, bytes | bytearray) else encode(body)
        future: asyncio.Future[bytes] = self._loop.create_future()

        def settle(kind: str, data: bytes | None) -> None:
            if future.done():
                return
            if kind == "ok":
                future.set_result(data or b"")
            elif kind == "err":
                try:
                    refused = _REFUSAL.decode(data or b"")
                    future.set_exception(Refused(refused.code, refused.message))
                except (msgspec.DecodeError, msgspec.ValidationError, ValueError):
                    # Zenoh's own query timeout comes as a reply error with a plain text payload.
                    future.set_exception(
                        RequestTimeout(
                            f"{key}: no answer within {timeout} s ({(data or b'').decode(errors='replace')})"
                        )
                    )
            else:
                future.set_exception(NoService(f"nothing serves {key}; is that service running and reachable?"))

        def on_reply(reply: zenoh.Reply) -> None:  # Zenoh thread
            sample = reply.ok
            if sample is not None:
                self._call_soon(settle, "ok", sample.payload.to_bytes())
            elif (error := reply.err) is not None:
                self._call_soon(settle, "err", error.payload.to_bytes())

        def on_done() -> None:  # Zenoh thread: the query is finished
            self._call_soon(settle, "none", None)

        self.session.get(
            key,
            zenoh.handlers.Callback(on_reply, on_done, indirect=_INDIRECT),
            payload=payload,
            timeout=timeout,
            consolidation=zenoh.ConsolidationMode.NONE,
        )
        try:
            async with asyncio.timeout(timeout + 1.0):
                return await future
        except TimeoutError:
            raise RequestTimeout(f"{key}: no answer within {timeout} s") from None

    async def alive(self, key_expr: str, timeout: float = 2.0) -> list[str]:
        """Keys of the liveliness tokens present now under `key_expr`."""
        replies = await all_replies(lambda handler: self.session.liveliness().get(key_expr, handler, timeout=timeout),
                                    timeout)
        return sorted(reply.key for reply in replies if reply.ok)

    # -- incoming -----------------------------------------------------------------------

    def serve(
        self,
        key: str,
        handler: Handler,
        kind: Any,
        *,
        ops: tuple[str, ...] = (),
        max_bytes: int = DEFAULT_MAX_PAYLOAD,
        identity_key: str | None = None,
    ) -> zenoh.Queryable[Any]:
        """Declare a queryable; `handler(command)` is awaited on the event loop.

        With `identity_key` (a key expression ending in `/*`, e.g. `P/arm/cmd/as/*`) it is
        declared there too: the handler then sees the caller's identity via
        `armhand.runtime.identity.caller()`. A query whose key is a wildcard, or whose
        identity chunk is not a valid identity, is refused `forbidden` unhandled, and every
        query still gets exactly one reply (a wildcard covering both keys is answered by
        the plain one only)."""

        def declare(
            on_key: str, caller_of: CallerOf, answered_elsewhere: Callable[[str], bool] | None = None
        ) -> zenoh.Queryable[Any]:
            def on_query(query: zenoh.Query) -> None:  # Zenoh thread
                if answered_elsewhere is not None and answered_elsewhere(str(query.key_expr)):
                    query.drop()  # finalise without a reply: the other queryable gives the one reply
                    return
                received_at = time.monotonic()
                payload = query.payload.to_bytes() if query.payload is not None else None
                if not self._call_soon(self._start_answer, query, payload, handler, kind, ops, max_bytes, received_at,
                                       caller_of):
                    query.reply_err(refusal("not_ready", f"{self.name} is shutting down"))
                    query.drop()

            return self._declare_queryable(on_key, on_query)

        if identity_key is None:
            return declare(key, _anonymous)
        plain_caller, as_caller = _identity_callers(key, identity_key)
        plain = zenoh.KeyExpr(key)

        def covers_plain(query_key: str) -> bool:  # only a wildcard query reaches both queryables
            return ("*" in query_key or "$" in query_key) and zenoh.KeyExpr(query_key).intersects(plain)

        queryable = declare(key, plain_caller)
        declare(identity_key, as_caller, covers_plain)
        return queryable

    def serve_pure(
        self,
        key: str,
        handler: Callable[[Any], Any],
        kind: Any,
        *,
        inline_bytes: int = 16 * 1024,
        max_bytes: int = DEFAULT_MAX_PAYLOAD,
    ) -> zenoh.Queryable[Any]:
        """Declare a queryable for a pure, thread-safe function of the request (no shared
        state, no I/O): small requests are answered on the Zenoh callback thread, which
        saves the event-loop hop; larger ones go to a worker thread so a Zenoh thread is
        never held for long."""

        def answer(query: zenoh.Query, payload: bytes | None) -> None:
            try:
                command = decode(payload, kind, max_bytes=max_bytes)
                self._send(query, True, encode(_with_ok(handler(command))))
            except Exception as error:
                self._send(query, False, self._refusal_for(error, query))

        def on_query(query: zenoh.Query) -> None:  # Zenoh thread
            payload = query.payload.to_bytes() if query.payload is not None else None
            if payload is not None and len(payload) > inline_bytes:
                if not self._call_soon(self._loop.run_in_executor, None, answer, query, payload):
                    self._send(query, False, refusal("not_ready", f"{self.name} is shutting down"))
            else:
                answer(query, payload)

        return self._declare_queryable(key, on_query)

    def _declare_queryable(self, key: str, on_query: Callable[[zenoh.Query], None]) -> zenoh.Queryable[Any]:
        queryable = self.session.declare_queryable(key, zenoh.handlers.Callback(on_query), complete=True)
        self._declared.append(queryable)
        self._now_serving()
        return queryable

    def _start_answer(self, query: zenoh.Query, payload: bytes | None, handler: Handler, kind: Any,
                      ops: tuple[str, ...], max_bytes: int, received_at: float, caller_of: CallerOf) -> None:
        task = self._loop.create_task(
            self._answer(query, payload, handler, kind, ops, max_bytes, received_at, caller_of)
        )
        self._in_flight.add(task)
        task.add_done_callback(self._in_flight.discard)

    async def _answer(self, query: zenoh.Query, payload: bytes | None, handler: Handler, kind: Any,
                      ops: tuple[str, ...], max_bytes: int, received_at: float, caller_of: CallerOf) -> None:
        try:
            # Set in this query's own task: concurrent queries each see their own caller.
            CALLER.set(caller_of(str(query.key_expr)))
            command = decode(payload, kind, max_bytes=max_bytes, ops=ops)
            result = await handler(command)
            ok, body = True, encode(_with_ok(result))
        except asyncio.CancelledError:
            ok, body = False, refusal("not_ready", f"{self.name} is shutting down")
        except Exception as error:
            ok, body = False, self._refusal_for(error, query)
        self._send(query, ok, body)
        if self.answer_clock is not None:
            self.answer_clock(received_at, time.monotonic())

    def _refusal_for(self, error: Exception, query: zenoh.Query) -> bytes:
        if isinstance(error, BadRequest):
            return refusal("bad_request", str(error))
        if isinstance(error, Refused):
            return refusal(error.code, error.message)
        # A service never dies on input: answer, and log with the traceback.
        self.log.error("handler_failed", exc_info=True, key=str(query.key_expr))
        return refusal("internal", f"internal error in {self.name}: {type(error).__name__}: {error}")

    @staticmethod
    def _send(query: zenoh.Query, ok: bool, body: bytes) -> None:
        """The one reply of a query, then its finalisation (or the caller waits for its timeout)."""
        try:
            if ok:
                query.reply(query.key_expr, body)
            else:
                query.reply_err(body)
        finally:
            query.drop()

    def subscribe(self, key: str, handler: SampleHandler) -> zenoh.Subscriber[Any]:
        """`handler(key, payload)` runs on the event loop for every sample."""

        def on_sample(sample: zenoh.Sample) -> None:  # Zenoh thread
            self._call_soon(handler, str(sample.key_expr), sample.payload.to_bytes())

        subscriber = self.session.declare_subscriber(key, zenoh.handlers.Callback(on_sample, indirect=_INDIRECT))
        self._declared.append(subscriber)
        return subscriber

    def keep_latest(self, key: str) -> LatestSample:
        """The newest sample on `key`, kept on Zenoh's thread without waking the loop (see
        latest_sample): for a stream read now and then rather than followed."""
        latest = LatestSample()

        def on_sample(sample: zenoh.Sample) -> None:  # Zenoh thread
            latest.keep(sample.payload.to_bytes())

        subscriber = self.session.declare_subscriber(key, zenoh.handlers.Callback(on_sample, indirect=_INDIRECT))
        self._declared.append(subscriber)
        return latest

    def watch_alive(self, key_expr: str, handler: AliveHandler) -> zenoh.Subscriber[Any]:
        """`handler(key, alive)` on the event loop when a liveliness token comes or goes.

        history=True so a token declared before (or while) we subscribe is reported too."""

        def on_sample(sample: zenoh.Sample) -> None:  # Zenoh thread
            self._call_soon(handler, str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        subscriber = self.session.liveliness().declare_subscriber(
            key_expr, zenoh.handlers.Callback(on_sample, indirect=_INDIRECT), history=True
        )
        self._declared.append(subscriber)
        return subscriber

    def _call_soon(self, callback: Callable[..., Any], *args: Any) -> bool:
        if self._closed:
            return False
        try:
            self._loop.call_soon_threadsafe(callback, *args)
            return True
        except RuntimeError:  # the loop is closed: we are exiting
            return False

    # -- shutdown -----------------------------------------------------------------------

    async def drain(self, timeout: float = 1.0) -> None:
        """Cancel handlers still running; each still sends its one reply."""
        for task in list(self._in_flight):
            task.cancel()
        if self._in_flight:
            await asyncio.wait(list(self._in_flight), timeout=timeout)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for entity in reversed(self._declared):
            with contextlib.suppress(Exception):  # already gone with a broken session: nothing left to free
                entity.undeclare()
        self._declared.clear()
        self.session.close()


def _anonymous(_key: str) -> None:
    return None


def _identity_callers(key: str, identity_key: str) -> tuple[CallerOf, CallerOf]:
    """What the plain and the identity queryable make of the key a query arrived on."""
    if not identity_key.endswith("/*"):
        raise ValueError(f"identity key {identity_key!r} must end in '/*' (the identity chunk)")
    stem = identity_key[:-1]
    usage = f"send commands on {key} or {stem}<your identity>"

    def plain_caller(query_key: str) -> None:
        if query_key != key:
            raise Refused("forbidden", f"{query_key} is a wildcard, not a command key; {usage}")
        return None

    def as_caller(query_key: str) -> str:
        chunk = query_key[len(stem):] if query_key.startswith(stem) else ""
        try:
            return check_identity(chunk)
        except ValueError:
            raise Refused("forbidden", f"{query_key} does not name one identity; {usage}") from None

    return plain_caller, as_caller


def _with_ok(result: Any) -> Any:
    if result is None:
        return {"ok": True}
    if isinstance(result, dict) and "ok" not in result:
        return {"ok": True, **result}
    return result
