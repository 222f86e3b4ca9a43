"""`armhand hand ...`: one-shot hand commands (the toolbox's MOVEHAND and friends)."""

from __future__ import annotations

import argparse
import json

from armhand.client.cli.cli_support import fmt, print_matrix, run_with_cell
from armhand.client.cli.kin_command import load_matrix_argument

HELP = "one-shot hand commands (MOVEHAND, pulses, stop, limits, ...)"
DESCRIPTION = """One-shot commands to the hand server (`armhand serve hand`).

  armhand hand move 0 0 0 0 0  30 30 30 30 -20  40 40 40 40 20  30 30 30 30 20 --ms 800
  armhand hand move grasp.toml --clamp          (a file with q = [[...], ...], 4x5)
  armhand hand pulses 15=1500 14=1600 --ms 500   (raw pulses by channel, calibration work)
  armhand hand stop | wait-stop | get-state | limits

The joint matrix is 4x5: rows q1..q4, columns fingers 1..5 (index, middle, ring, little,
thumb), degrees, given row by row; `nan` leaves that joint where it is. Out-of-range joints
are refused (the message names finger, joint, angle and usable range) unless --clamp."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print the reply as JSON")
    sub = parser.add_subparsers(dest="op", required=True, metavar="OP")
    move = sub.add_parser("move", help="MOVEHAND: a 4x5 joint matrix (20 numbers or a JSON/TOML file)")
    move.add_argument("q", nargs="+", help="20 numbers row by row (nan = leave), or a file with q")
    move.add_argument("--ms", type=int, help="duration in ms (default: the server's, 1000)")
    move.add_argument(
        "--clamp", action="store_true", help="move out-of-range joints to their range end instead of refusing"
    )
    move.add_argument("--mode", choices=("now", "wait"), help="now: pre-empt a running move; wait: queue after it")
    pulses = sub.add_parser("pulses", help="raw pulse widths by channel: CH=US ...")
    pulses.add_argument("pw", nargs="+", metavar="CH=US")
    pulses.add_argument("--ms", type=int, default=1000)
    sub.add_parser("stop", help="stop every hand servo where it is")
    wait = sub.add_parser("wait-stop", help="wait until the hand has stopped")
    wait.add_argument("--timeout", type=float, default=60.0)
    sub.add_parser("get-state", help="connected, moving, joint angles and pulses")
    sub.add_parser("limits", help="usable range of every joint (mechanical ∩ controller ∩ servo)")


def _pulses(items: list[str]) -> dict[int, int]:
    out = {}
    for item in items:
        channel, _, pulse = item.partition("=")
        try:
            out[int(channel)] = int(pulse)
        except ValueError:
            raise SystemExit(f"{item!r}: expected CH=US, e.g. 15=1500") from None
    return out


def run(args: argparse.Namespace) -> int:
    q = load_matrix_argument(args.q, "q", (4, 5)) if args.op == "move" else None
    pw = _pulses(args.pw) if args.op == "pulses" else None

    async def action(cell) -> int:
        hand = cell.hand
        if args.op == "move":
            reply = await hand.move(q, ms=args.ms, clamp=args.clamp, mode=args.mode)
        elif args.op == "pulses":
            reply = await hand.move_pulses(pw, ms=args.ms)
        elif args.op == "stop":
            reply = await hand.stop()
        elif args.op == "wait-stop":
            reply = await hand.wait_stop(args.timeout)
        elif args.op == "get-state":
            reply = await hand.get_state()
        else:
            reply = await hand.limits()
        show(args.op, reply, args.json)
        return 0

    return run_with_cell(args, action, "hand")


def show(op: str, reply: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(reply))
        return
    if op in ("move", "pulses"):
        print(f"accepted: {reply.get('ms')} ms")
        for c in reply.get("clamped", []):
            print(f"  clamped finger {c['finger']} q{c['joint']}: {fmt(c['asked'], 2)} -> {fmt(c['used'], 2)} deg")
    elif op == "get-state":
        print(f"connected={reply['connected']} moving={reply['moving']}")
        print("q (rows q1..q4, columns fingers 1..5):")
        print_matrix(reply["q"], digits=2)
        print("pw: " + " ".join(f"{ch}={pw}" for ch, pw in sorted(reply["pw"].items(), key=lambda kv: int(kv[0]))))
    elif op == "limits":
        for name in ("lo", "hi"):
            print(f"{name} (rows q1..q4, columns fingers 1..5):")
            print_matrix(reply[name], digits=2)
    else:
        print("ok" + (f" {json.dumps({k: v for k, v in reply.items() if k != 'ok'})}" if len(reply) > 1 else ""))
