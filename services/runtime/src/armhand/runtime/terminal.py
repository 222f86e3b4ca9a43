"""The keyboard and screen of the interactive bring-up tools (`armhand hand calibrate`,
`armhand arm jog`): keys one at a time from a real terminal, and a status line redrawn in
place under the messages.

The terminal goes to cbreak mode (no line buffering, no echo) and back on exit, whatever
happened; Ctrl-C still interrupts (the tools clean up in `finally`). Keys arrive on the event
loop as they are typed and queue until the tool asks, so keys typed while a move runs are
handled together afterwards. "Urgent" keys (a tool's stop key) call back at once instead,
from the reader itself, so a stop never waits behind a move in progress.

Keys are named: printable characters stand for themselves (" " for the space bar), the rest
are "left", "right", "up", "down", "enter", "backspace", "tab", "esc" and "delete"; escape
sequences the decoder does not know are dropped whole."""

from __future__ import annotations

import asyncio
import contextlib
import os
import sys
import termios
from collections.abc import Callable, Mapping
from typing import Any, TextIO

__all__ = ["KeyDecoder", "Keyboard", "NotATerminal", "Screen"]

_ESC = 0x1B
# CSI / SS3 final bytes of the keys the tools use (arrows; Delete is CSI 3 ~).
_ARROWS = {ord("A"): "up", ord("B"): "down", ord("C"): "right", ord("D"): "left"}
_CONTROL = {0x0D: "enter", 0x0A: "enter", 0x7F: "backspace", 0x08: "backspace", 0x09: "tab"}


class NotATerminal(Exception):
    """stdin is not a terminal: the tool is interactive and cannot run from a pipe or a file."""


class KeyDecoder:
    """Bytes typed -> key names. An escape sequence split across two reads is kept until
    its end arrives (a lone ESC counts as the Esc key once the next byte shows it is not the
    start of a sequence)."""

    def __init__(self) -> None:
        self._pending = b""

    def feed(self, data: bytes) -> list[str]:
        buffer = self._pending + data
        keys: list[str] = []
        i = 0
        while i < len(buffer):
            byte = buffer[i]
            if byte != _ESC:
                keys.extend(self._plain(buffer[i:i + 1]))
                i += 1
                continue
            end = _sequence_end(buffer, i)
            if end is None:  # incomplete: wait for the rest
                break
            keys.extend(_escape_key(buffer[i:end]))
            i = end
        self._pending = buffer[i:]
        return keys

    @staticmethod
    def _plain(byte: bytes) -> list[str]:
        code = byte[0]
        if code in _CONTROL:
            return [_CONTROL[code]]
        if code < 0x20:
            return []  # other control characters mean nothing to the tools
        return [byte.decode("latin-1")]


def _sequence_end(buffer: bytes, start: int) -> int | None:
    """Index just past the escape sequence at `start`, None while it is incomplete."""
    if start + 1 >= len(buffer):
        return None
    kind = buffer[start + 1]
    if kind == ord("O"):  # SS3: ESC O <final> (arrows in application mode)
        return start + 3 if start + 2 < len(buffer) else None
    if kind != ord("["):
        return start + 1  # ESC then an ordinary key: ESC alone
    i = start + 2
    while i < len(buffer):
        if 0x40 <= buffer[i] <= 0x7E:  # CSI final byte
            return i + 1
        i += 1
    return None


def _escape_key(sequence: bytes) -> list[str]:
    if len(sequence) == 1:
        return ["esc"]
    final = sequence[-1]
    if sequence[1] == ord("[") and sequence[2:] == b"3~":
        return ["delete"]
    if final in _ARROWS and sequence[2:-1] in (b"", b"1", b"1;2", b"1;5"):
        return [_ARROWS[final]]
    return []


class Keyboard:
    """A terminal's keys on the event loop: `with Keyboard() as keys: await keys.next()`.

    `urgent`: key -> callback run as soon as the key is read (not queued)."""

    def __init__(self, stream: TextIO | None = None, *, urgent: Mapping[str, Callable[[], None]] | None = None) -> None:
        self._stream = stream if stream is not None else sys.stdin
        self._urgent = dict(urgent or {})
        self._decoder = KeyDecoder()
        self._queue: list[str] = []
        self._arrived = asyncio.Event()
        self._closed = False
        self._saved: list[Any] | None = None
        self._fd = -1

    def __enter__(self) -> Keyboard:
        try:
            self._fd = self._stream.fileno()
        except (AttributeError, OSError, ValueError):
            self._fd = -1
        if self._fd < 0 or not os.isatty(self._fd):
            raise NotATerminal("this tool is interactive: run it in a terminal (stdin is not one)")
        self._saved = termios.tcgetattr(self._fd)
        mode = termios.tcgetattr(self._fd)
        mode[3] &= ~(termios.ICANON | termios.ECHO)  # lflags: keys at once, not echoed; ISIG stays
        mode[6][termios.VMIN], mode[6][termios.VTIME] = 1, 0
        termios.tcsetattr(self._fd, termios.TCSANOW, mode)
        asyncio.get_running_loop().add_reader(self._fd, self._readable)
        return self

    def __exit__(self, *exc_info: object) -> None:
        with contextlib.suppress(Exception):  # the loop may be closing: the terminal matters more
            asyncio.get_running_loop().remove_reader(self._fd)
        if self._saved is not None:
            with contextlib.suppress(termios.error):
                termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
            self._saved = None

    def _readable(self) -> None:
        try:
            data = os.read(self._fd, 1024)
        except OSError:
            data = b""
        if not data:  # the terminal went away (hang-up): the tools end
            self._closed = True
            asyncio.get_running_loop().remove_reader(self._fd)
        for key in self._decoder.feed(data):
            action = self._urgent.get(key)
            if action is not None:
                action()
            else:
                self._queue.append(key)
        self._arrived.set()

    async def next(self) -> list[str]:
        """Every key typed since the last call, waiting for at least one. EOFError once the
        terminal has closed and nothing is left."""
        while not self._queue:
            if self._closed:
                raise EOFError("the terminal closed")
            self._arrived.clear()
            await self._arrived.wait()
        keys, self._queue = self._queue, []
        return keys

    def push_back(self, keys: list[str]) -> None:
        """Put keys not yet handled in front of the queue (a prompt read too far)."""
        self._queue[:0] = keys
        if keys:
            self._arrived.set()

    async def read_line(self, screen: Screen, prompt: str) -> str | None:
        """A line typed at `prompt` (Backspace edits, Enter ends it); None when Esc cancels."""
        text = ""
        screen.status(prompt + text)
        while True:
            keys = await self.next()
            for n, key in enumerate(keys):
                if key == "enter":
                    self.push_back(keys[n + 1:])
                    return text
                if key == "esc":
                    self.push_back(keys[n + 1:])
                    return None
                if key == "backspace":
                    text = text[:-1]
                elif len(key) == 1:
                    text += key
            screen.status(prompt + text)


class Screen:
    """Messages scroll up; one status line stays at the bottom, redrawn in place."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self._out = stream if stream is not None else sys.stdout
        self._status = ""

    def say(self, text: str) -> None:
        """A message above the status line (which is drawn again under it)."""
        self._out.write("\r\x1b[K" + text.replace("\n", "\r\n\x1b[K") + "\r\n" + self._status)
        self._out.flush()

    def status(self, text: str) -> None:
        self._status = text
        self._out.write("\r\x1b[K" + text)
        self._out.flush()

    def done(self) -> None:
        """Leave the status line as it is and move below it (on exit)."""
        self._out.write("\r\n")
        self._out.flush()
        self._status = ""
