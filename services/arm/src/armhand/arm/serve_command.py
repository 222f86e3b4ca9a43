"""`armhand serve arm`: the arm device server (CR1-571 over RS-232) on Zenoh."""

from __future__ import annotations

import argparse
import asyncio
import sys

from armhand.arm.server import ArmServer
from armhand.arm.server.envelope_guard import use_envelope
from armhand.arm.server.line import DEFAULT_ANSWER_MARGIN_S, DEFAULT_MOVE_GAP_S
from armhand.kinematics.envelope import read_envelope
from armhand.kinematics.motion import timed_arm
from armhand.runtime import Node, exit_codes, run_service
from armhand.runtime.serial_link import LineFraming
from armhand.runtime.zenoh_config import (
    add_require_identity_argument,
    device_port,
    require_identity_from_args,
    settings_from_args,
)

HELP = "arm device server (CR1 over RS-232)"
DESCRIPTION = f"""Serve the RV-2A arm on Zenoh: ArmState on P/arm/state, commands on P/arm/cmd and
P/arm/cmd/as/<identity> (the caller's authenticated identity), events on P/arm/event,
liveliness P/alive/arm.

The port is a serial device (/dev/ttyUSB0) or a simulator's pseudo-terminal
(`armhand sim cr1 --link /tmp/cr1`). The controller must be in MODE AUTO (Ext.).
Settings may also come from the [arm] table of --config (keys: port, baud, framing,
state_hz, move_gap_ms, answer_margin_ms, envelope, timing, require_identity); flags win.

Every move's path is checked against the cell's safety envelope (keep-out volumes and a
workspace box, --envelope; default: the packaged envelope.toml with a table at z = 0 and a
camera stand) before any byte goes out, with the arm's links and the hand's palm and
fingers at the posture the hand server reports (P/hand/state) and the one a running hand
move goes to; when the hand's posture is not known, the open and the fully flexed hands
are checked too. A move that would enter a volume is refused out_of_range, naming the
volume, the body and where on the path.

The state is polled with DSTATE every cycle and JPOSF while the arm moves (once a second
when it stands still), as fast as the line allows: at 9600 8E2 the line carries about 30
such states/s idle and 4.5/s during a move (with the manual's {DEFAULT_MOVE_GAP_S * 1000:.0f} ms between messages);
`armhand bench arm` measures what the server reaches."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", help="serial port or pty path, e.g. /dev/ttyUSB0 or /tmp/cr1")
    parser.add_argument("--baud", type=int, help="baud rate (default 9600, the CR1's setting)")
    parser.add_argument("--framing", help="data bits, parity, stop bits (default 8E2)")
    parser.add_argument("--state-hz", type=float, help="cap on the ArmState rate (default: as fast as the line allows)")
    parser.add_argument("--move-gap-ms", type=float,
                        help=f"least time between two messages while the arm moves, start to start "
                             f"(default {DEFAULT_MOVE_GAP_S * 1000:.0f}, as the manual asks; 0 = none)")
    parser.add_argument("--answer-margin-ms", type=float,
                        help=f"time the controller may take beyond the wire time before an answer counts as "
                             f"missing (default {DEFAULT_ANSWER_MARGIN_S * 1000:.0f})")
    parser.add_argument("--envelope", metavar="FILE",
                        help="the cell's safety envelope, TOML (default: the packaged envelope.toml; copy it and "
                             "describe your cell)")
    parser.add_argument("--timing", metavar="FILE",
                        help="the arm's motion timing overlay from `armhand calibrate arm-timing` (default: nominal)")
    add_require_identity_argument(parser, "arm")


def _setting(args: argparse.Namespace, settings: dict, name: str, default):
    value = getattr(args, name)
    return value if value is not None else settings.get(name, default)


def run(args: argparse.Namespace) -> int:
    try:
        settings = settings_from_args(args, "arm")
        port = device_port(args, settings, "arm")
        baud = int(_setting(args, settings, "baud", 9600))
        framing = str(_setting(args, settings, "framing", "8E2"))
        LineFraming.parse(baud, framing)  # refuse a bad framing before opening anything
        state_hz = _setting(args, settings, "state_hz", None)
        move_gap_s = float(_setting(args, settings, "move_gap_ms", DEFAULT_MOVE_GAP_S * 1000)) / 1000
        margin_s = float(_setting(args, settings, "answer_margin_ms", DEFAULT_ANSWER_MARGIN_S * 1000)) / 1000
        require_identity = require_identity_from_args(args, settings)
        envelope = read_envelope(_setting(args, settings, "envelope", None))
        robot = timed_arm(_setting(args, settings, "timing", None))
    except (OSError, ValueError) as error:
        print(f"armhand serve arm: {error}", file=sys.stderr)
        return exit_codes.USAGE

    async def main(node: Node, stop: asyncio.Event) -> None:
        server = ArmServer(node, port, baud=baud, framing=framing, state_hz=state_hz,
                           move_gap_s=move_gap_s, answer_margin_s=margin_s, require_identity=require_identity,
                           robot=robot)
        use_envelope(server, envelope)
        await server.run(stop)

    return run_service(args, "arm", main)
