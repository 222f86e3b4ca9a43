"""A small Chrome DevTools protocol client over a WebSocket, on the standard library alone:
enough to navigate a headless Chromium, let a page run in real time, and take screenshots.

Only what CDP needs of RFC 6455: one connection, text frames (masked, as a client must),
replies matched to requests by id, events skipped."""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import time
from urllib.parse import urlsplit

_OPCODE_TEXT, _OPCODE_CLOSE, _OPCODE_PING, _OPCODE_PONG = 0x1, 0x8, 0x9, 0xA


class DevToolsError(RuntimeError):
    pass


class DevTools:
    """One DevTools target (a page), e.g. `DevTools.connect("ws://127.0.0.1:9222/devtools/page/ID")`."""

    def __init__(self, sock: socket.socket) -> None:
        self._sock = sock
        self._buffer = b""
        self._next_id = 0

    @classmethod
    def connect(cls, url: str, timeout: float = 10.0) -> DevTools:
        parts = urlsplit(url)
        if parts.scheme != "ws":
            raise DevToolsError(f"expected a ws:// DevTools URL, got {url!r}")
        sock = socket.create_connection((parts.hostname, parts.port or 80), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        request = (f"GET {parts.path or '/'} HTTP/1.1\r\nHost: {parts.netloc}\r\nUpgrade: websocket\r\n"
                   f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")  # fmt: skip
        sock.sendall(request.encode())
        client = cls(sock)
        head = client._read_until(b"\r\n\r\n")
        if not head.startswith(b"HTTP/1.1 101"):
            sock.close()
            raise DevToolsError(f"the browser refused the DevTools connection: {head.splitlines()[0]!r}")
        return client

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> DevTools:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def call(self, method: str, timeout: float = 30.0, **params) -> dict:
        """Send one command and return its result (events that arrive meanwhile are dropped)."""
        self._next_id += 1
        request_id = self._next_id
        self._send(json.dumps({"id": request_id, "method": method, "params": params}).encode())
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise DevToolsError(f"{method}: no answer within {timeout:g} s")
            self._sock.settimeout(remaining)
            try:
                message = json.loads(self._receive())
            except TimeoutError:
                raise DevToolsError(f"{method}: no answer within {timeout:g} s") from None
            if message.get("id") != request_id:
                continue
            if "error" in message:
                raise DevToolsError(f"{method}: {message['error'].get('message', message['error'])}")
            return message.get("result", {})

    def screenshot(self, timeout: float = 120.0) -> bytes:
        """The page as the browser drew it, PNG (a software-rendered frame can take long)."""
        return base64.b64decode(self.call("Page.captureScreenshot", timeout, format="png")["data"])

    # -- framing ---------------------------------------------------------------------------

    def _send(self, payload: bytes, opcode: int = _OPCODE_TEXT) -> None:
        mask = os.urandom(4)
        length = len(payload)
        if length < 126:
            header = struct.pack("!BB", 0x80 | opcode, 0x80 | length)
        elif length < 1 << 16:
            header = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, length)
        else:
            header = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, length)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self._sock.sendall(header + mask + masked)

    def _receive(self) -> bytes:
        """The next whole text message (continuation frames joined; pings answered)."""
        message = b""
        while True:
            first, second = self._read_exact(2)
            opcode, final = first & 0x0F, bool(first & 0x80)
            length = second & 0x7F
            if length == 126:
                (length,) = struct.unpack("!H", self._read_exact(2))
            elif length == 127:
                (length,) = struct.unpack("!Q", self._read_exact(8))
            mask = self._read_exact(4) if second & 0x80 else b""
            payload = self._read_exact(length)
            if mask:
                payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
            if opcode == _OPCODE_CLOSE:
                raise DevToolsError("the browser closed the DevTools connection")
            if opcode == _OPCODE_PING:
                self._send(payload, _OPCODE_PONG)
                continue
            if opcode == _OPCODE_PONG:
                continue
            message += payload
            if final:
                return message

    def _read_exact(self, n: int) -> bytes:
        while len(self._buffer) < n:
            chunk = self._sock.recv(max(65536, n - len(self._buffer)))
            if not chunk:
                raise DevToolsError("the browser closed the DevTools connection")
            self._buffer += chunk
        data, self._buffer = self._buffer[:n], self._buffer[n:]
        return data

    def _read_until(self, marker: bytes) -> bytes:
        while marker not in self._buffer:
            chunk = self._sock.recv(4096)
            if not chunk:
                raise DevToolsError("the browser closed the connection during the handshake")
            self._buffer += chunk
        head, _, self._buffer = self._buffer.partition(marker)
        return head
