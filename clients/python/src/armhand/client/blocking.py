"""Blocking wrappers for scripts, notebooks and the CLI: the async API run on a private
event loop in a background thread.

    with BlockingCell(connect=["tcp/127.0.0.1:7447"]) as cell:
        cell.arm.mov("P1")
        cell.arm.wait_stop()
"""

from __future__ import annotations

import asyncio
import functools
import threading
from typing import Any

from armhand.client.cell import Cell


class _Blocking:
    """Calls each coroutine method of `target` on the loop and waits for its result; the
    ops a device client serves through its `__getattr__` are coroutine functions too."""

    def __init__(self, target: Any, loop: asyncio.AbstractEventLoop) -> None:
        self._target = target
        self._loop = loop

    def __getattr__(self, name: str) -> Any:
        attribute = getattr(self._target, name)
        if not asyncio.iscoroutinefunction(attribute):
            return attribute

        @functools.wraps(attribute)
        def call(*args: Any, **kwargs: Any) -> Any:
            return asyncio.run_coroutine_threadsafe(attribute(*args, **kwargs), self._loop).result()

        return call

    def __dir__(self) -> list[str]:
        return dir(self._target)


class BlockingCell:
    def __init__(self, timeout: float = 10.0, **network: Any) -> None:
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="armhand-client", daemon=True)
        self._thread.start()
        try:
            self._cell = asyncio.run_coroutine_threadsafe(Cell.open(timeout, **network), self._loop).result()
        except BaseException:
            self._stop_loop()
            raise
        self.arm = _Blocking(self._cell.arm, self._loop)
        self.hand = _Blocking(self._cell.hand, self._loop)
        self.kin = _Blocking(self._cell.kin, self._loop)
        self.coord = _Blocking(self._cell.coord, self._loop)

    @property
    def cell(self) -> Cell:
        return self._cell

    def wrap(self, target: Any) -> Any:
        """The blocking twin of another async object on this cell's connection, e.g. a
        `DeviceClient(bc.cell.connection, commands)` for a command set of one's own."""
        return _Blocking(target, self._loop)

    def close(self) -> None:
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._cell.close)
            self._stop_loop()

    def _stop_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=5)

    def __enter__(self) -> BlockingCell:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
