"""`armhand serve hand`: the hand device server (SSC-32 over serial) on Zenoh."""

from __future__ import annotations

import argparse
import asyncio
import sys

from armhand.hand.calibration import CalibrationError
from armhand.hand.calibration_file import load_calibration
from armhand.hand.server import DEFAULT_MS, HandServer
from armhand.runtime import Node, exit_codes, run_service
from armhand.runtime.zenoh_config import (
    add_require_identity_argument,
    device_port,
    require_identity_from_args,
    settings_from_args,
)

HELP = "hand device server (SSC-32 over serial)"
DESCRIPTION = """Serve the TALOS hand on Zenoh: HandState on P/hand/state, commands on P/hand/cmd and
P/hand/cmd/as/<identity> (the caller's authenticated identity), events on P/hand/event,
liveliness P/alive/hand.

The port is a serial device (/dev/ttyUSB0) or a simulator's pseudo-terminal
(`armhand sim ssc32 --link /tmp/ssc32`). Settings may also come from the [hand] table of
--config (keys: port, baud, calibration, state_hz, default_ms, require_identity); flags win."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", help="serial port or pty path, e.g. /dev/ttyUSB0 or /tmp/ssc32")
    parser.add_argument("--baud", type=int, help="baud rate, 8N1 (default 115200)")
    parser.add_argument(
        "--calibration", metavar="FILE", help="hand calibration TOML (default: the packaged TALOS file)"
    )
    parser.add_argument("--state-hz", type=float, help="maximum HandState rate (default 100)")
    parser.add_argument("--default-ms", type=int, help=f"move duration when a move gives none (default {DEFAULT_MS})")
    add_require_identity_argument(parser, "hand")


def run(args: argparse.Namespace) -> int:
    try:
        settings = settings_from_args(args, "hand")
        port = device_port(args, settings, "hand")
        calibration = load_calibration(args.calibration or settings.get("calibration"))
        require_identity = require_identity_from_args(args, settings)
    except (OSError, ValueError, CalibrationError) as error:
        print(f"armhand serve hand: {error}", file=sys.stderr)
        return exit_codes.USAGE

    async def main(node: Node, stop: asyncio.Event) -> None:
        server = HandServer(
            node, port, calibration,
            baud=args.baud or settings.get("baud", 115200),
            state_hz=args.state_hz or settings.get("state_hz", 100.0),
            default_ms=args.default_ms or settings.get("default_ms", DEFAULT_MS),
            require_identity=require_identity,
        )  # fmt: skip
        await server.run(stop)

    return run_service(args, "hand", main)
