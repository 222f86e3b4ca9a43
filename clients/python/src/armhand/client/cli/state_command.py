"""`armhand state`: which services are alive, and the latest arm, hand and coordinator state."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import sys
from typing import Any

from armhand.client.cli import exit_codes
from armhand.client.cli.watch_session import open_watching
from armhand.client.key_messages import json_line
from armhand.runtime import logs
from armhand.runtime.zenoh_config import keys_from_args
from armhand.schemas import decode_plain

HELP = "print the cell's live state"
DESCRIPTION = """Print which services are alive and the latest state each device publishes.

Without --watch it prints one snapshot and exits (status 4 if a state did not arrive
within --timeout). With --watch it prints every state message as it arrives.

--json: the snapshot as one JSON object, {"alive": [services], "<device>": state or null};
with --watch, JSON lines: first {"alive": [...]}, then {"device", "key", "message"} per
state (NaN written as null)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--watch", action="store_true", help="keep printing states as they arrive")
    parser.add_argument(
        "--timeout", type=float, default=3.0, help="seconds to wait for each state (default %(default)s)"
    )
    parser.add_argument("--json", action="store_true", help="print JSON (with --watch: JSON lines)")
    parser.add_argument("devices", nargs="*", metavar="DEVICE", help="arm, hand and/or coord (default: all three)")


def run(args: argparse.Namespace) -> int:
    logs.configure(args.log_level)
    return asyncio.run(_run(args))


async def _run(args: argparse.Namespace) -> int:
    unknown = sorted(set(args.devices) - {"arm", "hand", "coord"})
    if unknown:
        print(f"armhand state: unknown device {', '.join(unknown)}; choose from arm, hand, coord", file=sys.stderr)
        return exit_codes.USAGE
    try:
        keys = keys_from_args(args)
    except ValueError as error:  # a prefix that is no key expression
        print(f"armhand state: {error}", file=sys.stderr)
        return exit_codes.USAGE
    node = await open_watching(args, keys, "state")
    if isinstance(node, int):
        return node
    wanted = args.devices or ["arm", "hand", "coord"]
    topics = {"arm": keys.arm_state, "hand": keys.hand_state, "coord": keys.coord_state}
    latest: dict[str, dict[str, Any]] = {}
    arrived = asyncio.Event()

    def on_state(key: str, payload: bytes) -> None:
        device = key.split("/")[-2]
        message = decode_plain(payload)
        if args.watch:
            shown = json_line({"device": device, "key": key, "message": message}) if args.json \
                else format_state(device, message)
            print(shown, flush=True)
        latest[device] = message
        if all(d in latest for d in wanted):
            arrived.set()

    try:
        for device in wanted:
            node.subscribe(topics[device], on_state)
        alive = await node.alive(keys.alive("*"))
        services = [k.rsplit("/", 1)[-1] for k in alive]
        if args.json and args.watch:
            print(json_line({"alive": services}), flush=True)
        elif not args.json:
            print("alive: " + (", ".join(services) or "nothing"), flush=True)
        if args.watch:
            await asyncio.Event().wait()
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(args.timeout):
                await arrived.wait()
        missing = [d for d in wanted if d not in latest]
        if args.json:
            print(json_line({"alive": services, **{d: latest.get(d) for d in wanted}}))
            for device in missing:
                print(f"armhand state: {device}: no state within {args.timeout} s", file=sys.stderr)
        else:
            for device in wanted:
                print(
                    format_state(device, latest[device])
                    if device in latest
                    else f"{device}: no state within {args.timeout} s"
                )
        return exit_codes.TIMEOUT if missing else exit_codes.OK
    finally:
        node.close()


def _num(values: Any, digits: int = 2) -> str:
    if values is None:
        return "-"
    if isinstance(values, list):
        return "[" + ", ".join(_num(v, digits) for v in values) + "]"
    if isinstance(values, float) and math.isnan(values):
        return "nan"
    return f"{values:.{digits}f}" if isinstance(values, float) else str(values)


def format_state(device: str, m: dict[str, Any]) -> str:
    head = f"{device} seq={m.get('seq')} run={m.get('run')}"
    if device == "arm":
        flags = " ".join(f for f in ("connected", "control", "servo", "moving") if m.get(f))
        alarm = m.get("alarm")
        return (
            f"{head} [{flags}]\n  q    = {_num(m.get('q'))}\n  pose = {_num(m.get('pose'))} FL1={m.get('flag')}\n"
            f"  ovrd={m.get('ovrd')} jovrd={m.get('jovrd')} spd={_num(m.get('spd'))} accel={m.get('accel')}"
            + (f"\n  ALARM {alarm.get('no')}: {alarm.get('message')}" if alarm else "")
        )
    if device == "hand":
        flags = " ".join(f for f in ("connected", "moving") if m.get(f))
        rows = "\n".join(f"  q{i + 1} = {_num(row, 1)}" for i, row in enumerate(m.get("q", [])))
        return f"{head} [{flags}]\n{rows}"
    return f"{head} {m.get('state')} {m.get('sequence') or ''} step {m.get('step')}/{m.get('steps')}" + (
        f" reason: {m['reason']}" if m.get("reason") else ""
    )


