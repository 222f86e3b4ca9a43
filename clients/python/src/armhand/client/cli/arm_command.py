"""`armhand arm ...`: one-shot arm commands, named like the MATLAB toolbox's."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from armhand.client.cli.cli_support import fmt, print_matrix, run_with_cell
from armhand.schemas.arm import WAIT_MODE_LIMIT_S, WAIT_MODE_REPLY_MARGIN_S

HELP = "one-shot arm commands (MOV, MVS, SPD, GETPOSITION, ...)"
DESCRIPTION = """One-shot commands to the arm server (`armhand serve arm`), as the toolbox's.

  armhand arm cntl on                              CNTL: take the operation right
  armhand arm servo on
  armhand arm tool 0 0 120 0 0 0                   TOOL (zeros or P_NTOOL reset it); base likewise
  armhand arm set-position P0 --current            P0 = the current pose
  armhand arm set-position P1 300 0 400 180 0 180 --flag 7
  armhand arm set-joints J1 0 30 100 0 45 0
  armhand arm mvj 0 30 100 0 45 0                  joint move (or a J variable)
  armhand arm mov 300 0 400 180 0 180 --flag 7 --mode wait
  armhand arm mov P1                               (also P1*P3, 16 numbers for a 4x4)
  armhand arm mvs P1 --mode now
  armhand arm mvt 0 0 50 0 0 0 --straight          relative to the tool frame
  armhand arm mvc P1 P2 P3                         (also mvr, mvr2, mvr3; a pose in quotes:
                                                    "300 0 400 180 0 180", or commas)
  armhand arm spd 200 | ovrd 50 | jovrd 60 | accel 60 70
  armhand arm wait-stop | get-state | get-position | get-flag | get-joints | stop | reset
  armhand arm state                                the latest published ArmState

