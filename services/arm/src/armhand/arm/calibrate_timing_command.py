"""`armhand calibrate arm-timing`: fit the motion model's timing on the arm, write an overlay."""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
import time

from armhand.arm.timing_calibration.line import CalibrationLine, LineError, others_using
from armhand.arm.timing_calibration.plan import PlannedMove, build_plan
from armhand.arm.timing_calibration.report import summary, text_report
from armhand.arm.timing_calibration.runner import Calibrator, MoveRefused
from armhand.arm.timing_calibration.session import CalibrationResult, calibrate
from armhand.kinematics import RV2A
from armhand.kinematics.motion import MotionTiming, timed_arm, timing_of
from armhand.kinematics.motion.timing_fit import MoveRecord, predicted_running_s
from armhand.runtime import exit_codes
from armhand.runtime.serial_link import LineFraming, SerialClosed
from armhand.runtime.zenoh_config import device_port, settings_from_args

__all__ = ["DESCRIPTION", "HELP", "add_arguments", "run"]

HELP = "fit the arm's motion timing on the controller; write a timing overlay"
DESCRIPTION = """Fit the motion model's timing to this arm: each joint's top speed, the ramp
times at ACCEL 100 and the settling before DSTATE's RUN bit clears. The tool makes a small
set of moves from where the arm stands and comes back there: each joint swings by
--amplitude (away from its nearer limit) and back, the tool moves --line-mm along its own x
axis and back (MOV, then MVS), a few short settle swings, then fresh check moves. It
measures them from the controller's own state (JPOSF samples along each move, the DSTATE
RUN bit at its end), fits, and writes the overlay (--out) that `armhand serve arm
--timing`, `serve kin --timing` and `serve coord --timing` load. It prints the fitted values
against those in use before, and the prediction error on the check moves before and after.

It talks to the controller on the serial line itself, not through the arm server: the fit
needs the moment the controller evaluated each query and polls at moments it chooses,
which the server's published state does not carry. So the port must be free: stop the arm
server first (`systemctl stop armhand-serve@arm`, or Ctrl-C the `armhand serve arm`). The
tool refuses while another process has the port open; having the port alone is its lease.

It refuses to move unless the controller has the operation right (CNTL) and the servo on,
with no alarm and the arm at rest. Switch them on through the arm server before stopping
it (`armhand arm cntl on`, `armhand arm servo on`, under the motion lease when someone
holds one): the controller keeps them when the server goes. Choose a start pose with room
around it: every joint moves by up to --amplitude degrees. OVRD stays as set (the speeds
scale with it); at the end SPD, JOVRD and ACCEL are back at their power-up values, which is
what the arm server assumes when it connects. A refusal, an alarm or a move that does not end stops the arm where it
is. Without --yes it asks before moving (and refuses when there is no terminal to ask).
--dry-run prints the plan and moves nothing.

Exit status: 0 written (or, with --dry-run, planned), 1 refused (the reason on stderr), 2 bad
arguments."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", help="the CR1's serial port (or a simulator's pty); default: [arm] port of "
                                       "--config")
    parser.add_argument("--baud", type=int, help="baud rate (default 9600, the CR1's setting)")
    parser.add_argument("--framing", help="data bits, parity, stop bits (default 8E2)")
    parser.add_argument("--out", default="arm-timing.toml", help="overlay file to write (default: %(default)s)")
    parser.add_argument("--timing", metavar="FILE", help="the timing overlay in use now (default: the nominal timing)")
    parser.add_argument("--arm", metavar="FILE", help="arm description TOML (default: packaged rv2a.toml)")
    parser.add_argument("--amplitude", type=float, default=20.0, metavar="DEG",
                        help="how far each joint swings (default: %(default)s)")
    parser.add_argument("--line-mm", type=float, default=60.0, metavar="MM",
                        help="MOV and MVS length along the tool's x axis; 0 = none (default: %(default)s)")
    parser.add_argument("--cruise-s", type=float, default=1.0, metavar="S",
                        help="about how long each fit move cruises (default: %(default)s)")
    parser.add_argument("--settle-moves", type=int, default=8, metavar="N",
                        help="short swings that pin down the settling (default: %(default)s)")
    parser.add_argument("--no-check", action="store_true", help="skip the check moves (no before/after table)")
    parser.add_argument("--yes", action="store_true", help="move without asking")
    parser.add_argument("--dry-run", action="store_true", help="print the plan, move nothing")
    parser.add_argument("--json", action="store_true", help="print the result as JSON (progress goes to stderr)")


class Refusal(Exception):
    """Why the tool will not (or did not) go on; exit 1."""


def _check_arguments(args: argparse.Namespace) -> None:
    if not 0 < args.amplitude <= 90:
        raise ValueError(f"--amplitude must be in (0, 90] degrees, got {args.amplitude:g}")
    if not 0 <= args.line_mm <= 300:
        raise ValueError(f"--line-mm must be in [0, 300], got {args.line_mm:g}")
    if not 0.2 <= args.cruise_s <= 10:
        raise ValueError(f"--cruise-s must be in [0.2, 10] s, got {args.cruise_s:g}")
    if not 0 <= args.settle_moves <= 40:
        raise ValueError(f"--settle-moves must be in 0..40, got {args.settle_moves}")


def run(args: argparse.Namespace) -> int:
    try:
        _check_arguments(args)
        settings = settings_from_args(args, "arm")
        port = device_port(args, settings, "arm")
        framing = LineFraming.parse(int(args.baud or settings.get("baud", 9600)),
                                    str(args.framing or settings.get("framing", "8E2")))
        robot = timed_arm(args.timing, RV2A.from_file(args.arm) if args.arm else None)
    except (OSError, ValueError) as error:
        print(f"armhand calibrate arm-timing: {error}", file=sys.stderr)
        return exit_codes.USAGE
    try:
        return asyncio.run(_main(args, port, framing, robot))
    except Refusal as refusal:
        print(f"armhand calibrate arm-timing: {refusal}", file=sys.stderr)
        return exit_codes.REFUSED
    except KeyboardInterrupt:
        print("armhand calibrate arm-timing: interrupted; the arm was stopped", file=sys.stderr)
        return exit_codes.INTERRUPTED


def _progress(args: argparse.Namespace):
    stream = sys.stderr if args.json else sys.stdout
    return lambda text: print(text, file=stream, flush=True)


async def _main(args: argparse.Namespace, port: str, framing: LineFraming, robot: RV2A) -> int:
    users = others_using(port)
    if users:
        who = "; ".join(f"pid {pid}: {command or '?'}" for pid, command in users)
        raise Refusal(f"{port} is open in another process ({who}): stop the arm server (or whatever holds the "
                      "port) first; this tool needs the line alone")
    try:
        line = await CalibrationLine.open(port, framing)
    except (SerialClosed, OSError) as error:
        raise Refusal(f"cannot open {port}: {error}") from None
    say = _progress(args)
    calibrator = Calibrator(line, robot, say)
    try:
        return await _calibrate(args, port, calibrator, say)
    except (LineError, MoveRefused) as error:
        raise Refusal(f"{error}; the arm stands where it stopped, and SPD/JOVRD/ACCEL may not be at their "
                      "power-up values (the arm server assumes they are)") from None
    except asyncio.CancelledError:
        await calibrator.stop()
        raise
    finally:
        await line.close()


async def _calibrate(args: argparse.Namespace, port: str, calibrator: Calibrator, say) -> int:
    state, _ = await calibrator.state()
    q0, _, reported_ovrd = await calibrator.joints()
    ovrd = float(reported_ovrd) if reported_ovrd and 1 <= reported_ovrd <= 100 else 100.0
    start = timing_of(calibrator.robot)
    try:
        plan = build_plan(calibrator.robot, q0, start, ovrd=ovrd, amplitude_deg=args.amplitude,
                          line_mm=args.line_mm, cruise_s=args.cruise_s, settle_moves=args.settle_moves,
                          check=not args.no_check)
    except ValueError as error:
        raise Refusal(str(error)) from None
    if args.dry_run:
        print(_plan_text(plan, q0, start, calibrator.robot, ovrd))
        return 0
    _check_ready(state)
    _confirm(args, plan, q0, ovrd)
    say(f"calibrating on {port} from q = {', '.join(f'{v:.2f}' for v in q0)} at OVRD {ovrd:g}: {len(plan)} moves")
    result = await calibrate(calibrator, plan, start, q0, ovrd)
    _write(args.out, result, port)
    if args.json:
        print(json.dumps(_without_nan(summary(result, calibrator.robot, args.out))))
    else:
        print(text_report(result, calibrator.robot, args.out))
    return 0


def _without_nan(value):
    """JSON has no NaN: an unknown number is null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _without_nan(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_without_nan(v) for v in value]
    return value


