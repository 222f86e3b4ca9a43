"""`armhand sim ssc32`: run the SSC-32 simulator on a pseudo-terminal until stopped.

The `armhand` entry point calls `add_arguments` on its sub-parser and then `run(args)`.
On startup one line goes to stdout, for scripts:

    ssc32 simulator on /dev/pts/5            (or: ... on /dev/pts/5 link /tmp/ssc32)

The fourth word is the pty path. SIGINT / SIGTERM stop it cleanly (exit 0).
`--log-level` (and the network flags, unused here) come from the entry point, which adds
them to every command; `run` falls back to "warning" when called without them.
"""

from __future__ import annotations

import argparse
import sys

from armhand.hand.calibration import CalibrationError
from armhand.hand.calibration_file import load_calibration
from armhand.hand.simulator import DEFAULT_VERSION, SSC32_BAUD_RATES, Ssc32Simulator
from armhand.runtime import exit_codes, logs
from armhand.runtime.simulator_process import FAULTS_HELP, run_simulator

__all__ = ["HELP", "add_arguments", "run"]

HELP = "simulate the hand's Lynxmotion SSC-32 servo controller on a pseudo-terminal"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--link", metavar="PATH",
                        help="also make a symlink PATH -> the pty (removed on exit), "
                             "e.g. /tmp/ssc32, to give the hand server a stable --port")
    parser.add_argument("--baud", type=int, default=115200, choices=SSC32_BAUD_RATES,
                        help="simulated baud rate, 8N1 (default: %(default)s, the board's jumpers "
                             "allow %(choices)s)")
    parser.add_argument("--calibration", metavar="FILE",
                        help="hand calibration TOML, for which servo (and so which own speed) "
                             "sits on each channel (default: the packaged TALOS file)")
    parser.add_argument("--initial-pulse", type=int, metavar="US",
                        help="start every hand channel at this known pulse instead of "
                             "'unknown' (where a servo's first move jumps)")
    parser.add_argument("--version-string", default=DEFAULT_VERSION, metavar="TEXT",
                        help="what VER answers (default: %(default)s)")
    parser.add_argument("--no-pace-input", action="store_true",
                        help="process received commands at once instead of at the baud rate "
                             "(replies stay paced); --log-level debug shows every line")
    parser.add_argument("--faults", action="store_true", help=FAULTS_HELP)


def run(args: argparse.Namespace) -> int:
    logs.configure(getattr(args, "log_level", None) or "warning")
    try:
        calibration = load_calibration(args.calibration)
    except (OSError, CalibrationError) as exc:
        print(f"armhand sim ssc32: {exc}", file=sys.stderr)
        return exit_codes.USAGE
    initial = None
    if args.initial_pulse is not None:
        initial = dict.fromkeys(calibration.channels, args.initial_pulse)
    simulator = Ssc32Simulator(baud=args.baud, link_path=args.link,
                               own_speed_us_per_s=calibration.own_speed_us_per_s(),
                               initial_pulses=initial, version=args.version_string,
                               pace_input=not args.no_pace_input)
    return run_simulator(simulator, "ssc32", fault_console=args.faults)

