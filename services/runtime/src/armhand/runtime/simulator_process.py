"""Running a device simulator as a process (`armhand sim cr1|ssc32`): start its pty, print
the one line scripts parse (`<name> simulator on /dev/pts/N[ link PATH]`), serve until
SIGINT/SIGTERM, close the pty and remove the link."""

from __future__ import annotations

import asyncio
import signal
import sys
from typing import Protocol

from armhand.runtime.pty_link import LinkPathInUse


class Simulator(Protocol):
    link_path: str | None

    async def start(self) -> str: ...

    async def stop(self) -> None: ...


def run_simulator(simulator: Simulator, name: str) -> int:
    try:
        return asyncio.run(_serve(simulator, name))
    except (LinkPathInUse, OSError) as exc:
        print(f"armhand sim {name}: {exc}", file=sys.stderr)
        return 1


async def _serve(simulator: Simulator, name: str) -> int:
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(signum, stop.set)
    try:
        path = await simulator.start()
        link = f" link {simulator.link_path}" if simulator.link_path else ""
        print(f"{name} simulator on {path}{link}", flush=True)
        await stop.wait()
    finally:
        await simulator.stop()
        for signum in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(signum)
    return 0