def _check_ready(state) -> None:
    if state.error_no:
        raise Refusal(f"alarm {state.error_no} is pending: reset it (`armhand arm reset`) and find its cause first")
    missing = [name for name, ok in (("the operation right (CNTL)", state.operation_enabled),
                                     ("the servo", state.servo_on)) if not ok]
    if missing:
        raise Refusal(f"{' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} off: with the arm server "
                      "running, switch them on (`armhand arm cntl on`, `armhand arm servo on`), then stop the "
                      "server; this tool does not switch them itself")
    if state.moving:
        raise Refusal("the arm is moving: wait until it stands still")


def _confirm(args: argparse.Namespace, plan: list[PlannedMove], q0, ovrd: float) -> None:
    if args.yes:
        return
    if not sys.stdin.isatty():
        raise Refusal("this moves the arm: pass --yes (no terminal to ask); --dry-run shows the moves")
    print(_plan_text(plan, q0, None, None, ovrd))
    if input("move the arm? type yes: ").strip().lower() != "yes":
        raise Refusal("not confirmed; nothing moved")


def _plan_text(plan: list[PlannedMove], q0, timing: MotionTiming | None, robot: RV2A | None, ovrd: float) -> str:
    lines = [f"from q = {', '.join(f'{v:.2f}' for v in q0)} at OVRD {ovrd:g}:"]
    q_from = tuple(q0)
    for move in plan:
        p = move.params
        setting = f"SPD {p.spd:g}" if move.op == "mvs" else f"JOVRD {p.jovrd:g}"
        predicted = ""
        if timing is not None and move.op == "mvj" and move.joints is not None:
            record = MoveRecord(move.label, move.kind, p, q_from, move.joints, 0.0)
            predicted = f"  ~{predicted_running_s(record, timing, robot):.2f} s"
            q_from = move.joints
        lines.append(f"  {move.purpose:<6} {move.op.upper():<4} {move.label:<26} {setting}, ACCEL {p.acc:g},{p.dec:g}"
                     f"{predicted}")
    return "\n".join(lines)


def _write(path: str, result: CalibrationResult, port: str) -> None:
    fit = result.fit
    stamp = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    header = (f"Motion timing of the arm on {port}, fitted by `armhand calibrate arm-timing` on {stamp}.\n"
              "Load it with `armhand serve arm --timing FILE` (and serve kin, serve coord).")
    low, high = fit.settle_bounds
    record = {"fitted_at": stamp, "port": port, "moves": fit.moves, "samples": fit.samples, "rms": fit.rms,
              "before": result.start.source, "not_measured": list(fit.not_measured())}
    if math.isfinite(low):
        record["settle_bounds_s"] = [low, high]
    with open(path, "w", encoding="utf-8") as f:
        f.write(fit.timing.to_toml(header, record))
