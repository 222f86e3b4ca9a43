"""What the one-shot commands (`armhand arm|hand|kin ...`) share: opening the client from
the common flags, running one request, and printing refusals the same way.

Exit codes (`exit_codes`, as for every command): 0 done, 1 refused (the reason on stderr), 2
unusable settings (the Zenoh config, the identity), 3 the service is not reachable or refused
`forbidden` (not allowed), 4 the service did not answer in time."""

from __future__ import annotations

import argparse
import asyncio
import math
import sys
from collections.abc import Awaitable, Callable
from typing import Any

import zenoh

from armhand.client.cell import Cell
from armhand.client.cli import exit_codes
from armhand.client.connection import open_node
from armhand.runtime import NoService, Refused, RequestTimeout, logs
from armhand.runtime.zenoh_config import config_from_args

# The names the command modules import; the values are `exit_codes`'.
EXIT_REFUSED = exit_codes.REFUSED
EXIT_NO_SERVICE = exit_codes.UNAVAILABLE
EXIT_USAGE = exit_codes.USAGE
EXIT_TIMEOUT = exit_codes.TIMEOUT


async def open_cell(args: argparse.Namespace, name: str = "cli") -> Cell:
    node = await open_node(
        prefix=args.prefix, connect=args.connect, listen=args.listen,
        multicast_scouting=not args.no_multicast_scouting, zenoh_config=args.zenoh_config,
        mode=args.zenoh_mode, name=name, identity=getattr(args, "identity", None),
    )  # fmt: skip
    return Cell(node)


def run_with_cell(args: argparse.Namespace, action: Callable[[Cell], Awaitable[Any]], service: str) -> int:
    """Open a cell, run `action`, print refusals; returns the exit code."""
    logs.configure(args.log_level)

    async def main() -> int:
        try:
            config_from_args(args)
        except (zenoh.ZError, OSError, ValueError) as error:
            print(f"armhand: the Zenoh config does not load: {_without_source(error)}", file=sys.stderr)
            return EXIT_USAGE
        try:
            cell = await open_cell(args)
        except ValueError as error:  # an identity (flag, env or certificate CN) that is not one key chunk
            print(f"armhand: {error}", file=sys.stderr)
            return EXIT_USAGE
        except zenoh.ZError as error:  # e.g. client mode and no router answers at --connect
            print(f"armhand: cannot open a Zenoh session: {_without_source(error)} (is the router at --connect "
                  "running, and is this the right endpoint?)", file=sys.stderr)
            return EXIT_NO_SERVICE
        try:
            result = await action(cell)
            return int(result or 0)
        except Refused as error:
            print(f"refused ({error.code}): {error.message}", file=sys.stderr)
            return exit_codes.for_refusal(error.code)
        except NoService:
            print(f"no {service} service answers under prefix {args.prefix!r}; start it (`armhand serve {service}`) "
                  "or point --connect at its machine (or the router's access control does not let you reach it)",
                  file=sys.stderr)
            return EXIT_NO_SERVICE
        except RequestTimeout as error:
            print(f"timeout: {error}", file=sys.stderr)
            return EXIT_TIMEOUT
        finally:
            cell.close()

    return asyncio.run(main())


def _without_source(error: Exception) -> str:
    return str(error).split("  at ", 1)[0]  # Zenoh appends the Rust source location


def numbers(text: str) -> float:
    """argparse type for a number where 'nan' is allowed (NaN = leave that joint)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def fmt(value: Any, digits: int = 3) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(fmt(v, digits) for v in value) + "]"
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "nan"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def print_matrix(rows: list[list[float]], indent: str = "  ", digits: int = 3) -> None:
    for row in rows:
        print(indent + " ".join(f"{fmt(v, digits):>10}" for v in row))
