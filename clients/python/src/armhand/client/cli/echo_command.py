"""`armhand echo KEYEXPR`: the messages on a key expression, decoded through the schemas."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import sys
import time
from typing import Any

import zenoh

from armhand.client.cli import exit_codes
from armhand.client.cli.echo_format import NoField, hide_arrays, pick_field, pretty, truncate
from armhand.client.cli.key_watch import (
    KEYEXPR_HELP,
    Arrival,
    add_key_arguments,
    add_output_arguments,
    arrivals,
    positive_int,
    seconds,
    wants_json,
)
from armhand.client.cli.watch_session import open_watching, watch_target
from armhand.client.key_messages import Decoded, decode_payload, json_line
from armhand.runtime.get_replies import all_replies
from armhand.schemas import KeySpace

HELP = "print the messages on a key expression, decoded (JSON lines or a table)"
DESCRIPTION = f"""Print every message published on KEYEXPR, decoded through the schemas.

  armhand echo arm/state                  the arm's state, as it is published
  armhand echo hand/state --count 3 --json
  armhand echo '**' --no-arr              everything of the cell, arrays left out
  armhand echo coord/state --field step   one field of each message
  armhand echo --get '@/*/router'         one Zenoh get: what a router's admin space says

{KEYEXPR_HELP}

A key's message type comes from the key space (P/arm/state is an ArmState, P/<device>/event
an Event, P/vision/<camera>/objects VisionObjects, ...). A payload that is not that message,
or on a key with no schema, is shown as plain MessagePack, else JSON or UTF-8 text, else hex.

Output: on a terminal, a readable block per message (fields as `name: value`, matrices a
row a line), arrays, strings and bytes cut after --truncate-length items. Otherwise (a
pipe, a file) or with --json, one JSON object per line:
  {{"key": ..., "type": "HandState" | "msgpack" | "json" | "text" | "hex" | "empty",
   "received": UNIX time, "message": ...}}
with "kind": "delete" for a removed key and "schema_error" when the key's schema refused
the payload. NaN is written as null, bytes as base64. With --field the line is that
field's value alone. JSON output is never cut short unless --truncate-length is given.

Exit status: 0 when the messages asked for arrived; 4 when --timeout ran out first (nothing
arrived, or fewer than --count); 2 for a bad KEYEXPR or option; 3 when the Zenoh session
cannot open. --get: 0 when an answer came, 1 when every answer was an error, 3 when nothing
answers, 4 on Zenoh's query timeout."""

DEFAULT_TRUNCATE = 128


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_key_arguments(parser)
    add_output_arguments(parser)
    parser.add_argument("-n", "--count", type=positive_int, metavar="N", help="stop after N messages")
    parser.add_argument("--once", action="store_true", help="stop after the first message (--count 1)")
    parser.add_argument("--timeout", type=seconds, metavar="S",
                        help="give up after S seconds (exit 4 unless the messages asked for arrived)")
    parser.add_argument("--field", metavar="A.B",
                        help="print only this field (dotted path; array items by index, e.g. q.0); messages "
                             "without it are skipped, with a note on stderr")
    parser.add_argument("--no-arr", action="store_true", help="leave arrays out: show their length only")
    parser.add_argument("--truncate-length", type=positive_int, metavar="N",
                        help=f"cut arrays, strings and bytes after N items (text default {DEFAULT_TRUNCATE}; "
                             "JSON default: never)")
    parser.add_argument("--full-length", action="store_true", help="never cut arrays, strings or bytes short")
    parser.add_argument("--get", action="store_true",
                        help="do one Zenoh get on KEYEXPR (no payload) and print the answers, instead of subscribing")
    parser.set_defaults(json=False, text=False)


def run(args: argparse.Namespace) -> int:
    target = watch_target(args, "echo")
    if isinstance(target, int):
        return target
    keys, key_expr = target
    show = Shower(args, keys, json_output=wants_json(args, sys.stdout))
    return asyncio.run(_get(args, key_expr, show) if args.get else _subscribe(args, key_expr, show))


