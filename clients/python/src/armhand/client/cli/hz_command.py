"""`armhand hz KEYEXPR`: the rate, intervals, gaps and age of the messages on a key expression."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import sys
import time

from armhand.client.cli import exit_codes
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
from armhand.client.key_messages import json_line
from armhand.client.key_rates import Rates, report_line
from armhand.schemas import KeySpace

HELP = "rate, gaps and age of the messages on a key expression"
DESCRIPTION = f"""Measure what arrives on KEYEXPR, per key, and print it every --every seconds.

  armhand hz hand/state
  armhand hz '**' --duration 5 --json

{KEYEXPR_HELP}

Per key, over the last --window messages (as `ros2 topic hz`): the average rate, the
least, largest and standard deviation of the interval between arrivals; over the whole
run: gaps (where a publisher's `seq` jumped), messages missing in them, messages out of
order, publisher restarts (a new `run`), and the age (arrival minus the message's stamp
`t`; between machines it includes their clock offset). A key whose messages carry no
`seq` shows no gaps.

Output: one line per key and report on a terminal; otherwise (or with --json) one JSON
object per key and report: {{"key", "messages", "rate_hz", "min_s", "max_s", "std_dev_s",
"window", "gaps", "missing", "out_of_order", "restarts", "age_s", "age_max_s",
"elapsed_s", "final"}} (null where nothing is known yet). A last report (final: true)
comes when --count or --duration ends the run.

Exit status: 0 when messages arrived (--count of them, if given); 4 when --duration ran
out first; 2 for a bad KEYEXPR or option; 3 when the Zenoh session cannot open."""

DEFAULT_WINDOW = 10_000  # as ros2 topic hz


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_key_arguments(parser)
    add_output_arguments(parser)
    parser.add_argument("-w", "--window", type=positive_int, default=DEFAULT_WINDOW, metavar="N",
                        help="messages per key the interval figures cover (default %(default)s)")
    parser.add_argument("--every", type=seconds, default=1.0, metavar="S",
                        help="seconds between reports (default %(default)s)")
    parser.add_argument("-n", "--count", type=positive_int, metavar="N", help="stop after N messages (all keys)")
    parser.add_argument("--duration", type=seconds, metavar="S", help="stop after S seconds")
    parser.set_defaults(json=False, text=False)


def run(args: argparse.Namespace) -> int:
    target = watch_target(args, "hz")
    if isinstance(target, int):
        return target
    keys, key_expr = target
    return asyncio.run(_run(args, keys, key_expr, wants_json(args, sys.stdout)))


async def _run(args: argparse.Namespace, keys: KeySpace, key_expr: str, json_output: bool) -> int:
    node = await open_watching(args, keys, "hz")
    if isinstance(node, int):
        return node
    rates = Rates(args.window)
    counted = asyncio.Event()
    started = time.monotonic()

    def on_arrival(arrival: Arrival) -> None:  # on the loop
        if counted.is_set():
            return  # past --count: the final report covers exactly N messages
        rates.add(arrival.key, arrival.monotonic, arrival.wall, arrival.payload)
        if args.count is not None and rates.messages >= args.count:
            counted.set()

    def show(final: bool) -> None:
        elapsed = time.monotonic() - started
        for report in rates.reports():
            if json_output:
                print(json_line({**report, "elapsed_s": elapsed, "final": final}), flush=True)
            else:
                print(report_line(report), flush=True)
        if not json_output and not final and len(rates.keys) > 1:
            print(flush=True)  # a blank line between reports of several keys

    try:
        with arrivals(node.session, key_expr, on_arrival), contextlib.suppress(TimeoutError):
            async with asyncio.timeout(args.duration):
                while not counted.is_set():
                    with contextlib.suppress(TimeoutError):
                        async with asyncio.timeout(args.every):
                            await counted.wait()
                    if not counted.is_set():
                        show(final=False)
    finally:
        node.close()
    show(final=True)
    if rates.messages == 0 or (args.count is not None and rates.messages < args.count):
        got = "nothing arrived" if rates.messages == 0 else f"only {rates.messages} of {args.count} messages arrived"
        print(f"armhand hz: {got} on {key_expr} within {args.duration:g} s", file=sys.stderr)
        return exit_codes.TIMEOUT
    return exit_codes.OK
