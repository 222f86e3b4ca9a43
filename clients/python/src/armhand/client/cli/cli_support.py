"""What the one-shot commands (`armhand arm|hand|kin ...`) share: opening the client from
the common flags, running one request, and printing refusals the same way.

Exit codes: 0 done, 1 refused (the reason on stderr), 2 unusable settings (e.g. the identity),
3 the service is not reachable."""

from __future__ import annotations

import argparse
import asyncio
import math
import sys
from collections.abc import Awaitable, Callable
from typing import Any

from armhand.client.cell import Cell
from armhand.client.connection import open_node
from armhand.runtime import NoService, Refused, RequestTimeout, logs

EXIT_REFUSED = 1
EXIT_NO_SERVICE = 3
EXIT_USAGE = 2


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
            cell = await open_cell(args)
        except ValueError as error:  # an identity (flag, env or certificate CN) that is not one key chunk
            print(f"armhand: {error}", file=sys.stderr)
            return EXIT_USAGE
        try:
            result = await action(cell)
            return int(result or 0)
        except Refused as error:
            print(f"refused ({error.code}): {error.message}", file=sys.stderr)
            return EXIT_REFUSED
        except NoService:
            print(f"no {service} service answers under prefix {args.prefix!r}; start it (`armhand serve {service}`) "
                  "or point --connect at its machine", file=sys.stderr)
            return EXIT_NO_SERVICE
        except RequestTimeout as error:
            print(f"timeout: {error}", file=sys.stderr)
            return EXIT_REFUSED
        finally:
            cell.close()

    return asyncio.run(main())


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
