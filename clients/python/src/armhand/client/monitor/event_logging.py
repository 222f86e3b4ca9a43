"""Events, refusals, alarms and coordinator progress as Rerun text logs with their level.

One text log per publisher (/log/arm, /log/hand, /log/coord, /log/vision) and one for the
monitor's own remarks (/log/monitor: gaps, undecodable messages, backlog), each line at
the publisher's `t`. Runs on the logging thread; a batch of lines is one `send_columns`."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import rerun as rr

from armhand.client.monitor import entity_paths as paths
from armhand.schemas.coord import CoordState
from armhand.schemas.events import Event

RERUN_LEVELS = {"debug": "DEBUG", "info": "INFO", "warning": "WARN", "error": "ERROR"}


def event_text(event: Event) -> str:
    """One line: kind, op, the message, and the refusal code when there is one."""
    head = event.kind if event.op is None else f"{event.kind} {event.op}"
    code = event.data.get("code") if isinstance(event.data, dict) else None
    tail = f" ({code})" if code else ""
    return f"{head}: {event.message}{tail}" if event.message else f"{head}{tail}"


class EventLogger:
    def __init__(self, rec: rr.RecordingStream) -> None:
        self.rec = rec
        self._lines: dict[str, list[tuple[float, str, str]]] = defaultdict(list)
        self._last_coord: tuple | None = None

    def note(self, level: str, text: str, t: float, source: str = "monitor") -> None:
        """A line of the monitor's own (or, with `source`, in a publisher's log); sent with
        the next flush."""
        path = paths.MONITOR_LOG if source == "monitor" else paths.log_path(source)
        self._lines[path].append((t, text, RERUN_LEVELS.get(level, "INFO")))

    def add_event(self, source: str, event: Event) -> None:
        self._lines[paths.log_path(source)].append((event.t, event_text(event), RERUN_LEVELS.get(event.level, "INFO")))

    def add_coord_states(self, states: list[CoordState]) -> None:
        """A line when the sequence, its state or its step changes; the step as a plot."""
        if not states:
            return
        for state in states:
            key = (state.run, state.state, state.sequence, state.step)
            if key == self._last_coord:
                continue
            self._last_coord = key
            name = f" {state.sequence!r}" if state.sequence else ""
            remaining = f", {state.remaining_s:.1f} s left" if state.remaining_s is not None else ""
            reason = f": {state.reason}" if state.reason else ""
            level = "WARN" if state.state == "aborted" else "INFO"
            self._lines[paths.log_path("coord")].append(
                (
                    state.t,
                    f"{state.state}{name} step {state.step}/{state.steps} ({state.elapsed_s:.1f} s{remaining}){reason}",
                    level,
                )
            )
        t = np.array([s.t for s in states], dtype=np.float64)
        steps = np.array([[s.step, s.steps] for s in states], dtype=np.float64)
        self.rec.send_columns(paths.COORD_STEP, indexes=[rr.TimeColumn(paths.TIME, timestamp=t)],
                              columns=rr.Scalars.columns(scalars=steps).partition([2] * len(states)))

    def flush(self) -> None:
        for path, lines in self._lines.items():
            if not lines:
                continue
            t, text, level = zip(*lines, strict=True)
            self.rec.send_columns(path, indexes=[rr.TimeColumn(paths.TIME, timestamp=list(t))],
                                  columns=rr.TextLog.columns(text=list(text), level=list(level)))
            lines.clear()
