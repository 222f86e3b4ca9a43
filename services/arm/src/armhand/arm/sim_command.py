"""`armhand sim cr1`: run the CR1-571 simulator on a pseudo-terminal until stopped.

The `armhand` entry point calls `add_arguments` on its sub-parser (and adds --config,
--log-level and the Zenoh flags itself), then `run(args)`. On startup one line goes to
stdout, for scripts:

    cr1 simulator on /dev/pts/4            (or: ... on /dev/pts/4 link /tmp/cr1)

The fourth word is the pty path. SIGINT / SIGTERM stop it cleanly (exit 0).
"""

from __future__ import annotations

import argparse
import sys

from armhand.arm.simulator.controller import INITIAL_Q
from armhand.arm.simulator.cr1_simulator import CR1_FRAMING, CR1Simulator
from armhand.kinematics.motion import timed_arm
from armhand.runtime import exit_codes, logs
from armhand.runtime.simulator_process import FAULTS_HELP, run_simulator

__all__ = ["DESCRIPTION", "HELP", "add_arguments", "run"]

HELP = "simulate the arm's CR1-571 controller (MELFA R-protocol) on a pseudo-terminal"
DESCRIPTION = (
    HELP + ".\n\n"
    "Prints 'cr1 simulator on <pty>' once ready; point `armhand serve arm --port` at that path\n"
    "(or at --link). Moves run in real time from the kinematics' motion model; answers leave\n"
    "at the configured baud rate and framing (9600 8E2: 800 characters/s), like the real line.\n"
    "Starts with CNTL off, servo off, q = 0,0,90,0,0,0, SPD 3500, OVRD 100, JOVRD 100,\n"
    "ACCEL 100,100, TOOL and BASE from the arm description.\n\n"
    "--timing FILE gives the simulated arm a timing of its own (a timing overlay: joint top\n"
    "speeds, ramp times at ACCEL 100, settling; see `armhand calibrate arm-timing`), so a\n"
    "calibration can be tried against values it is not told. Default: the nominal timing."
)


def _joints(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 6 comma-separated numbers, got {text!r}") from None
    if len(values) != 6:
        raise argparse.ArgumentTypeError(f"expected 6 joint angles, got {len(values)}")
    return values


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--link", metavar="PATH",
                        help="also make a symlink PATH -> the pty (removed on exit), e.g. /tmp/cr1, "
                             "to give the arm server a stable --port")
    parser.add_argument("--baud", type=int, default=9600,
                        help="simulated baud rate (default: %(default)s, the CR1's setting)")
    parser.add_argument("--framing", default=CR1_FRAMING,
                        help="data bits, parity, stop bits (default: %(default)s = 12 bits a character)")
    parser.add_argument("--initial-joints", type=_joints, default=INITIAL_Q, metavar="Q1,...,Q6",
                        help="joint angles at start, degrees (default: 0,0,90,0,0,0)")
    parser.add_argument("--speed-factor", type=_positive, default=1.0, metavar="X",
                        help="run the simulated clock X times faster than real time (moves only; "
                             "the line keeps its baud rate). Default 1: real time")
    parser.add_argument("--timing", metavar="FILE",
                        help="the simulated arm's own motion timing, a timing overlay TOML (default: nominal)")
    parser.add_argument("--faults", action="store_true", help=FAULTS_HELP)


def run(args: argparse.Namespace) -> int:
    logs.configure(getattr(args, "log_level", "info"))
    try:
        robot = timed_arm(args.timing) if getattr(args, "timing", None) else None
        simulator = CR1Simulator(baud=args.baud, framing=args.framing, link_path=args.link,
                                 speed_factor=args.speed_factor, initial_q=args.initial_joints, robot=robot)
    except (OSError, ValueError) as exc:
        print(f"armhand sim cr1: {exc}", file=sys.stderr)
        return exit_codes.USAGE
    return run_simulator(simulator, "cr1", fault_console=args.faults)

