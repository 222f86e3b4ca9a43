"""`armhand kin ...`: the toolbox's fkinRV2A / ikinRV2A / fkinTALOS / ikinTALOS from the shell,
answered by the kinematics service (or computed here with --local)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from armhand.client.cli import exit_codes
from armhand.client.cli.cli_support import fmt, numbers, print_matrix, run_with_cell
from armhand.runtime.file_arguments import is_stdin, load_document, name_of

HELP = "kinematics from the command line (fk, ik, duration, hand-fk, hand-ik)"
DESCRIPTION = """Kinematics queries, as the MATLAB toolbox's fkinRV2A / ikinRV2A / fkinTALOS / ikinTALOS.

  armhand kin fk 0 30 100 0 45 0 [--tool 0 0 120 0 0 0]     tool pose (4x4, MELFA vector, FL1)
  armhand kin ik 300 0 400 180 0 180                        8x6 joint solutions by FL1
  armhand kin duration mov --from 0 30 100 0 45 0 --to 300 0 400 180 0 180 --jovrd 50
  armhand kin hand-fk FILE|20 numbers                        fingertips (five 4x4) and 5x5 gen coords
  armhand kin hand-ik FILE                                   (below, above) joint matrices

Joint matrices are 4x5 (rows q1..q4, columns fingers 1..5): 20 numbers row by row, or a
JSON/TOML file holding {"q": [[...], ...]} (or "gen"/"T" for hand-ik); - reads the file
from standard input (`armhand kin hand-fk - < grasp.toml`). Angles in degrees, lengths in mm.
By default the kinematics service answers (`armhand serve kin`); --local computes on this
machine (needs armhand-kinematics installed). Options may come before or after the query."""

FL1_NAMES = ("LBF", "LBN", "LAF", "LAN", "RBF", "RBN", "RAF", "RAN")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--local", action="store_true", help="compute here instead of asking the kinematics service")
    parser.add_argument("--json", action="store_true", help="print the reply as JSON")
    sub = parser.add_subparsers(dest="query", required=True, metavar="QUERY")
    fk = sub.add_parser("fk", help="arm forward kinematics: 6 joint angles -> tool pose")
    fk.add_argument("q", nargs=6, type=numbers, metavar="Q", help="joint angles J1..J6, deg")
    ik = sub.add_parser("ik", help="arm inverse kinematics: MELFA vector -> 8 postures")
    ik.add_argument("target", nargs=6, type=numbers, metavar="X_Y_Z_A_B_C", help="the tool pose, mm and deg")
    for p in (fk, ik):
        p.add_argument("--tool", nargs=6, type=numbers, metavar="V", help="TOOL as a MELFA vector")
        p.add_argument("--base", nargs=6, type=numbers, metavar="V", help="BASE as a MELFA vector")
    duration = sub.add_parser("duration", help="predicted duration of a mov/mvs")
    duration.add_argument("op", choices=("mov", "mvs"))
    duration.add_argument("--from", dest="from_q", nargs=6, type=numbers, required=True, metavar="Q")
    duration.add_argument("--to", dest="target", nargs=6, type=numbers, required=True, metavar="V")
    for name in ("spd", "ovrd", "jovrd", "acc", "dec"):
        duration.add_argument(f"--{name}", type=float)
    hand_fk = sub.add_parser("hand-fk", help="hand forward kinematics: 4x5 joints -> fingertips")
    hand_fk.add_argument("q", nargs="+", help="20 numbers (row by row) or a JSON/TOML file (- for standard input)")
    hand_ik = sub.add_parser("hand-ik", help="hand inverse kinematics: fingertips -> (below, above)")
    hand_ik.add_argument("file", help='JSON/TOML file with "T" (five 4x4) or "gen" (5x5); - for standard input')


class Unusable(ValueError):
    """The query's words or file cannot be used: a usage error, nothing is sent."""


def load_matrix_argument(values: list[str], key: str, shape: tuple[int, ...]) -> Any:
    """20 numbers, or a JSON/TOML file (`-`: standard input) holding `key`."""
    if len(values) == 1 and (is_stdin(values[0]) or Path(values[0]).exists()):
        document = _load_document(values[0])
        if key not in document:
            raise Unusable(f"{name_of(values[0])}: no {key!r} in the file")
        return document[key]
    try:
        flat = [float(v) for v in values]
    except ValueError as error:
        raise Unusable(f"expected {int(np.prod(shape))} numbers or a file: {error}") from None
    if len(flat) != int(np.prod(shape)):
        layout = "x".join(map(str, shape))
        raise Unusable(f"expected {int(np.prod(shape))} numbers (a {layout} matrix, row by row), got {len(flat)}")
    return np.array(flat).reshape(shape).tolist()


