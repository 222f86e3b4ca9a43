"""A one-line terminal progress bar for a running sequence (CoordState messages)."""

from __future__ import annotations

import sys
from typing import Any, TextIO


class ProgressLine:
    def __init__(self, stream: TextIO = sys.stdout, width: int = 30) -> None:
        self.stream = stream
        self.width = width
        self.tty = stream.isatty()
        self._last: tuple | None = None

    def update(self, state: dict[str, Any]) -> None:
        steps = max(1, state.get("steps") or 1)
        step = state.get("step") or 0
        done = state.get("state") == "done"
        fraction = 1.0 if done else max(0.0, (step - 1) / steps)
        filled = round(fraction * self.width)
        bar = "#" * filled + "-" * (self.width - filled)
        remaining = state.get("remaining_s")
        tail = f"{state.get('elapsed_s', 0.0):6.1f} s" + (
            f", ~{remaining:.1f} s left" if remaining and not done else ""
        )
        line = f"[{bar}] step {step}/{steps} {state.get('state')} {tail}"
        if self.tty:
            self.stream.write("\r" + line.ljust(78))
            self.stream.flush()
        elif (step, state.get("state")) != self._last:
            self.stream.write(line + "\n")  # not a terminal (a log, CI): one line per step and state
            self.stream.flush()
        self._last = (step, state.get("state"))

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
