"""`armhand hand calibrate`: calibrate the hand's servos from a terminal and write the result as
a calibration file (the layout of talos_hand.toml)."""

from __future__ import annotations

import argparse
import asyncio
import datetime
import sys
from importlib import resources

from armhand.hand.calibrate.calibration_writer import (
    Calibrated,
    CalibrationWriteError,
    calibrated_text,
)
from armhand.hand.calibrate.hand_link import HandLink, LeaseRefused
from armhand.hand.calibrate.session import STEPS_US, CalibrationSession
from armhand.hand.calibration import CalibrationError, HandCalibration, JointCalibration
from armhand.hand.calibration_file import DEFAULT_CALIBRATION_RESOURCE, load_calibration
from armhand.hand.joint_matrix import JointId
from armhand.runtime import Node, NoService, RequestTimeout, exit_codes, logs
from armhand.runtime.files import write_atomically
from armhand.runtime.terminal import Keyboard, NotATerminal, Screen
from armhand.runtime.zenoh_config import config_from_args, identity_from_args, keys_from_args

HELP = "calibrate the hand's servos interactively (jog, mark ends and zero) into a calibration file"
DESCRIPTION = """Calibrate the TALOS hand's servos from a terminal, one after another, and write a
calibration file in the layout of talos_hand.toml (serve it with
`armhand serve hand --calibration FILE`).

For each servo: the tool positions it (a move without a time: after power-up the SSC-32
does not know where a servo is, so it jumps there), then you jog its pulse from the
keyboard in small timed moves and mark where you see the joint at its mechanical ends (the
finger model's limits, e.g. -20 and 120 deg for a finger's q2), at zero (straight) and, if
zero is out of reach, at 90 deg: two marks at least. An end the servo cannot reach (it
stops short of the stop) is marked as such. The tool fits the lab's calibration line
(pulse at 0 deg and at 90 deg) through the marks. `?` lists the keys; space stops the hand.

It talks to the hand server (`armhand serve hand`) and moves nothing without holding the
hand's motion lease, which it takes at start and gives back at exit (if someone else holds
it, it says who and exits). --calibration is the file the server runs with: its wiring,
servos and limits are kept, and only the calibrated pulses change in the copy written to
--out (a [home] posture the new pulses put out of range is moved into range, and said so).

Exit status: 0 written (or nothing to write), 1 refused or not written, 2 bad arguments
or not a terminal, 3 no hand server reachable or its lease held by someone else, 4 no
answer in time."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, metavar="FILE",
                        help="calibration file to write (may be the --calibration file itself)")
    parser.add_argument("--calibration", metavar="FILE",
                        help="the calibration the hand server runs with: wiring, servos, limits and the pulses "
                             "to start from (default: the packaged TALOS file)")
    parser.add_argument("--channel", type=int, action="append", metavar="CH",
                        help="calibrate only this SSC-32 channel (repeatable; default: every hand servo)")
    parser.add_argument("--step", type=int, choices=STEPS_US, default=10, help="first jog step, us (default 10)")
    parser.add_argument("--jog-rate", type=float, default=1000.0, metavar="US_PER_S",
                        help="how fast a jog moves the pulse, us/s (default 1000, about 90 deg/s)")


def run(args: argparse.Namespace) -> int:
    # Log lines would land in the middle of the screen: only warnings and errors go out.
    logs.configure("error" if getattr(args, "log_level", None) == "error" else "warning")
    try:
        base = load_calibration(args.calibration)
        base_text = _base_text(args.calibration)
        joints = _chosen(base, args.channel)
    except (OSError, CalibrationError, ValueError) as error:
        print(f"armhand hand calibrate: {error}", file=sys.stderr)
        return exit_codes.USAGE
    if args.jog_rate <= 0:
        print("armhand hand calibrate: --jog-rate must be positive", file=sys.stderr)
        return exit_codes.USAGE
    if not sys.stdin.isatty():
        print("armhand hand calibrate is interactive: run it in a terminal", file=sys.stderr)
        return exit_codes.USAGE
    try:
        return asyncio.run(_main(args, base_text, joints))
    except KeyboardInterrupt:  # the lease was given back and the terminal restored on the way out
        print("\ninterrupted: nothing written", file=sys.stderr)
        return exit_codes.INTERRUPTED


def _base_text(path: str | None) -> str:
    if path is None:
        return resources.files("armhand.hand").joinpath(DEFAULT_CALIBRATION_RESOURCE).read_text(encoding="utf-8")
    with open(path, encoding="utf-8") as stream:
        return stream.read()


def _chosen(calibration: HandCalibration, channels: list[int] | None) -> list[JointCalibration]:
    if not channels:
        return list(calibration.joints)
    wired = {joint.channel: joint for joint in calibration.joints}
    unknown = [ch for ch in channels if ch not in wired]
    if unknown:
        raise ValueError(f"channel {', '.join(map(str, unknown))} drives no hand joint in this calibration; "
                         f"hand channels are {', '.join(map(str, sorted(wired)))}")
    return [wired[ch] for ch in dict.fromkeys(channels)]


async def _main(args: argparse.Namespace, base_text: str, joints: list[JointCalibration]) -> int:
    try:
        config = config_from_args(args)
        node = await Node.open(config, keys_from_args(args), "hand-calibrate",
                               identity=identity_from_args(args, config))
    except (OSError, ValueError) as error:  # OSError: e.g. --zenoh-config - with the terminal as stdin
        print(f"armhand hand calibrate: {error}", file=sys.stderr)
        return exit_codes.USAGE
    link = HandLink(node, f"calibrate-{node.run_id}")
    try:
        try:
            state = await link.find_server()
        except NoService:
            print(f"no hand server answers under prefix {args.prefix!r}; start it (`armhand serve hand --port ...`) "
                  "or point --connect at its machine", file=sys.stderr)
            return exit_codes.UNAVAILABLE
        except RequestTimeout as error:
            print(f"the hand server did not answer in time: {error}", file=sys.stderr)
            return exit_codes.TIMEOUT
        if not state.connected or state.fault:
            why = f"its line has a fault: {state.fault}" if state.fault else "it has no SSC-32 on its line"
            print(f"refused: the hand server cannot move the hand: {why}", file=sys.stderr)
            return exit_codes.REFUSED
        try:
            await link.acquire()
        except LeaseRefused as error:  # the lease is someone else's: not allowed now
            print(f"refused: {error}", file=sys.stderr)
            return exit_codes.UNAVAILABLE
        screen = Screen()
        session = CalibrationSession(link, joints, screen, step_us=args.step, jog_rate_us_per_s=args.jog_rate)
        try:
            with Keyboard(urgent={" ": session.stop_now}) as keyboard:
                outcome = await session.run(keyboard)
        except NotATerminal as error:
            print(f"armhand hand calibrate: {error}", file=sys.stderr)
            return exit_codes.USAGE
        except EOFError:
            screen.done()
            print("the terminal closed: nothing written", file=sys.stderr)
            return exit_codes.REFUSED
        finally:
            await link.release()
        screen.done()
    finally:
        node.close()
    if not outcome.write:
        print("quit: nothing written")
        return 0
    return _write(args, base_text, outcome.results)


def _write(args: argparse.Namespace, base_text: str, results: dict[JointId, Calibrated]) -> int:
    if not results:
        print("no servo calibrated: nothing written")
        return 0
    for joint, calibrated in sorted(results.items()):
        line = calibrated.line
        print(f"{joint}: pulse_at_0_us = {line.pulse_at_0_us:.0f}, pulse_at_90_us = {line.pulse_at_90_us:.0f}  "
              f"({calibrated.note})")
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    try:
        text, home_changes = calibrated_text(base_text, results, stamp=stamp,
                                             source=args.calibration or "talos_hand.toml")
        write_atomically(args.out, text)
    except (CalibrationWriteError, OSError) as error:
        print(f"not written: {error} (the values above are what the marks gave)", file=sys.stderr)
        return exit_codes.REFUSED
    for change in home_changes:
        print(change)
    print(f"wrote {args.out}: {len(results)} servo(s) calibrated; use it with "
          f"`armhand serve hand --calibration {args.out}`")
    return 0
