"""`armhand serve kin`: the stateless kinematics service."""

from __future__ import annotations

import argparse
import asyncio
import sys

from armhand.kinematics import RV2A, Talos, load_in_background, warmup
from armhand.kinematics.motion import timed_arm
from armhand.kinservice.service import KinematicsService
from armhand.runtime import Node, exit_codes, run_service
from armhand.runtime.zenoh_config import settings_from_args

HELP = "kinematics service (FK/IK queries)"
DESCRIPTION = """Answer the kinematics queries of the wire contract:
P/kin/arm/fk, P/kin/arm/ik, P/kin/arm/duration, P/kin/hand/fk, P/kin/hand/ik, P/kin/system/fk.

Robot descriptions default to the packaged rv2a.toml / talos.toml; pass --arm / --hand (or
arm / hand in the [kin] table of --config) to use another calibration or tool. Durations
(arm/duration) use the nominal motion timing unless --timing (or timing in [kin]) names the
timing overlay `armhand calibrate arm-timing` wrote for this arm."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--arm", metavar="FILE", help="arm description TOML (default: packaged rv2a.toml)")
    parser.add_argument("--hand", metavar="FILE", help="hand description TOML (default: packaged talos.toml)")
    parser.add_argument("--timing", metavar="FILE", help="the arm's motion timing overlay TOML (default: nominal)")


# Every kernel a query can reach, the parallel batch ones too.
KERNEL_PARTS = {"envelope": False, "batch": True}


def load_kernels() -> None:
    """The service's kernels, loaded now (what its background loading does)."""
    warmup(**KERNEL_PARTS)


def run(args: argparse.Namespace) -> int:
    try:
        settings = settings_from_args(args, "kin")
        arm_file = args.arm or settings.get("arm")
        hand_file = args.hand or settings.get("hand")
        timing_file = getattr(args, "timing", None) or settings.get("timing")
        arm = RV2A.from_file(arm_file) if arm_file else None
        arm = timed_arm(timing_file, arm) if timing_file else arm
        hand = Talos.from_file(hand_file) if hand_file else None
    except (OSError, ValueError) as error:
        print(f"armhand serve kin: {error}", file=sys.stderr)
        return exit_codes.USAGE
    service = KinematicsService(arm, hand)

    async def main(node: Node, stop: asyncio.Event) -> None:
        # Queries answered before the kernels are in get their plain copies (on Zenoh's threads
        # too: those must never wait for numba's import or compiler lock).
        load_in_background(**KERNEL_PARTS)
        service.declare(node)
        node.log.info("serving", keys=node.keys.kin("arm/fk").rsplit("/", 2)[0] + "/**")
        await stop.wait()

    return run_service(args, "kin", main)