def _load_document(path: str) -> dict:
    try:
        document = load_document(path)
    except (OSError, ValueError) as error:
        raise Unusable(str(error)) from None
    if not isinstance(document, dict):
        raise Unusable(f"{name_of(path)}: expected a table (TOML) or an object (JSON)")
    return document


def _request(args: argparse.Namespace) -> tuple[str, dict]:
    if args.query == "fk":
        return "arm_fk", {"q": args.q, "tool": args.tool, "base": args.base}
    if args.query == "ik":
        return "arm_ik", {"target": args.target, "tool": args.tool, "base": args.base}
    if args.query == "duration":
        speeds = {k: getattr(args, k) for k in ("spd", "ovrd", "jovrd", "acc", "dec") if getattr(args, k) is not None}
        speeds = {k: (int(v) if k != "spd" else v) for k, v in speeds.items()}
        return "arm_duration", {"from_q": args.from_q, "op": args.op, "target": args.target, **speeds}
    if args.query == "hand-fk":
        return "hand_fk", {"q": load_matrix_argument(args.q, "q", (4, 5))}
    document = _load_document(args.file)
    if "T" not in document and "gen" not in document:
        raise Unusable(f'{name_of(args.file)}: needs "T" (five 4x4) or "gen" (5x5)')
    return "hand_ik", {"T": document.get("T"), "gen": document.get("gen")}


def show(query: str, reply: dict) -> None:
    if query == "arm_fk":
        print("T =")
        print_matrix(reply["T"])
        flag = reply["flag"]
        print(f"pose (x, y, z, A, B, C) = {fmt(reply['pose'])}")
        print(f"FL1 = {flag} ({FL1_NAMES[flag]})")
    elif query == "arm_ik":
        print(f"{'FL1':<9}" + "".join(f"{f'J{i}':>10}" for i in range(1, 7)))
        for flag, row in enumerate(reply["q"]):
            cells = "".join(f"{fmt(v):>10}" for v in row)
            print(f"{flag} {FL1_NAMES[flag]:<7}{cells}")
    elif query == "arm_duration":
        print(f"{reply['seconds']:.3f} s")
    elif query == "hand_fk":
        for finger, T in enumerate(reply["T"], start=1):
            print(f"finger {finger} tip in the palm frame:")
            print_matrix(T)
        print("generalised coordinates (rows X, Y, Z, f1, f2; columns fingers 1..5):")
        print_matrix(reply["gen"])
    else:
        for name in ("below", "above"):
            print(f"{name} (rows q1..q4, columns fingers 1..5):")
            print_matrix(reply[name])


class Failed(Exception):
    """The local computation could not answer; `status` is the exit status."""

    def __init__(self, status: int) -> None:
        super().__init__(status)
        self.status = status


def _local(method: str, body: dict) -> dict:
    # armhand-kinematics is not a dependency of the client: a host without it asks the service.
    # The library answers the same queries the service serves (it is what the service runs).
    try:
        from armhand.kinematics.errors import OutOfRangeError, UnreachableError
        from armhand.kinematics.queries import QUERIES, KinematicsQueries
    except ImportError as error:
        print(f"armhand kin --local needs armhand-kinematics: pip install armhand-kinematics "
              f"(or leave out --local to ask the kinematics service) ({error})", file=sys.stderr)
        raise Failed(exit_codes.USAGE) from None
    import msgspec

    from armhand.schemas import decode, encode

    kinds = dict(QUERIES.values())  # method name -> request struct
    request = decode(encode({k: v for k, v in body.items() if v is not None}), kinds[method])
    try:
        return msgspec.to_builtins(getattr(KinematicsQueries(), method)(request))
    except (OutOfRangeError, UnreachableError) as error:
        print(f"refused ({error.code}): {error}", file=sys.stderr)
        raise Failed(exit_codes.for_refusal(error.code)) from None


def run(args: argparse.Namespace) -> int:
    try:
        method, body = _request(args)
    except Unusable as error:
        print(f"armhand kin {args.query}: {error}", file=sys.stderr)
        return exit_codes.USAGE
    if args.local:
        try:
            reply = _local(method, body)
        except Failed as failed:
            return failed.status
        print(json.dumps(reply)) if args.json else show(method, reply)
        return exit_codes.OK

    async def action(cell) -> int:
        reply = await getattr(cell.kin, method)(**body)
        if method == "arm_duration":  # the client API answers the number; print it as --local does
            reply = {"seconds": reply}
        print(json.dumps(reply)) if args.json else show(method, reply)
        return exit_codes.OK

    return run_with_cell(args, action, "kin")
