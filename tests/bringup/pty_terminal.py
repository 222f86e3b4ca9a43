"""A command run in a real pseudo-terminal, driven by the test as a user at the keyboard: keys
typed into the pty's master side, the screen read back from it (escape sequences stripped)."""

from __future__ import annotations

import asyncio
import contextlib
import fcntl
import os
import pty
import re
import signal
import struct
import subprocess
import sys
import termios

CLI = [sys.executable, "-m", "armhand.client.cli.main"]
# The program's own session, with the pty as its controlling terminal (as a shell gives it),
# so Ctrl-C typed into the pty interrupts it; set in the child, not by a preexec hook (this
# process has Zenoh's threads). Like a shell, the child starts the program with SIGINT at
# its default and unblocked: a disposition or mask this test process was left with (it runs
# many tests and libraries) is inherited through exec and would make Ctrl-C do nothing.
_CONTROLLING = ("import fcntl, os, signal, sys, termios; fcntl.ioctl(0, termios.TIOCSCTTY, 0); "
                "signal.signal(signal.SIGINT, signal.SIG_DFL); "
                "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT}); "
                "os.execvp(sys.argv[1], sys.argv[1:])")
_ANSI = re.compile(rb"\x1b\[[0-9;?]*[A-Za-z]")


class PtyTerminal:
    """`async with PtyTerminal(argv) as term:` then `term.type(...)`, `await term.expect(...)`."""

    def __init__(self, argv: list[str], *, env: dict[str, str] | None = None, columns: int = 200) -> None:
        self.argv = argv
        self.env = {**os.environ, "TERM": "xterm", **(env or {})}
        self.columns = columns
        self.screen = ""      # everything shown so far, escape sequences stripped
        self.cursor = 0       # where the next expect starts looking
        self._changed = asyncio.Event()
        self._eof = False
        self.process: subprocess.Popen[bytes] | None = None
        self._master = -1

    async def __aenter__(self) -> PtyTerminal:
        self._master = self._spawn()
        asyncio.get_running_loop().add_reader(self._master, self._readable)
        return self

    def _spawn(self) -> int:
        """Start the program with the pty's slave side as its terminal; returns the master."""
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 50, self.columns, 0, 0))
        self.process = subprocess.Popen([sys.executable, "-c", _CONTROLLING, *self.argv], stdin=slave, stdout=slave,
                                        stderr=slave, env=self.env, start_new_session=True, close_fds=True)
        os.close(slave)
        return master

    async def __aexit__(self, *exc_info: object) -> None:
        if self.process is not None and self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGTERM)
            await asyncio.to_thread(self.process.wait, 20)
        with contextlib.suppress(Exception):
            asyncio.get_running_loop().remove_reader(self._master)
        os.close(self._master)

    def _readable(self) -> None:
        try:
            data = os.read(self._master, 65536)
        except OSError:  # EIO: the child closed its side
            data = b""
        if not data:
            self._eof = True
            asyncio.get_running_loop().remove_reader(self._master)
        self.screen += _ANSI.sub(b"", data).decode("utf-8", errors="replace")
        self._changed.set()

    def type(self, keys: str | bytes) -> None:
        """Keys as the terminal would send them (arrows: "\\x1b[C", Enter: "\\r")."""
        os.write(self._master, keys.encode() if isinstance(keys, str) else keys)

    async def expect(self, pattern: str, timeout: float = 30.0) -> re.Match[str]:
        """The first match of `pattern` after the cursor, waiting for it to be shown; the cursor
        then moves past it."""
        regex = re.compile(pattern)
        try:
            async with asyncio.timeout(timeout):
                while True:
                    match = regex.search(self.screen, self.cursor)
                    if match is not None:
                        self.cursor = match.end()
                        return match
                    if self._eof:
                        raise AssertionError(f"the program ended without showing {pattern!r}:\n{self.tail()}")
                    self._changed.clear()
                    await self._changed.wait()
        except TimeoutError:
            raise AssertionError(f"{pattern!r} not shown within {timeout} s:\n{self.tail()}") from None

    async def exit_code(self, timeout: float = 30.0) -> int:
        assert self.process is not None
        try:
            code = await asyncio.to_thread(self.process.wait, timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"the program did not end within {timeout} s ({self._signals()}):\n"
                                 f"{self.tail()}") from None
        # What it printed last is still on its way through the pty.
        async with asyncio.timeout(timeout):
            while not self._eof:
                self._changed.clear()
                await self._changed.wait()
        return code

    def _signals(self) -> str:
        """The program's signal masks as the kernel has them (why a Ctrl-C did nothing)."""
        assert self.process is not None
        try:
            with open(f"/proc/{self.process.pid}/status") as status:
                return ", ".join(line.strip() for line in status if line.startswith(("SigBlk", "SigIgn", "SigCgt")))
        except OSError as error:
            return f"no status: {error}"

    def tail(self, characters: int = 3000) -> str:
        return self.screen[-characters:].replace("\r", "\n")
