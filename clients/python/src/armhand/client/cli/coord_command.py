"""`armhand coord ...`: run, stop and watch sequences on the coordinator."""

from __future__ import annotations

import argparse
import json

from armhand.client.cli.cli_support import run_with_cell
from armhand.client.cli.progress import ProgressLine

HELP = "run, stop and watch sequences (synchronised arm+hand steps)"
DESCRIPTION = """Sequences on the coordinator (`armhand serve coord`).

  armhand coord run pick             the stored pick-and-place of what vision sees
  armhand coord run my_sequence.toml a sequence document (TOML or JSON, see schemas/json/sequence.json)
  armhand coord stop                 abort the running sequence (both devices stop)
  armhand coord status

`run` checks the whole sequence before the first move and shows a progress bar until the
sequence is done (exit 0) or aborted (exit 1, with the reason)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="op", required=True, metavar="OP")
    run = sub.add_parser("run", help="run a stored sequence by name, or a TOML/JSON document")
    run.add_argument("sequence", help="a stored name (pick, pick:<label>, ...) or a .toml/.json file")
    run.add_argument("--no-wait", action="store_true", help="return once the sequence is accepted")
    sub.add_parser("stop", help="abort the running sequence")
    sub.add_parser("status", help="the coordinator's state")


def run(args: argparse.Namespace) -> int:
    async def action(cell) -> int:
        if args.op == "stop":
            reply = await cell.coord.stop()
            print("stopped" if reply.get("was_running") else "nothing was running (devices told to stop anyway)")
            return 0
        if args.op == "status":
            print(json.dumps(await cell.coord.status(), indent=2))
            return 0
        if args.sequence.endswith((".toml", ".json")):
            from armhand.schemas.documents import read_sequence_document

            accepted = await cell.coord.run(sequence=read_sequence_document(args.sequence))
        else:
            accepted = await cell.coord.run(name=args.sequence)
        print(f"running {accepted['sequence']!r}: {accepted['steps']} steps, about {accepted['predicted_s']:.1f} s")
        if args.no_wait:
            return 0
        bar = ProgressLine()
        final = await cell.coord.follow(accepted["sequence"], bar.update)
        bar.update(final)
        bar.finish()
        if final["state"] == "aborted":
            print(f"aborted: {final.get('reason')}")
            return 1
        print(f"done in {final.get('elapsed_s', 0.0):.1f} s")
        return 0

    return run_with_cell(args, action, "coord")
