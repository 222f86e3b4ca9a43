"""`armhand serve coord`: the coordinator."""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path

from armhand.coordinator.cell_config import CellConfigError, load_cell_config
from armhand.coordinator.service import Coordinator
from armhand.kinematics import warmup
from armhand.runtime import Node, run_service
from armhand.runtime.zenoh_config import identity_from_args, settings_from_args

HELP = "coordinator (synchronised arm+hand sequences)"
DESCRIPTION = """Run sequences of synchronised arm+hand steps: P/coord/cmd (run, stop, status),
progress on P/coord/state, events on P/coord/event. Named poses, hand shapes, grasp
offsets and camera extrinsics come from the cell file (--cell; default: the packaged
cell.toml). Stored sequences: `pick` / `pick:<label>` (pick-and-place of what vision sees)
and every .toml/.json in --sequences DIR (by file name).

The coordinator acts under its own identity: --identity, else the user name or certificate
CN of its Zenoh config; with one, its arm and hand commands go to P/<device>/cmd/as/<identity>
and its lease token is P/lease/<identity>/coordinator."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cell", help="cell description TOML (default: packaged cell.toml)")
    parser.add_argument("--sequences", type=Path, metavar="DIR", help="folder of stored sequences (.toml/.json)")


def run(args: argparse.Namespace) -> int:
    settings = settings_from_args(args, "coord")
    try:
        cell = load_cell_config(args.cell or settings.get("cell"))
        identity = identity_from_args(args)
    except (OSError, ValueError, CellConfigError) as error:
        print(f"armhand serve coord: {error}", file=sys.stderr)
        return 2
    sequences = args.sequences or (Path(settings["sequences"]) if "sequences" in settings else None)
    # Before the session (and so the liveliness token): the planner's first IK would
    # otherwise load the kinematics kernels (~0.6 s, more on a loaded machine) on the loop,
    # in the middle of judging how fresh a detection is; alive means ready to plan.
    warmup()

    async def main(node: Node, stop: asyncio.Event) -> None:
        node.log.info("identity", identity=identity)
        await Coordinator(node, cell, sequences, identity=identity).run(stop)

    return run_service(args, "coord", main)