class Shower:
    """Turns one decoded sample into the lines to print (None: skip it)."""

    def __init__(self, args: argparse.Namespace, keys: KeySpace, *, json_output: bool) -> None:
        self.keys = keys
        self.field: str | None = args.field
        self.no_arr: bool = args.no_arr
        self.json = json_output
        default = None if json_output else DEFAULT_TRUNCATE
        self.truncate_length = None if args.full_length else (args.truncate_length or default)
        self._warned: set[str] = set()

    def show(self, arrival: Arrival, extra: dict[str, Any] | None = None) -> str | None:
        decoded = decode_payload(self.keys, arrival.key, arrival.payload)
        return self.lines(arrival.key, decoded, arrival.wall, delete=arrival.delete, extra=extra)

    def lines(self, key: str, decoded: Decoded, received: float, *, delete: bool = False,
              extra: dict[str, Any] | None = None) -> str | None:
        value = decoded.value
        if self.field:
            try:
                value = pick_field(value, self.field)
            except NoField as missing:
                if key not in self._warned:
                    self._warned.add(key)
                    print(f"armhand echo: {key} ({decoded.type}): {missing}; skipping its messages",
                          file=sys.stderr, flush=True)
                return None
        if self.no_arr:
            value = hide_arrays(value)
        if self.truncate_length is not None:
            value = truncate(value, self.truncate_length)
        if self.json:
            if self.field:
                return json_line(value)
            document: dict[str, Any] = {"key": key, "type": decoded.type, "received": received, **(extra or {})}
            if delete:
                document["kind"] = "delete"
            if decoded.schema_error:
                document["schema_error"] = decoded.schema_error
            document["message"] = value
            return json_line(document)
        head = f"{key}  [{decoded.type}]"
        if isinstance(decoded.value, dict) and "seq" in decoded.value:
            head += f"  seq {decoded.value['seq']}"
        if delete:
            head += "  (deleted)"
        if extra:
            head += "".join(f"  {name} {value}" for name, value in extra.items())
        notes = [f"# {decoded.schema_error}"] if decoded.schema_error else []
        return "\n".join([head, *notes, *pretty(value, "  "), "---"])


async def _subscribe(args: argparse.Namespace, key_expr: str, show: Shower) -> int:
    wanted = 1 if args.once else args.count
    node = await open_watching(args, show.keys, "echo")
    if isinstance(node, int):
        return node
    printed = 0
    finished = asyncio.Event()
    failure: list[BaseException] = []

    def on_arrival(arrival: Arrival) -> None:  # on the loop
        nonlocal printed
        if finished.is_set():
            return
        text = show.show(arrival)
        if text is None:
            return
        try:
            print(text, flush=True)
        except (BrokenPipeError, OSError) as error:  # the reader went away: stop, say it where it counts
            failure.append(error)
            finished.set()
            return
        printed += 1
        if wanted is not None and printed >= wanted:
            finished.set()

    try:
        with arrivals(node.session, key_expr, on_arrival), contextlib.suppress(TimeoutError):
            async with asyncio.timeout(args.timeout):
                await finished.wait()
    finally:
        node.close()
    if failure:
        raise failure[0]
    if printed == 0 or (wanted is not None and printed < wanted):
        got = "nothing arrived" if printed == 0 else f"only {printed} of {wanted} messages arrived"
        print(f"armhand echo: {got} on {key_expr} within {args.timeout:g} s", file=sys.stderr)
        return exit_codes.TIMEOUT
    return exit_codes.OK


async def _get(args: argparse.Namespace, key_expr: str, show: Shower) -> int:
    node = await open_watching(args, show.keys, "echo")
    if isinstance(node, int):
        return node
    loop = asyncio.get_running_loop()
    timeout = args.timeout or 10.0
    counts = {"ok": 0, "error": 0, "timeout": 0}
    try:
        replies = await all_replies(lambda handler: node.session.get(
            key_expr, handler, timeout=timeout, consolidation=zenoh.ConsolidationMode.NONE), timeout)
        for reply in replies:
            if not reply.ok and reply.payload == b"Timeout":
                counts["timeout"] += 1  # Zenoh's own: a queryable took the query but did not answer
                continue
            outcome = "ok" if reply.ok else "error"
            counts[outcome] += 1
            arrival = Arrival(reply.key or key_expr, reply.payload, False, loop.time(), time.time())
            text = show.show(arrival, {"reply": outcome})
            if text is not None:
                print(text, flush=True)
    finally:
        node.close()
    if counts["ok"]:
        return exit_codes.OK
    if counts["timeout"]:
        print(f"armhand echo: {key_expr}: no answer within {timeout:g} s", file=sys.stderr)
        return exit_codes.TIMEOUT
    if counts["error"]:
        return exit_codes.REFUSED
    print(f"armhand echo: nothing answers a get on {key_expr} (no queryable there; the admin space `@/...` "
          "answers only where it is enabled, e.g. on the lab router)", file=sys.stderr)
    return exit_codes.UNAVAILABLE
