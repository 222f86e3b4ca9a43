"""The Zenoh session of a command that only watches (`echo`, `hz`, `list`, `state`): opened
from the common flags, with an unusable config told apart from a network that cannot be
reached, each with its exit status."""

from __future__ import annotations

import argparse
import re
import sys

import zenoh

from armhand.client.cli import exit_codes
from armhand.client.cli.key_watch import watched_keys
from armhand.runtime import Node, logs
from armhand.runtime.zenoh_config import config_from_args
from armhand.schemas import KeySpace


def watch_target(args: argparse.Namespace, command: str) -> tuple[KeySpace, str] | int:
    """Logging set up, then the key space and key expression the command watches; or the
    usage exit status after saying on stderr what is wrong with KEYEXPR."""
    logs.configure(args.log_level)
    try:
        return watched_keys(args)
    except ValueError as error:
        print(f"armhand {command}: {error}", file=sys.stderr)
        return exit_codes.USAGE


def without_source(error: BaseException) -> str:
    """zenoh's message without the Rust source location it appends."""
    return re.sub(r"\s+at /\S+\.rs:\d+\.?$", "", str(error))


async def open_watching(args: argparse.Namespace, keys: KeySpace, command: str) -> Node | int:
    """The node, or the exit status after saying on stderr why there is none."""
    try:
        config = config_from_args(args)
    except (zenoh.ZError, OSError, ValueError) as error:
        print(f"armhand {command}: the Zenoh config does not load: {without_source(error)}", file=sys.stderr)
        return exit_codes.USAGE
    try:
        return await Node.open(config, keys, command)
    except zenoh.ZError as error:  # e.g. client mode and no router answers at --connect
        print(f"armhand {command}: cannot open a Zenoh session: {without_source(error)} (is the router at "
              "--connect running, and is this the right endpoint?)", file=sys.stderr)
        return exit_codes.UNAVAILABLE
