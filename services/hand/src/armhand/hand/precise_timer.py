"""A timer for the event loop that fires within microseconds, not milliseconds.

asyncio's timers wait in epoll_wait, whose timeout has a resolution of 1 ms, rounded up
(CPython's selectors): a callback due in 0.3 ms runs after 1 ms. A poll's next QP line
must be handed over when the one before is nearly out on the wire, 0.6-0.8 ms later at
115200 baud; on asyncio's timers the lines went out 1.25 ms apart and the wire sat idle
between them. A Linux timerfd (CLOCK_MONOTONIC, the loop's clock) in the loop's selector
wakes the loop at its moment instead: one wake-up, as a plain timer.

The SSC-32 simulator times the line with it too: a simulated board answering up to 1 ms
late would be slower than the real one.

One callback pending at a time (a later `call_at` replaces it); `call_at` returns the
timer itself, whose `cancel` drops it, as a loop's TimerHandle would. Falls back to the
loop's own timers where timerfd is missing."""

from __future__ import annotations

import asyncio
import ctypes
import ctypes.util
import logging
import os
from collections.abc import Callable
from typing import Any

__all__ = ["PreciseTimer"]

_log = logging.getLogger(__name__)

_CLOCK_MONOTONIC = 1
_TFD_TIMER_ABSTIME = 1


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [("it_interval", _Timespec), ("it_value", _Timespec)]


def _libc() -> Any:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        libc.timerfd_create.argtypes = [ctypes.c_int, ctypes.c_int]
        libc.timerfd_settime.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Itimerspec), ctypes.c_void_p]
        return libc
    except (OSError, AttributeError):
        return None


_LIBC = _libc()


class PreciseTimer:
    def __init__(self) -> None:
        self._loop: asyncio.AbstractEventLoop | None = None
        self._fd = -1
        self._pending: tuple[Callable[..., None], tuple[Any, ...]] | None = None
        self._fallback: asyncio.TimerHandle | None = None

    def _open(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        if _LIBC is None:
            return
        fd = _LIBC.timerfd_create(_CLOCK_MONOTONIC, os.O_NONBLOCK | os.O_CLOEXEC)
        if fd < 0:
            _log.debug("timerfd_create failed (errno %s): using the loop's timers", ctypes.get_errno())
            return
        self._fd = fd
        loop.add_reader(fd, self._fired)

    def call_at(self, when: float, callback: Callable[..., None], *args: Any) -> PreciseTimer:
        """Run `callback(*args)` at loop time `when` (replacing any pending one)."""
        loop = asyncio.get_running_loop()
        if self._loop is not loop:
            self.close()
            self._open(loop)
        self.cancel()
        if self._fd < 0:
            self._fallback = loop.call_at(when, callback, *args)
            return self
        self._pending = (callback, args)
        seconds = max(when, 1e-9)
        whole = int(seconds)
        spec = _Itimerspec(_Timespec(0, 0), _Timespec(whole, max(1, int((seconds - whole) * 1e9))))
        if _LIBC.timerfd_settime(self._fd, _TFD_TIMER_ABSTIME, ctypes.byref(spec), None) != 0:
            self._pending = None
            self._fallback = loop.call_at(when, callback, *args)
        return self

    def cancel(self) -> None:
        self._pending = None
        if self._fallback is not None:
            self._fallback.cancel()
            self._fallback = None
        # A disarmed timerfd that already fired only leaves a count to read: _fired drops it.

    def _fired(self) -> None:
        try:
            os.read(self._fd, 8)
        except (BlockingIOError, OSError):
            return
        pending, self._pending = self._pending, None
        if pending is not None:
            callback, args = pending
            callback(*args)

    def close(self) -> None:
        self.cancel()
        if self._fd >= 0:
            if self._loop is not None and not self._loop.is_closed():
                self._loop.remove_reader(self._fd)
            os.close(self._fd)
            self._fd = -1
        self._loop = None
