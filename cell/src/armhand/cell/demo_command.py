"""`armhand demo`: the whole cell on simulators picks up the object the simulated camera sees
and puts it down elsewhere, live in Rerun (or into a recording), with progress and a summary."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import importlib.util
import os
import signal
import sys
import time
from pathlib import Path

from armhand.cell.supervisor import Supervisor, start_simulated_cell
from armhand.client.cell import Cell
from armhand.client.cli.progress import ProgressLine
from armhand.client.connection import open_node
from armhand.runtime import Refused, exit_codes

HELP = "the whole cell on simulators: a pick-and-place with a live view"
DESCRIPTION = """Run the whole cell on this machine with no hardware: the CR1 and SSC-32 simulators on
pseudo-terminals, the arm, hand, kinematics and coordinator services, a simulated camera
seeing a cube on the table, and a pick-and-place of that cube.

The cell is shown live in Rerun when a display exists (--spawn), and recorded to
armhand-demo.rrd otherwise (open it with `uv run rerun armhand-demo.rrd`). Ctrl-C stops
everything cleanly.

Exit status: 0 the object was placed, 1 the sequence failed or was refused (or the cell did
not start), 3 not allowed (`forbidden`), 130 interrupted."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    view = parser.add_mutually_exclusive_group()
    view.add_argument(
        "--spawn", action="store_true", default=None, help="open the Rerun viewer (default when a display exists)"
    )
    view.add_argument("--no-view", action="store_true", help="no viewer and no recording")
    parser.add_argument(
        "--save", type=Path, default=Path("armhand-demo.rrd"), help="recording file (default %(default)s)"
    )
    parser.add_argument("--label", default="cube", help="object to pick (default %(default)s)")


def _viewer_args(args: argparse.Namespace) -> list[str] | None:
    """The monitor command line for this run, or None when no view is wanted/available."""
    if args.no_view or importlib.util.find_spec("armhand.client.monitor.monitor_command") is None:
        return None
    spawn = (
        args.spawn if args.spawn is not None else bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    )
    return ["monitor", "--save", str(args.save), *(["--spawn"] if spawn else [])]


def run(args: argparse.Namespace) -> int:
    return asyncio.run(_demo(args))


async def _demo(args: argparse.Namespace) -> int:
    started = time.monotonic()
    supervisor = Supervisor(args.prefix, log_level="warning")
    task = asyncio.current_task()
    loop = asyncio.get_running_loop()
    for signum in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(signum, task.cancel)
    cell: Cell | None = None
    print("starting the cell on simulators (CR1 on a pty at 9600 8E2, SSC-32 on a pty at 115200) ...", flush=True)
    try:
        viewer = _viewer_args(args)
        # The monitor starts with the cell (its token comes after its subscriptions: waiting
        # for it means the first move is recorded too).
        await start_simulated_cell(supervisor, with_vision=True, also=[("monitor", viewer)] if viewer else ())
        print(f"  up in {time.monotonic() - started:.1f} s: arm, hand, kin, coord, camera"
              f"{', monitor' if viewer else ''}; router {supervisor.endpoint}")
        cell = Cell(await open_node(prefix=args.prefix, connect=[supervisor.endpoint], multicast_scouting=False,
                                    mode="client", name="demo"))
        await _wait_connected(cell)
        await cell.arm.cntl(True)
        await cell.arm.servo(True)
        print(f"picking the {args.label} the camera sees ...", flush=True)
        accepted = await cell.coord.run(name=f"pick:{args.label}")
        print(f"  {accepted['steps']} steps, about {accepted['predicted_s']:.1f} s predicted")
        bar = ProgressLine()
        final = await cell.coord.follow(accepted["sequence"], bar.update, timeout=300)
        bar.update(final)
        bar.finish()
        pose = (await cell.arm.get_position())["pose"]
        hand = await cell.hand.get_state()
        print(_summary(final, pose, hand, args, viewer, time.monotonic() - started))
        return exit_codes.OK if final["state"] == "done" else exit_codes.REFUSED
    except Refused as error:
        print(f"armhand demo: refused ({error.code}): {error.message}", file=sys.stderr)
        return exit_codes.for_refusal(error.code)
    except asyncio.CancelledError:
        print("\nstopping the cell ...", file=sys.stderr)
        if cell is not None:
            with contextlib.suppress(Exception):  # stopping anyway: the services are about to be ended
                await asyncio.wait_for(cell.coord.stop(), 3)
        return exit_codes.INTERRUPTED
    except RuntimeError as error:
        print(f"armhand demo: {error}", file=sys.stderr)
        return exit_codes.REFUSED
    finally:
        if cell is not None:
            cell.close()
        await supervisor.stop()


async def _wait_connected(cell: Cell, timeout: float = 30.0) -> None:
    """Until both device servers have their controllers on the line (tokens come first)."""
    async with asyncio.timeout(timeout):
        while not (
            (await cell.arm.state(timeout)).get("connected") and (await cell.hand.state(timeout)).get("connected")
        ):
            await asyncio.sleep(0.1)


def _summary(
    final: dict, pose: list[float], hand: dict, args: argparse.Namespace, viewer: list[str] | None, total_s: float
) -> str:
    lines = [
        f"sequence {final['sequence']!r}: {final['state']}, {final['steps']} steps in {final.get('elapsed_s', 0):.1f} s"
        # The devices' own predictions once they took each step (the plan's start figure
        # counts the untimed `home` as 0 s: only the hand knows how far its servos travel).
        + (f" ({final['predicted_s']:.1f} s predicted)" if final.get("predicted_s") else "")
        + (f" ({final['reason']})" if final.get("reason") else ""),
        *(f"check {check['name']!r}: {'ok' if check['ok'] else 'FAILED'}, {check['message']}"
          for check in final.get("checks") or []),
        "arm tool pose now: " + ", ".join(f"{v:.1f}" for v in pose),
        "hand: "
        + ("moving" if hand.get("moving") else "stopped")
        + (", connected" if hand.get("connected") else ", NOT connected"),
        f"total run time {total_s:.1f} s",
    ]
    if viewer:
        lines.append(f"recording: {args.save} (open it with: uv run rerun {args.save})")
    return "\n".join(lines)
