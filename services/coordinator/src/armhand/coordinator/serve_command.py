"""`armhand serve coord`: the coordinator."""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path

from armhand.coordinator.cell_config import CellConfigError, load_cell_config
from armhand.coordinator.service import Coordinator
from armhand.kinematics import load_in_background
from armhand.kinematics.envelope import read_envelope
from armhand.kinematics.motion import timed_arm
from armhand.runtime import Node, exit_codes, run_service
from armhand.runtime.zenoh_config import identity_from_args, settings_from_args

HELP = "coordinator (synchronised arm+hand sequences)"
DESCRIPTION = """Run sequences of synchronised arm+hand steps: P/coord/cmd (run, stop, status),
progress on P/coord/state, events on P/coord/event. Named poses, hand shapes, grasp
offsets and camera extrinsics come from the cell file (--cell; default: the packaged
cell.toml). Stored sequences: `pick` / `pick:<label>` (pick-and-place of what vision sees)
and every .toml/.json in --sequences DIR (by file name).

Before step 1 moves, every step's path is checked against the cell's safety envelope
(--envelope; default: the packaged envelope.toml; give the arm server the same file), with
the hand in its postures before and after the step; a step that would bring a body into a
keep-out volume or out of the workspace refuses the whole sequence, naming the step.
Settings may also come from the [coord] table of --config (keys: cell, sequences, envelope, timing).

The coordinator acts under its own identity: --identity, else the user name or certificate
CN of its Zenoh config; with one, its arm and hand commands go to P/<device>/cmd/as/<identity>
and its lease token is P/lease/<identity>/coordinator."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cell", help="cell description TOML (default: packaged cell.toml)")
    parser.add_argument("--sequences", type=Path, metavar="DIR", help="folder of stored sequences (.toml/.json)")
    parser.add_argument("--envelope", metavar="FILE",
                        help="the cell's safety envelope, TOML (default: the packaged envelope.toml)")
    parser.add_argument("--timing", metavar="FILE",
                        help="the arm's motion timing overlay from `armhand calibrate arm-timing` (default: nominal)")


def run(args: argparse.Namespace) -> int:
    settings = settings_from_args(args, "coord")
    try:
        cell = load_cell_config(args.cell or settings.get("cell"))
        identity = identity_from_args(args)
        envelope = read_envelope(args.envelope or settings.get("envelope"))
        robot = timed_arm(args.timing or settings.get("timing"))
    except (OSError, ValueError, CellConfigError) as error:
        print(f"armhand serve coord: {error}", file=sys.stderr)
        return exit_codes.USAGE
    sequences = args.sequences or (Path(settings["sequences"]) if "sequences" in settings else None)

    async def main(node: Node, stop: asyncio.Event) -> None:
        node.log.info("identity", identity=identity)
        # The planner's IK, motion model and envelope check load in the background while the
        # coordinator already answers (status, stop): nothing it does before a run needs them,
        # and a run that comes while they load waits for them (Coordinator._start) rather
        # than planning with their plain copies (the stored pick took ~1 s that way, and its
        # synchronised starts came too late). Alive ~0.4 CPU s sooner; a fresh cache
        # compiles meanwhile, while the arm server, which a run needs too, compiles before
        # it is alive.
        load_in_background(batch=False)
        await Coordinator(node, cell, sequences, identity=identity, envelope=envelope, robot=robot).run(stop)

    return run_service(args, "coord", main)
