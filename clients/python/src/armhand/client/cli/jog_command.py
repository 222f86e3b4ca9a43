"""`armhand arm jog`: step the arm from the keyboard and teach named poses into the cell file."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import sys
from pathlib import Path

from armhand.client.cell import Cell
from armhand.client.cli import exit_codes
from armhand.client.cli.cli_support import run_with_cell
from armhand.client.cli.jog_session import JOINT_STEPS_DEG, SPEEDS, TOOL_STEPS_MM, JogSession, JogSettings
from armhand.client.lease import lease
from armhand.runtime import NoService, Refused, RequestTimeout
from armhand.runtime.terminal import Keyboard, NotATerminal, Screen
from armhand.runtime.zenoh_config import settings_from_args
from armhand.schemas.arm import StatusReply

HELP = "jog the arm from the keyboard (joints or tool frame) and teach named poses"
DESCRIPTION = """Jog the arm from a terminal: each key press steps one joint (MVJ) or one axis of the
tool frame (MVT on a line: X Y Z in mm, A B C in deg), by the chosen step, at the chosen
speed (OVRD, set at start and put back at exit). `p` saves the current pose under a name
into the cell file's [poses] (the coordinator's cell TOML: --cell, or `cell` in the [coord]
table of --config), as joints, keeping the rest of the file; the coordinator reads it at
its next start. `?` lists the keys; space stops the arm.

It moves nothing unless the arm has the operation right and servo power on (turn them on
with `armhand arm cntl on` and `armhand arm servo on`: the jog does not, so switching power
stays a deliberate act), and it holds the arm's motion lease for as long as it runs (its
liveliness token is the dead-man: if the jog dies, the server stops the arm). If someone
else holds the lease, it says who and exits. Every jog is checked by the arm server like
any move; a refusal is shown and nothing moves.

Exit status: 0 done, 1 refused, 2 bad arguments or not a terminal, 3 no arm server
reachable, or the motion lease is someone else's (not allowed), 4 no reply in time."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cell", type=Path, metavar="FILE",
                        help="the coordinator's cell TOML to save taught poses into (default: `cell` in the "
                             "[coord] table of --config; without either, poses cannot be saved)")
    parser.add_argument("--step", type=float, default=1.0, choices=JOINT_STEPS_DEG, metavar="DEG",
                        help=f"first joint / rotation step, deg (default 1; one of {_listed(JOINT_STEPS_DEG)})")
    parser.add_argument("--step-mm", type=float, default=1.0, choices=TOOL_STEPS_MM, metavar="MM",
                        help=f"first tool-frame step, mm (default 1; one of {_listed(TOOL_STEPS_MM)})")
    parser.add_argument("--speed", type=int, default=10, choices=SPEEDS, metavar="PCT",
                        help=f"OVRD while jogging, %% (default 10; one of {_listed(SPEEDS)})")


def _listed(values: tuple[float, ...]) -> str:
    return ", ".join(f"{value:g}" for value in values)


def run(args: argparse.Namespace) -> int:
    try:
        cell_file = args.cell or _cell_from_config(args)
    except (OSError, ValueError) as error:
        print(f"armhand arm jog: {error}", file=sys.stderr)
        return exit_codes.USAGE
    if cell_file is not None and not cell_file.is_file():
        print(f"armhand arm jog: no cell file {cell_file}", file=sys.stderr)
        return exit_codes.USAGE
    if not sys.stdin.isatty():
        print("armhand arm jog is interactive: run it in a terminal", file=sys.stderr)
        return exit_codes.USAGE
    # Log lines would land in the middle of the screen: only warnings and errors go out.
    args.log_level = "error" if getattr(args, "log_level", None) == "error" else "warning"
    try:
        return run_with_cell(args, lambda cell: _jog(args, cell, cell_file), "arm")
    except KeyboardInterrupt:  # the lease was given back and the terminal restored on the way out
        print("\ninterrupted", file=sys.stderr)
        return exit_codes.INTERRUPTED


def _cell_from_config(args: argparse.Namespace) -> Path | None:
    """`cell` of the [coord] table, as the coordinator reads it (relative to where it runs)."""
    value = settings_from_args(args, "coord").get("cell")
    return None if value is None else Path(str(value))


async def _jog(args: argparse.Namespace, cell: Cell, cell_file: Path | None) -> int:
    status = await _first_status(cell)
    missing = [how for how, on in (("the operation right: `armhand arm cntl on`", status.control),
                                   ("servo power: `armhand arm servo on`", status.servo)) if not on]
    if missing:
        print(f"refused: the jog moves nothing without the arm's operation right and servo power; turn on "
              f"{' and '.join(missing)}", file=sys.stderr)
        return exit_codes.REFUSED
    try:
        async with lease(cell, f"jog-{cell.node.run_id}", devices=("arm",)):
            await _session(args, cell, cell_file)
    except Refused as error:  # the lease: the session itself shows refusals and goes on
        print(f"refused ({error.code}): {error.message}. The jog moves the arm only while it holds the arm's "
              "motion lease: wait until that holder is done (a coordinator run ends, another tool exits), then "
              "run it again", file=sys.stderr)
        return exit_codes.for_refusal(error.code)
    except NotATerminal as error:
        print(f"armhand arm jog: {error}", file=sys.stderr)
        return exit_codes.USAGE
    return 0


async def _session(args: argparse.Namespace, cell: Cell, cell_file: Path | None) -> None:
    """The jog until `q` (or the terminal closes), then the speed the arm had before."""
    try:
        previous = (await cell.arm.state()).get("ovrd")
    except TimeoutError:
        previous = None
    screen = Screen()
    session = JogSession(cell, screen, JogSettings(args.step, args.step_mm, args.speed), cell_file)
    try:
        with Keyboard(urgent={" ": session.stop_now}) as keyboard:
            await session.run(keyboard)
    except EOFError:
        pass  # the terminal closed: nothing else to do
    finally:
        screen.done()
        if isinstance(previous, int) and previous != session.settings.speed:
            with contextlib.suppress(Refused, NoService, RequestTimeout):
                await cell.arm.ovrd(previous)
                print(f"speed (OVRD) back to {previous} %")


async def _first_status(cell: Cell) -> StatusReply:
    """The arm's status, waiting a little for a server that has just started (its liveliness
    token comes before its queryable answers)."""
    loop = asyncio.get_running_loop()
    give_up = loop.time() + 10.0
    while True:
        try:
            return await cell.arm.get_state()
        except (NoService, RequestTimeout):
            if loop.time() > give_up:
                raise
            await asyncio.sleep(0.2)
