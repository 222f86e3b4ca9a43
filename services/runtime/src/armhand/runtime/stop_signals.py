"""SIGINT and SIGTERM as a stop event, for commands that may also run inside another
program (tests, an embedding application) and must then leave its signals alone."""

from __future__ import annotations

import asyncio
import signal
from collections.abc import Callable

__all__ = ["set_on_stop_signals"]


def set_on_stop_signals(stop: asyncio.Event) -> Callable[[], None]:
    """From now, SIGINT and SIGTERM set `stop`; returns what takes those handlers away again.
    Off the main thread the loop cannot take signal handlers: nothing is installed, and
    whoever runs the command stops it through `stop`."""
    loop = asyncio.get_running_loop()
    handled = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(signum, stop.set)
        except (RuntimeError, ValueError):  # not the main thread
            continue
        handled.append(signum)

    def remove() -> None:
        for signum in handled:
            loop.remove_signal_handler(signum)

    return remove
