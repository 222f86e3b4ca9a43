"""`armhand serve kin`: the stateless kinematics service."""

from __future__ import annotations

import argparse
import asyncio
import sys

from armhand.kinematics import RV2A, Talos, warmup
from armhand.kinematics.motion import timed_arm
from armhand.kinservice.service import KinematicsService
from armhand.runtime import Node, run_service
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


def load_kernels() -> None:
    """What the service loads before it serves: every kernel a query can reach, the parallel
    batch ones too. Queries are answered on Zenoh's threads, which must never wait for a
    kernel to load."""
    warmup(envelope=False, batch=True)


def run(args: argparse.Namespace) -> int:
    settings = settings_from_args(args, "kin")
    arm_file = args.arm or settings.get("arm")
    hand_file = args.hand or settings.get("hand")
    timing_file = getattr(args, "timing", None) or settings.get("timing")
    try:
        arm = RV2A.from_file(arm_file) if arm_file else None
        arm = timed_arm(timing_file, arm) if timing_file else arm
    except (OSError, ValueError) as error:
        print(f"armhand serve kin: {error}", file=sys.stderr)
        return 2
    service = KinematicsService(arm, Talos.from_file(hand_file) if hand_file else None)

    async def main(node: Node, stop: asyncio.Event) -> None:
        await asyncio.to_thread(load_kernels)
        service.declare(node)
        node.log.info("serving", keys=node.keys.kin("arm/fk").rsplit("/", 2)[0] + "/**")
        await stop.wait()

    return run_service(args, "kin", main)
