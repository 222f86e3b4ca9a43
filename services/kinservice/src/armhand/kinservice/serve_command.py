"""`armhand serve kin`: the stateless kinematics service."""

from __future__ import annotations

import argparse
import asyncio

from armhand.kinematics import RV2A, Talos, warmup
from armhand.kinservice.service import KinematicsService
from armhand.runtime import Node, run_service
from armhand.runtime.zenoh_config import settings_from_args

HELP = "kinematics service (FK/IK queries)"
DESCRIPTION = """Answer the kinematics queries of the wire contract:
P/kin/arm/fk, P/kin/arm/ik, P/kin/arm/duration, P/kin/hand/fk, P/kin/hand/ik, P/kin/system/fk.

Robot descriptions default to the packaged rv2a.toml / talos.toml; pass --arm / --hand (or
arm / hand in the [kin] table of --config) to use another calibration or tool."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--arm", metavar="FILE", help="arm description TOML (default: packaged rv2a.toml)")
    parser.add_argument("--hand", metavar="FILE", help="hand description TOML (default: packaged talos.toml)")


def run(args: argparse.Namespace) -> int:
    settings = settings_from_args(args, "kin")
    arm_file = args.arm or settings.get("arm")
    hand_file = args.hand or settings.get("hand")
    service = KinematicsService(
        RV2A.from_file(arm_file) if arm_file else None, Talos.from_file(hand_file) if hand_file else None
    )
    warmup()  # compile or load the kernels before the first query, not during it

    async def main(node: Node, stop: asyncio.Event) -> None:
        service.declare(node)
        node.log.info("serving", keys=node.keys.kin("arm/fk").rsplit("/", 2)[0] + "/**")
        await stop.wait()

    return run_service(args, "kin", main)
