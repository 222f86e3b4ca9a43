"""`armhand schema`: write the wire contract's JSON Schema files."""

from __future__ import annotations

import argparse
from pathlib import Path

from armhand.schemas import export

HELP = "export the wire contract as JSON Schema files"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out", nargs="?", type=Path, default=None,
                        help="output folder (default: schemas/json of this checkout)")


def run(args: argparse.Namespace) -> int:
    return export.main([str(args.out)] if args.out else [])
