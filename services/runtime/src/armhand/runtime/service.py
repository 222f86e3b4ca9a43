"""Run a service process: open the Zenoh node, hold the liveliness token (once it serves), run the
service's main coroutine, and on SIGINT/SIGTERM undeclare everything, close the session
and exit 0 without hanging."""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
from collections.abc import Callable, Coroutine
from typing import Any

import zenoh

from armhand.runtime import exit_codes, logs
from armhand.runtime.node import Node
from armhand.runtime.zenoh_config import config_from_args, keys_from_args

ServiceMain = Callable[[Node, asyncio.Event], Coroutine[Any, Any, None]]


def run_service(args: argparse.Namespace, name: str, main: ServiceMain, *, alive: bool = True,
                serves: bool = True) -> int:
    """Blocking entry point for `armhand serve ...` and friends. Returns the exit code.

    The liveliness token P/alive/<name> is declared once the service's queryables are (a
    service that `serves` nothing, such as a camera, declares it at start)."""
    logs.configure(getattr(args, "log_level", "info"))
    return asyncio.run(_run(args, name, main, alive, serves))


async def _run(args: argparse.Namespace, name: str, main: ServiceMain, alive: bool, serves: bool) -> int:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for signum in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(signum, stop.set)
    try:
        config = config_from_args(args)
    except (OSError, ValueError, zenoh.ZError) as error:  # the file, or a flag zenoh refuses
        print(f"armhand {name}: unusable Zenoh configuration: {error}", file=sys.stderr)
        return exit_codes.USAGE
    try:
        node = await Node.open(config, keys_from_args(args), name)
    except zenoh.ZError as error:
        print(f"armhand {name}: cannot open a Zenoh session: {error}", file=sys.stderr)
        return exit_codes.UNAVAILABLE
    node.log.info("started", prefix=node.keys.prefix, run=node.run_id)
    code = exit_codes.OK
    try:
        if alive and serves:
            node.declare_alive_once_serving(name)
        elif alive:
            node.declare_alive(name)
        body = asyncio.create_task(main(node, stop))
        waiter = asyncio.create_task(stop.wait())
        await asyncio.wait({body, waiter}, return_when=asyncio.FIRST_COMPLETED)
        stop.set()
        if not body.done():
            body.cancel()
        try:
            await body
        except asyncio.CancelledError:
            pass
        except Exception:
            node.log.error("failed", exc_info=True)
            code = 1  # the service itself failed (its log says how): not one of the CLI's statuses
        waiter.cancel()
        await node.drain()
    finally:
        node.close()
        node.log.info("stopped")
    return code
