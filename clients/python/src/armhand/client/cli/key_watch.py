"""What `armhand echo` and `armhand hz` share: the KEYEXPR argument and its prefix rule, and a
subscription that hands each sample to the event loop with the moment it arrived.

The arrival is stamped on Zenoh's receiving thread (not when the loop gets to it), so
rates and ages do not include the loop's own delays."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import re
import time
from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from armhand.schemas import KeySpace

KEYEXPR_HELP = """KEYEXPR is a Zenoh key expression (`*` one chunk, `**` any number of chunks).
It is taken below the cell's prefix: `arm/state` means `<prefix>/arm/state`, `**`
everything of the cell. A KEYEXPR that already starts with the prefix (`armhand/hand/*`),
one of Zenoh's admin space (`@/...`) and any KEYEXPR with --raw-key are taken as given."""


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not a count: give 1 or more")
    return value


def seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text} s: give a time above 0 seconds")
    return value


def add_key_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("keyexpr", metavar="KEYEXPR", help="key expression, below the prefix unless it starts with it")
    parser.add_argument("--raw-key", action="store_true",
                        help="take KEYEXPR as given: do not put the prefix in front of it")


def resolve_key_expr(keyexpr: str, prefix: str, *, raw: bool = False) -> str:
    """The key expression to subscribe to, canonical; ValueError saying what is wrong."""
    text = keyexpr.strip()
    if not raw and not text.startswith("@") and text != prefix and not text.startswith(prefix + "/"):
        text = f"{prefix}/{text.strip('/')}" if text.strip("/") else text
    try:
        return str(zenoh.KeyExpr.autocanonize(text))
    except zenoh.ZError as error:
        reason = re.sub(r" at /\S+$", "", str(error))  # zenoh appends its Rust source location
        raise ValueError(
            f"{keyexpr!r} is not a key expression ({reason}); give chunks separated by '/', "
            "with '*' for one chunk and '**' for any number, e.g. 'arm/state' or 'vision/*/objects'"
        ) from None


def watched_keys(args: argparse.Namespace) -> tuple[KeySpace, str]:
    """The key space of --prefix and the key expression of KEYEXPR (and --raw-key) a watch
    command reads; ValueError saying what is wrong (the caller's usage error)."""
    keys = KeySpace(args.prefix)
    return keys, resolve_key_expr(args.keyexpr, keys.prefix, raw=args.raw_key)


@dataclass(frozen=True, slots=True)
class Arrival:
    key: str
    payload: bytes
    delete: bool  # a DELETE sample (the key's value was removed), not a PUT
    monotonic: float  # when Zenoh's thread had it: for intervals
    wall: float  # the same moment in UNIX time: for ages against a message's `t`


@contextlib.contextmanager
def arrivals(session: zenoh.Session, key_expr: str, on_arrival: Callable[[Arrival], None]):
    """Subscribe to `key_expr`; `on_arrival` runs on the calling event loop for every sample."""
    loop = asyncio.get_running_loop()

    def on_sample(sample: zenoh.Sample) -> None:  # Zenoh thread: stamp, hand over, return
        arrival = Arrival(str(sample.key_expr), sample.payload.to_bytes(), sample.kind == zenoh.SampleKind.DELETE,
                          time.monotonic(), time.time())
        with contextlib.suppress(RuntimeError):  # the loop closed while a late sample came
            loop.call_soon_threadsafe(on_arrival, arrival)

    subscriber = session.declare_subscriber(key_expr, zenoh.handlers.Callback(on_sample, indirect=False))
    try:
        yield subscriber
    finally:
        with contextlib.suppress(zenoh.ZError):
            subscriber.undeclare()


def add_output_arguments(parser: argparse.ArgumentParser) -> None:
    output = parser.add_mutually_exclusive_group()
    output.add_argument("--json", action="store_true",
                        help="JSON lines, one object per line (the default when stdout is not a terminal)")
    output.add_argument("--text", action="store_true", help="readable text even when stdout is not a terminal")


def wants_json(args: argparse.Namespace, stream) -> bool:
    """--json, or stdout is not a terminal (a pipe, a file) and --text not given."""
    return bool(args.json) or (not args.text and not stream.isatty())