A move without --mode is refused (busy) while the arm moves; --mode now stops the running
move first, --mode wait queues after it. Exit status: 0 done, 1 refused (the reason on
stderr), 2 bad arguments, 3 no arm server reachable."""

FL1_NAMES = ("LBF", "LBN", "LAF", "LAN", "RBF", "RBN", "RAF", "RAN")
_MOVES_WITH_FLAG = ("mov", "mvs")
_ARCS = ("mvr", "mvr2", "mvr3", "mvc")


class BadArguments(ValueError):
    """A target or value the command line cannot express as a command."""


def _on_off(text: str) -> bool:
    words = {"on": True, "off": False, "1": True, "0": False, "true": True, "false": False}
    if text.lower() not in words:
        raise argparse.ArgumentTypeError(f"expected on or off, got {text!r}")
    return words[text.lower()]


def _add_mode(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--mode",
        choices=("now", "wait"),
        help="now: stop the running move first; wait: start once it has ended (default: busy if moving)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print the reply as JSON")
    parser.add_argument(
        "--timeout", type=float, help="seconds to wait for the reply (default 10; more for --mode wait)"
    )
    sub = parser.add_subparsers(dest="op", required=True, metavar="OP")
    for name, what in (("cntl", "operation right (CNTLON / CNTLOFF)"), ("servo", "servo power (SRVON / SRVOFF)")):
        p = sub.add_parser(name, help=what)
        p.add_argument("on", type=_on_off, metavar="on|off")
    sub.add_parser("stop", help="stop the running move")
    sub.add_parser("reset", help="reset the pending alarm (RSTALRM)")
    p = sub.add_parser("set-position", help="SETPOSITION: P<name> = a pose, or --current")
    p.add_argument("name")
    p.add_argument("target", nargs="*", help="6 numbers (x y z a b c) or 16 (a 4x4, row by row)")
    p.add_argument("--flag", type=int, choices=range(8), metavar="FL1", help="posture flag 0..7")
    p.add_argument("--current", action="store_true", help="the current pose (P<n> = P_CURR)")
    p = sub.add_parser("set-joints", help="SETJOINTSVAL: J<name> = 6 joint angles, or --current")
    p.add_argument("name")
    p.add_argument("q", nargs="*", help="6 joint angles in degrees")
    p.add_argument("--current", action="store_true", help="the current joints (J<n> = J_CURR)")
    for name in ("tool", "base"):
        p = sub.add_parser(
            name, help=f"{name.upper()} frame: a variable, 6 or 16 numbers; zeros or P_N{name.upper()} reset"
        )
        p.add_argument("target", nargs="+")
    for name, what in (("mov", "joint-interpolated move to a pose"), ("mvs", "straight-line move to a pose")):
        p = sub.add_parser(name, help=what)
        p.add_argument("target", nargs="+", help="a variable (P1, P1*P3, P_CURR), 6 numbers or 16 (4x4)")
        p.add_argument(
            "--flag", type=int, choices=range(8), metavar="FL1", help="posture flag 0..7 (vector/4x4 targets)"
        )
        _add_mode(p)
    p = sub.add_parser("mvj", help="joint move: 6 joint angles or a J variable")
    p.add_argument("target", nargs="+")
    _add_mode(p)
    p = sub.add_parser("mvt", help="move relative to the tool frame (P_CURR * target)")
    p.add_argument("target", nargs="+")
    p.add_argument("--straight", action="store_true", help="on a straight line (MVS) instead of MOV")
    _add_mode(p)
    for name in _ARCS:
        p = sub.add_parser(name, help=f"{name.upper()} through three poses (variables, or quoted vectors)")
        p.add_argument("targets", nargs=3, metavar="P")
        _add_mode(p)
    for name, kind, what in (("spd", float, "linear tool speed, mm/s"), ("ovrd", int, "override, %% (1..100)"),
                             ("jovrd", int, "joint override, %% (1..100)")):
        p = sub.add_parser(name, help=what)
        p.add_argument("value", type=kind)
    p = sub.add_parser("accel", help="acceleration and deceleration, %% (1..400)")
    p.add_argument("acc", type=int)
    p.add_argument("dec", type=int, nargs="?")
    p = sub.add_parser("wait-stop", help="wait until the running move has ended")
    p.add_argument("--timeout-s", type=float, default=60.0, help="give up after this many seconds (default 60)")
    for name, what in (("get-state", "servo, stopped, control"), ("get-position", "pose, 4x4 and FL1 (PPOSF)"),
                       ("get-flag", "FL1 of the current posture"), ("get-joints", "joint angles (JPOSF)"),
                       ("state", "the latest published ArmState")):
        sub.add_parser(name, help=what)
    for name in ("acquire", "release"):
        p = sub.add_parser(name, help="exclusive motion control (lease)")
        p.add_argument("client")
    for p in sub.choices.values():  # also after the op: `armhand arm get-state --json`
        p.add_argument("--json", action="store_true", default=argparse.SUPPRESS, help="print the reply as JSON")
        p.add_argument("--timeout", type=float, default=argparse.SUPPRESS, help="seconds to wait for the reply")


# -- targets from the command line ------------------------------------------------------------


def _numbers(tokens: list[str]) -> list[float]:
    try:
        return [float(t) for t in tokens]
    except ValueError:
        raise BadArguments(f"expected numbers, got {' '.join(tokens)!r}") from None


def _pose(values: list[float]) -> list[float] | list[list[float]]:
    if len(values) == 6:
        return values
    if len(values) == 16:
        return [values[i:i + 4] for i in range(0, 16, 4)]
    raise BadArguments(f"a pose is 6 numbers (x y z a b c) or 16 (a 4x4 row by row), got {len(values)}")


def parse_target(tokens: list[str], *, joints: bool = False) -> str | list:
    """A variable name, or 6 (or, for poses, 16) numbers given as separate words or one
    word separated by commas or spaces."""
    if len(tokens) == 1:
        words = tokens[0].replace(",", " ").split()
        if len(words) == 1:
            try:
                float(words[0])
            except ValueError:
                return words[0].upper()  # MELFA names are case-insensitive; the wire takes upper case
            raise BadArguments(f"one number is not a target: give 6 numbers or a variable name, got {tokens[0]!r}")
        tokens = words
    values = _numbers(tokens)
    if joints:
        if len(values) != 6:
            raise BadArguments(f"joint targets are 6 angles in degrees, got {len(values)}")
        return values
    return _pose(values)


def build_request(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """The op and fields of the command the arguments ask for."""
    op = args.op.replace("-", "_")
    if op in ("cntl", "servo"):
        return op, {"on": args.on}
    if op == "set_position":
        if args.current == bool(args.target):
            raise BadArguments("give a pose (6 or 16 numbers) or --current, not both or neither")
        target = None if args.current else _pose(_numbers(args.target))
        return op, {"name": args.name.upper(), "target": target, "flag": args.flag, "current": args.current or None}
    if op == "set_joints":
        if args.current == bool(args.q):
            raise BadArguments("give 6 joint angles or --current, not both or neither")
        q = None if args.current else parse_target(args.q, joints=True)
        return op, {"name": args.name.upper(), "q": q, "current": args.current or None}
    if op in ("tool", "base"):
        return op, {"target": parse_target(args.target)}
    if op in _MOVES_WITH_FLAG:
        return op, {"target": parse_target(args.target), "flag": args.flag, "mode": args.mode}
    if op == "mvj":
        return op, {"target": parse_target(args.target, joints=True), "mode": args.mode}
    if op == "mvt":
        return op, {"target": parse_target(args.target), "straight": args.straight or None, "mode": args.mode}
    if op in _ARCS:
        return op, {"targets": [parse_target([t]) for t in args.targets], "mode": args.mode}
    if op in ("spd", "ovrd", "jovrd"):
        return op, {"value": args.value}
    if op == "accel":
        return op, {"acc": args.acc, "dec": args.dec}
    if op == "wait_stop":
        return op, {"timeout_s": args.timeout_s}
    if op in ("acquire", "release"):
        return op, {"client": args.client}
    return op, {}


# -- printing ---------------------------------------------------------------------------------


def _posture(flag: Any) -> str:
    return f"{flag} ({FL1_NAMES[flag]})" if isinstance(flag, int) and 0 <= flag < 8 else str(flag)


def print_reply(op: str, reply: dict[str, Any]) -> None:
    body = {k: v for k, v in reply.items() if k != "ok"}
    if "predicted_s" in body:
        predicted = body["predicted_s"]
        print("accepted" + ("" if predicted is None else f": predicted {predicted:.2f} s"))
    elif op == "get_position":
        print(f"pose = {fmt(body['pose'])}  FL1 = {_posture(body.get('flag'))}")
        print("T =")
        print_matrix(body["T"])
    elif op == "get_flag":
        print(f"FL1 = {_posture(body['flag'])}")
    elif op == "get_joints":
        print(f"q = {fmt(body['q'])}")
    elif op == "get_state":
        print(f"servo {'on' if body['servo'] else 'off'}, {'stopped' if body['stopped'] else 'moving'}, "
              f"control {'on' if body['control'] else 'off'}")
    elif op == "wait_stop":
        took = body.get("duration_s")
        print(
            "stopped" + ("" if took is None else f" (the move took about {took:.2f} s)") + f"; q = {fmt(body.get('q'))}"
        )
    else:
        print("ok" + "".join(f"  {k} = {fmt(v)}" for k, v in body.items()))


def print_state(state: dict[str, Any]) -> None:
    flags = " ".join(f for f in ("connected", "control", "servo", "moving") if state.get(f)) or "-"
    print(f"[{flags}]")
    print(f"q    = {fmt(state.get('q'))}")
    print(f"pose = {fmt(state.get('pose'))}  FL1 = {_posture(state.get('flag'))}")
    print(f"ovrd = {state.get('ovrd')}  jovrd = {state.get('jovrd')}  spd = {fmt(state.get('spd'))}  "
          f"accel = {state.get('accel')}")
    print(f"tool = {fmt(state.get('tool'))}  base = {fmt(state.get('base'))}")
    alarm = state.get("alarm")
    if alarm:
        print(f"ALARM {alarm.get('no')}: {alarm.get('message')}")


def run(args: argparse.Namespace) -> int:
    try:
        op, fields = build_request(args)
    except BadArguments as error:
        print(f"armhand arm {args.op}: {error}", file=sys.stderr)
        return 2

    async def action(cell) -> int:
        arm = cell.arm
        if op == "state":
            try:
                reply = await arm.state(timeout=args.timeout or 3.0)
            except TimeoutError:
                print(f"no ArmState arrived within {args.timeout or 3.0:g} s; is `armhand serve arm` running "
                      "under this --prefix?", file=sys.stderr)
                return 3
        else:
            timeout = args.timeout
            if timeout is None and fields.get("mode") == "wait":
                timeout = WAIT_MODE_LIMIT_S + WAIT_MODE_REPLY_MARGIN_S  # answered once the running move has ended
            if timeout is None and op == "wait_stop":
                timeout = fields["timeout_s"] + 5.0
            reply = await arm.command(op, timeout=timeout, **fields)
        if args.json:
            print(json.dumps(reply, indent=2))
        elif op == "state":
            print_state(reply)
        else:
            print_reply(op, reply)
        return 0

    return run_with_cell(args, action, "arm")
