"""When a move starts and when it has ended, from DSTATE's RUN bit (the controller answers
EXEC on acceptance, not on completion).

A move counts as running from the controller's QoK until a DSTATE asked after that QoK
shows the RUN bit clear. A move this server sent that ended on its own (no STOP, SRVOFF,
'now' pre-emption or alarm) ends where it was planned to: the CR1 completes a move to its
target, so its final joints are the plan's (`final_q`) and the move is over at that
DSTATE; the poller still reads JPOSF next (unless a queued move takes the line first),
and the state then carries the measured joints. Any other end (stopped, alarm, a move
started outside this server) waits for a JPOSF asked after that DSTATE, so that when
`wait_stop` returns (or a queued move starts) the joints in the state are where the arm
really stopped. Line serial numbers order all of this (see `line`). Events: `accepted` at
the QoK, `started` when a DSTATE first shows the move running (a move too short to be
seen running gets it just before its end), then one of `done`, `stopped` (after STOP,
SRVOFF or a 'now' pre-emption) or `error` (an alarm ended it, the link went away). A
move someone else started (pendant, another PC) shows up as `started` with no op.

The end time is only known to within a poll cycle: it lies between the last DSTATE that
showed RUN and the first that did not. The events give the midpoint, with that
half-width as `resolution_s`. The poller times a DSTATE to reach the controller just
after `predicted_end_at`, so that window is narrow when the model is right."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["MotionTracker", "RunningMove"]

Emit = Callable[..., None]


@dataclass
class RunningMove:
    op: str | None  # None: started by someone else (teaching pendant, another PC)
    description: str
    serial: int  # line serial of the answer that accepted it
    started_at: float  # when the controller had the move's line (event-loop clock)
    predicted_s: float | None = None
    final_q: np.ndarray | None = None  # where it should end (for validating a queued move)
    stop_reason: str | None = None
    seen_running: bool = False
    last_seen_running_at: float | None = None
    ended_at: float | None = None  # the first DSTATE without RUN
    end_serial: int = 0
    alarm_no: int = 0

    @property
    def predicted_end_at(self) -> float | None:
        """When the model says the controller will end it (event-loop clock)."""
        return None if self.predicted_s is None else self.started_at + self.predicted_s

    @property
    def ends_at_target(self) -> bool:
        """Ended on its own, so where it was planned to end (see the module's docstring)."""
        return (self.op is not None and self.final_q is not None and self.stop_reason is None
                and self.alarm_no == 0)


class MotionTracker:
    def __init__(self, emit: Emit) -> None:
        self._emit = emit
        self.current: RunningMove | None = None
        self.stop_generation = 0  # +1 on every STOP: queued 'wait' moves see it
        self.last_duration_s: float | None = None
        # Moves waiting (mode 'wait') to be sent once the running one ends: the poller lets
        # them have the line first when it does.
        self.queued = 0
        self._idle = asyncio.Event()
        self._idle.set()

    @property
    def moving(self) -> bool:
        return self.current is not None

    @property
    def idle(self) -> asyncio.Event:
        return self._idle

    # -- what the server did ----------------------------------------------------------------

    def accepted(self, op: str, description: str, serial: int, started_at: float,
                 predicted_s: float | None, final_q: np.ndarray | None) -> None:
        self.current = RunningMove(op, description, serial, started_at, predicted_s, final_q)
        self._idle.clear()
        predicted = "" if predicted_s is None else f": predicted {predicted_s:.2f} s"
        self._emit("accepted", f"{op} {description}{predicted}", op=op,
                   data={"predicted_s": predicted_s, "target": description,
                         # The joints the move ends at: monitors draw the target pose from it.
                         **({"final_q": [round(float(v), 6) for v in final_q]} if final_q is not None else {})})

    def stop_requested(self, reason: str, *, cancels_queued: bool = True) -> None:
        """A STOP or SRVOFF the controller accepted (`cancels_queued`: moves waiting in mode
        'wait' are dropped too), or a 'now' pre-emption (they are not)."""
        if cancels_queued:
            self.stop_generation += 1
        if self.current is not None and self.current.stop_reason is None:
            self.current.stop_reason = reason

    def link_lost(self, reason: str) -> None:
        move, self.current = self.current, None
        if move is not None:
            self._emit("error", f"the link went away during {move.op or 'a move'} ({reason}); "
                                "whether the arm finished it is unknown", level="error", op=move.op)
        self._idle.set()

    # -- what the controller said -----------------------------------------------------------

    def on_dstate(self, serial: int, evaluated_at: float, running: bool, alarm_no: int) -> np.ndarray | None:
        """Returns the joints a move that just ended at its target ended at (the model takes
        them until the next JPOSF), else None."""
        move = self.current
        if move is not None and serial <= move.serial:
            return None  # asked before the move was accepted: says nothing about it
        if running:
            if move is None:
                move = self.current = RunningMove(None, "started outside this server", serial, evaluated_at)
                self._idle.clear()
            move.last_seen_running_at = evaluated_at
            move.ended_at = None
            self._announce_start(move)
            return None
        if move is not None and move.ended_at is None:
            move.ended_at, move.end_serial, move.alarm_no = evaluated_at, serial, alarm_no
            if move.ends_at_target:
                self._finish(move)
                return move.final_q
        return None

    def on_joints(self, serial: int) -> None:
        move = self.current
        if move is not None and move.ended_at is not None and serial > move.end_serial:
            self._finish(move)

    def _announce_start(self, move: RunningMove) -> None:
        if not move.seen_running:
            move.seen_running = True
            what = (
                f"{move.op} {move.description}"
                if move.op
                else "a move started outside this server (pendant or another PC)"
            )
            self._emit("started", what, op=move.op, data={"target": move.description})

    def _finish(self, move: RunningMove) -> None:
        self._announce_start(move)
        earliest = move.last_seen_running_at if move.last_seen_running_at is not None else move.started_at
        end = (earliest + move.ended_at) / 2.0
        duration = max(0.0, end - move.started_at)
        self.last_duration_s = duration
        data = {"duration_s": round(duration, 4), "resolution_s": round((move.ended_at - earliest) / 2.0, 4),
                "predicted_s": move.predicted_s, "target": move.description}
        what = move.op or "the outside move"
        if move.alarm_no:
            self._emit("error", f"{what} ended by alarm {move.alarm_no}", level="error", op=move.op,
                       data={**data, "alarm": move.alarm_no})
        elif move.stop_reason is not None:
            self._emit("stopped", f"{what} stopped ({move.stop_reason}) after {duration:.2f} s", level="warning",
                       op=move.op, data={**data, "reason": move.stop_reason})
        else:
            self._emit("done", f"{what} done in {duration:.2f} s", op=move.op, data=data)
        self.current = None
        self._idle.set()
