"""A serial port opened with the standard library alone, to probe what is behind it.

The device servers open their ports through pyserial-asyncio (armhand.runtime.serial_link);
the doctor does not, for two reasons: it must run on a machine that installed only the client
(an operator's laptop, a vision PC: no pyserial there), and it must leave a port as it found
it, settings included, so the server that opens it next is not surprised. Everything it
changes (speed, framing, raw mode) is restored on close."""

from __future__ import annotations

import asyncio
import contextlib
import fcntl
import os
import termios
from typing import Any

from armhand.runtime.serial_link import LineFraming, is_pseudo_terminal

__all__ = ["PortBusy", "PortError", "RawPort"]

_WRITE_RETRY_S = 0.005


class PortError(OSError):
    """The port cannot be opened or set up (gone, no permission, not a tty, unsupported speed)."""


class PortBusy(PortError):
    """Another program holds the port exclusively (pyserial's `exclusive=True` takes a flock)."""


class RawPort:
    """One open port: set a framing, send a query, collect the answer, restore on close."""

    def __init__(self, path: str, fd: int, saved: list[Any]) -> None:
        self.path = path
        self.fd = fd
        self.pseudo_terminal = is_pseudo_terminal(path)
        self._saved = saved

    @classmethod
    def open(cls, path: str) -> RawPort:
        # O_NONBLOCK: a port without carrier must not hang the open; O_NOCTTY: never become
        # the doctor's controlling terminal.
        try:
            fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as error:
            raise PortError(error.errno, f"cannot open {path}: {error.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise PortBusy(0, f"{path} is locked by another program (opened exclusively)") from None
        except OSError:
            pass  # a file system without flock: nothing to honour
        try:
            saved = termios.tcgetattr(fd)
        except termios.error as error:
            os.close(fd)
            raise PortError(0, f"{path} is not a serial port (no terminal settings: {error.args[-1]})") from None
        return cls(path, fd, saved)

    def configure(self, framing: LineFraming) -> None:
        """Raw 8-bit mode at `framing`. A pty keeps no parity (Linux drops PARENB and then
        refuses a change of that bit alone), so parity is left off there, as the servers do."""
        speed = getattr(termios, f"B{framing.baud}", None)
        if speed is None:
            raise PortError(0, f"{framing.baud} baud is not a speed this system's termios knows")
        attrs = termios.tcgetattr(self.fd)
        iflag, oflag, cflag, lflag = attrs[0], attrs[1], attrs[2], attrs[3]
        iflag &= ~(termios.IGNBRK | termios.BRKINT | termios.PARMRK | termios.ISTRIP | termios.INLCR
                   | termios.IGNCR | termios.ICRNL | termios.IXON | termios.IXOFF | termios.INPCK)
        oflag &= ~termios.OPOST
        lflag &= ~(termios.ECHO | termios.ECHONL | termios.ICANON | termios.ISIG | termios.IEXTEN)
        cflag &= ~(termios.CSIZE | termios.PARENB | termios.PARODD | termios.CSTOPB | termios.CRTSCTS)
        cflag |= termios.CREAD | termios.CLOCAL | {5: termios.CS5, 6: termios.CS6, 7: termios.CS7}.get(
            framing.data_bits, termios.CS8)
        if framing.parity in ("E", "O") and not self.pseudo_terminal:
            cflag |= termios.PARENB | (termios.PARODD if framing.parity == "O" else 0)
        if framing.stop_bits == 2:
            cflag |= termios.CSTOPB
        attrs[0:4] = [iflag, oflag, cflag, lflag]
        attrs[4] = attrs[5] = speed
        attrs[6][termios.VMIN] = 0
        attrs[6][termios.VTIME] = 0
        try:
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
            termios.tcflush(self.fd, termios.TCIOFLUSH)
        except termios.error as error:
            raise PortError(0, f"cannot set {self.path} to {framing}: {error.args[-1]}") from None

    async def exchange(self, request: bytes, timeout: float, terminator: bytes = b"\r") -> bytes:
        """Send `request`, return what came back up to and including `terminator`, or what
        had come when `timeout` ran out (possibly nothing)."""
        self.discard_input()
        await self._write(request, timeout)
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        received = bytearray()
        while terminator not in received:
            chunk = await self._read_some(deadline - loop.time())
            if chunk is None:
                break
            received += chunk
        end = received.find(terminator)
        return bytes(received if end < 0 else received[: end + len(terminator)])

    async def settle(self, quiet_s: float, limit_s: float) -> bytes:
        """Discard input until the line has been quiet for `quiet_s` (at most `limit_s`): the
        tail of a late answer must not be read as the answer to the next query."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + limit_s
        discarded = bytearray(self.discard_input())
        while loop.time() < deadline:
            chunk = await self._read_some(min(quiet_s, deadline - loop.time()))
            if chunk is None:
                break
            discarded += chunk
        return bytes(discarded)

    def discard_input(self) -> bytes:
        taken = bytearray()
        while True:
            try:
                chunk = os.read(self.fd, 4096)
            except (BlockingIOError, OSError):
                break
            if not chunk:
                break
            taken += chunk
        return bytes(taken)

    def close(self) -> None:
        with contextlib.suppress(termios.error, OSError):
            termios.tcsetattr(self.fd, termios.TCSANOW, self._saved)
        with contextlib.suppress(OSError):
            fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)

    async def _write(self, data: bytes, timeout: float) -> None:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        view = memoryview(data)
        while view:
            try:
                view = view[os.write(self.fd, view):]
            except BlockingIOError:
                if loop.time() > deadline:
                    raise PortError(0, f"{self.path} does not take output (flow control held?)") from None
                await asyncio.sleep(_WRITE_RETRY_S)  # a full output buffer drains at the baud rate

    async def _read_some(self, timeout: float) -> bytes | None:
        """What has arrived (b"" after a wake-up with nothing to read), None when nothing came
        within `timeout` or the line hung up."""
        if timeout <= 0:
            return None
        loop = asyncio.get_running_loop()
        ready: asyncio.Future[None] = loop.create_future()
        def wake() -> None:
            if not ready.done():
                ready.set_result(None)

        loop.add_reader(self.fd, wake)
        try:
            async with asyncio.timeout(timeout):
                await ready
        except TimeoutError:
            return None
        finally:
            loop.remove_reader(self.fd)
        try:
            return os.read(self.fd, 4096) or None  # readable yet empty: a hang-up
        except BlockingIOError:
            return b""
        except OSError as error:  # EIO: the other end of a pty went away, an adapter unplugged
            raise PortError(error.errno, f"{self.path} went away: {error.strerror}") from None
