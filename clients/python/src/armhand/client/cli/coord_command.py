"""`armhand coord ...`: run, stop and watch sequences on the coordinator."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from armhand.client.cli import exit_codes
from armhand.client.cli.cli_support import run_with_cell
from armhand.client.cli.progress import ProgressLine
from armhand.client.key_messages import json_line
from armhand.runtime.file_arguments import is_stdin, load_document

HELP = "run, stop and watch sequences (synchronised arm+hand steps)"
DESCRIPTION = """Sequences on the coordinator (`armhand serve coord`).

  armhand coord run pick             the stored pick-and-place of what vision sees
  armhand coord run my_sequence.toml a sequence document (TOML or JSON, see schemas/json/sequence.json)
  armhand coord stop                 abort the running sequence (both devices stop)
  armhand coord status

`run` checks the whole sequence before the first move and shows a progress bar until the
sequence is done (exit 0) or aborted (exit 1, with the reason).

--json: `run` prints JSON lines (the accepted reply, then every coordinator state of the
sequence as it arrives, the last one done or aborted); `stop` and `status` print their
reply / state as one JSON object."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print JSON (run: JSON lines)")
    sub = parser.add_subparsers(dest="op", required=True, metavar="OP")
    run = sub.add_parser("run", help="run a stored sequence by name, or a TOML/JSON document")
    run.add_argument("sequence", help="a stored name (pick, pick:<label>, ...), a .toml/.json file, or - for "
                     "a document on standard input")
    run.add_argument("--no-wait", action="store_true", help="return once the sequence is accepted")
    stop = sub.add_parser("stop", help="abort the running sequence")
    status = sub.add_parser("status", help="the coordinator's state")
    for each in (run, stop, status):  # after the OP too; SUPPRESS keeps a --json given before it
        each.add_argument("--json", action="store_true", default=argparse.SUPPRESS, help="print JSON")


def run(args: argparse.Namespace) -> int:
    document = None
    if args.op == "run" and (is_stdin(args.sequence) or args.sequence.endswith((".toml", ".json"))):
        try:  # read before any session opens: an unusable file is a usage error, nothing is sent
            document = load_document(args.sequence)
        except (OSError, ValueError) as error:
            print(f"armhand coord run: {error}", file=sys.stderr)
            return exit_codes.USAGE

    async def action(cell) -> int:
        if args.op == "stop":
            reply = await cell.coord.stop()
            if args.json:
                print(json_line(reply.to_dict()))
            else:
                print("stopped" if reply.get("was_running") else "nothing was running (devices told to stop anyway)")
            return exit_codes.OK
        if args.op == "status":
            status = await cell.coord.status()
            print(json_line(status) if args.json else json.dumps(status, indent=2))
            return exit_codes.OK
        if document is not None:
            accepted = await cell.coord.run(sequence=document)
        else:
            accepted = await cell.coord.run(name=args.sequence)
        if args.json:
            return await _follow_as_json_lines(cell, accepted.to_dict(), args.no_wait)
        print(f"running {accepted['sequence']!r}: {accepted['steps']} steps, about {accepted['predicted_s']:.1f} s")
        if args.no_wait:
            return exit_codes.OK
        bar = ProgressLine()
        final = await cell.coord.follow(accepted["sequence"], bar.update)
        bar.update(final)
        bar.finish()
        if final["state"] == "aborted":
            print(f"aborted: {final.get('reason')}")
            return exit_codes.REFUSED
        print(f"done in {final.get('elapsed_s', 0.0):.1f} s")
        return exit_codes.OK

    return run_with_cell(args, action, "coord")


async def _follow_as_json_lines(cell, accepted: dict[str, Any], no_wait: bool) -> int:
    print(json_line(accepted), flush=True)
    if no_wait:
        return exit_codes.OK
    shown: list[dict[str, Any]] = []

    def on_state(state: dict[str, Any]) -> None:
        print(json_line(state), flush=True)
        shown.append(state)

    final = await cell.coord.follow(accepted["sequence"], on_state)
    if not shown or shown[-1] != final:  # finished before the first state arrived: status gave it
        print(json_line(final), flush=True)
    return exit_codes.REFUSED if final["state"] == "aborted" else exit_codes.OK
