"""Running a device simulator as a process (`armhand sim cr1|ssc32`): start its pty, print
the one line scripts parse (`<name> simulator on /dev/pts/N[ link PATH]`), serve until
SIGINT/SIGTERM, close the pty and remove the link.

With `--faults`, stdin is a fault console, one command a line:
`mute`, `garbage`, `truncate`, `drop`, `slow [FACTOR]`, `alarm [NO]` (CR1), `clear [FAULT]`,
`faults` (what is on). Each command answers one line on stdout: `ok: ...` or `error: ...`."""

from __future__ import annotations

import asyncio
import signal
import sys
import threading
from typing import Protocol

from armhand.runtime.pty_link import LinkPathInUse


class Simulator(Protocol):
    link_path: str | None
    faults: list[str]

    async def start(self) -> str: ...

    async def stop(self) -> None: ...

    async def inject(self, fault: str, value: float | None = None) -> None: ...

    async def clear(self, fault: str | None = None) -> None: ...


FAULTS_HELP = ("read fault switches from stdin, one a line: mute, garbage, truncate, drop, slow [FACTOR], "
               "alarm [NO] (cr1 only), clear [FAULT], faults; each answers 'ok: ...' or 'error: ...'")


def run_simulator(simulator: Simulator, name: str, *, fault_console: bool = False) -> int:
    try:
        return asyncio.run(_serve(simulator, name, fault_console))
    except (LinkPathInUse, OSError) as exc:
        print(f"armhand sim {name}: {exc}", file=sys.stderr)
        return 1


async def _serve(simulator: Simulator, name: str, fault_console: bool) -> int:
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(signum, stop.set)
    console = None
    try:
        path = await simulator.start()
        link = f" link {simulator.link_path}" if simulator.link_path else ""
        print(f"{name} simulator on {path}{link}", flush=True)
        if fault_console:
            console = asyncio.create_task(_fault_console(simulator))
        await stop.wait()
    finally:
        if console is not None:
            console.cancel()
        await simulator.stop()
        for signum in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(signum)
    return 0


async def _fault_console(simulator: Simulator) -> None:
    # A daemon thread, not the loop's executor: a readline blocked on a terminal must not
    # hold up the shutdown after SIGINT.
    loop = asyncio.get_running_loop()
    lines: asyncio.Queue[str] = asyncio.Queue()

    def read() -> None:
        for line in sys.stdin:
            loop.call_soon_threadsafe(lines.put_nowait, line)

    threading.Thread(target=read, name="fault-console", daemon=True).start()
    while True:
        print(await fault_command(simulator, await lines.get()), flush=True)


async def fault_command(simulator: Simulator, line: str) -> str:
    """One console line -> its answer; never raises."""
    words = line.split()
    if not words:
        return "error: empty command; try: mute, garbage, truncate, drop, slow 10, alarm, clear, faults"
    verb, argument = words[0].lower(), (words[1] if len(words) > 1 else None)
    try:
        if verb == "faults":
            pass
        elif verb == "clear":
            await simulator.clear(argument)
        else:
            await simulator.inject(verb, None if argument is None else float(argument))
    except ValueError as error:
        return f"error: {error}"
    return f"ok: faults on: {', '.join(simulator.faults) or 'none'}"
