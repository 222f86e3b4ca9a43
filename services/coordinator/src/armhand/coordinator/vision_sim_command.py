"""`armhand sim vision`: a simulated camera publishing detections on P/vision/<camera>/objects."""

from __future__ import annotations

import argparse
import asyncio

from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.vision_sim import SimulatedCamera
from armhand.runtime import Node, run_service

HELP = "simulated camera publishing detected objects"
DESCRIPTION = """Publish what a camera PC would: VisionObjects on P/vision/<camera>/objects, one
object (--label) lying on the table at --at X Y Z YAW (world frame, mm/deg), optionally
moving on a circle (--moving MM). Poses go out in the camera frame, through the inverse of
the camera's extrinsics from the cell file (--cell, default: the packaged cell.toml).

The object behaves as in the world: it follows P/arm/state and P/hand/state, and once the
hand has closed around it (to a grasp shape of the cell file, with the shape's grasp point
within 5 mm of the object) it travels with the palm; when the hand
opens it drops onto the table below (its x, y and yaw kept, at its first height, flat).
--fixed leaves it lying where it is whatever the arm and hand do."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--camera", default="cam0", help="camera name (default %(default)s; must be in the cell file)")
    parser.add_argument("--label", default="cube", help="object label (default %(default)s)")
    parser.add_argument("--at", nargs=4, type=float, default=[350.0, 0.0, 30.0, 0.0], metavar=("X", "Y", "Z", "YAW"),
                        help="object pose in the world (default 350 0 30 0)")
    parser.add_argument(
        "--moving", type=float, default=0.0, metavar="MM", help="move the object on a circle of this radius"
    )
    parser.add_argument("--rate", type=float, default=10.0, help="detections per second (default %(default)s)")
    parser.add_argument("--cell", help="cell description TOML (default: packaged)")
    parser.add_argument("--fixed", action="store_true",
                        help="the object never moves with the hand (the arm and hand states are not followed)")


def run(args: argparse.Namespace) -> int:
    cell = load_cell_config(args.cell)

    async def main(node: Node, stop: asyncio.Event) -> None:
        camera = SimulatedCamera(node, cell, camera=args.camera, label=args.label, at=tuple(args.at),
                                 rate_hz=args.rate, moving_mm=args.moving, follow_hand=not args.fixed)
        await camera.run(stop)

    return run_service(args, f"vision-{args.camera}", main, serves=False)  # it only publishes
