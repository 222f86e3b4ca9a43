"""`armhand hand ...`: one-shot hand commands (the toolbox's MOVEHAND and friends). The
subcommands come from the hand's command set (`armhand.schemas.hand.HAND`); this module says
how the replies that deserve more than `ok  field = value` are printed."""

from __future__ import annotations

from typing import Any

from armhand.client.cli.cli_support import fmt, print_matrix
from armhand.client.cli.device_commands import DeviceCli
from armhand.schemas.hand import HAND, HandLimitsReply, HandMoveReply, HandStateReply

HELP = "one-shot hand commands (MOVEHAND, pulses, stop, limits, ...)"
DESCRIPTION = """One-shot commands to the hand server (`armhand serve hand`): one subcommand per op
of the hand's contract (`armhand hand OP --help` explains one).

  armhand hand move 0 0 0 0 0  30 30 30 30 -20  40 40 40 40 20  30 30 30 30 20 --ms 800
  armhand hand move grasp.toml --clamp          (a file with q = [[...], ...], 4x5)
  armhand hand move - < grasp.toml              (the file on standard input)
  armhand hand pulses 15=1500 14=1600 --ms 500   (raw pulses by channel, calibration work;
                                                  the same as move-pulses)
  armhand hand stop | wait-stop | get-state | limits
  armhand hand state                             the latest published HandState

The joint matrix is 4x5: rows q1..q4, columns fingers 1..5 (index, middle, ring, little,
thumb), degrees, given row by row; `nan` leaves that joint where it is. Out-of-range joints
are refused (the message names finger, joint, angle and usable range) unless --clamp.
Options go before or after the op. Exit status: 0 done, 1 refused (the reason on stderr),
2 bad arguments, 3 no hand server reachable or not allowed (`forbidden`), 4 no reply in time."""

GRID = "(rows q1..q4, columns fingers 1..5)"


def _accepted(reply: HandMoveReply) -> None:
    print(f"accepted: {reply.ms} ms")
    for c in reply.clamped:
        print(f"  clamped finger {c.finger} q{c.joint}: {fmt(c.asked, 2)} -> {fmt(c.used, 2)} deg")


def _state(reply: HandStateReply) -> None:
    print(f"connected={reply.connected} moving={reply.moving}")
    _grid_and_pulses(reply.q, reply.pw)


def _limits(reply: HandLimitsReply) -> None:
    for name, grid in (("lo", reply.lo), ("hi", reply.hi)):
        print(f"{name} {GRID}:")
        print_matrix(grid, digits=2)


def print_state(state: dict[str, Any]) -> None:
    flags = " ".join(f for f in ("connected", "moving") if state.get(f)) or "-"
    print(f"[{flags}]" + (f"  fault: {state['fault']}" if state.get("fault") else ""))
    _grid_and_pulses(state.get("q") or [], state.get("pw") or {})


def _grid_and_pulses(q: list[list[float]], pw: dict[str, int]) -> None:
    print(f"q {GRID}:")
    print_matrix(q, digits=2)
    print("pw: " + " ".join(f"{ch}={us}" for ch, us in sorted(pw.items(), key=lambda kv: int(kv[0]))))


CLI = DeviceCli(
    HAND,
    formatters={HandMoveReply: _accepted, HandStateReply: _state, HandLimitsReply: _limits},
    print_state=print_state,
    aliases={"move_pulses": ("pulses",)},
)
add_arguments = CLI.add_arguments
run = CLI.run
