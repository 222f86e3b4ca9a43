"""The newest sample on a key, kept where Zenoh delivered it: for streams read now and then.

`Node.subscribe` hands every sample to the event loop, which wakes it once per sample: for
a state published 100 times a second that a process reads only when it checks a move,
those wake-ups are most of what the process costs at rest (measured here: the arm server
following the hand's 92 states/s spent 5.3 % of a core on them through the loop, 2.9 %
kept on Zenoh's thread like this, against 0.14 % with no subscription).

The Zenoh thread only swaps one tuple (atomic under the GIL); the loop reads it whenever
it wants the newest sample and can tell by the count whether one came since."""

from __future__ import annotations

import time
from dataclasses import dataclass

__all__ = ["LatestSample", "Sample"]


@dataclass(frozen=True)
class Sample:
    payload: bytes
    received_at: float  # time.monotonic() when Zenoh delivered it
    count: int  # samples received so far on this key, this one included


class LatestSample:
    """Written by one Zenoh thread (`keep`), read anywhere (`latest`)."""

    __slots__ = ("_latest",)

    def __init__(self) -> None:
        self._latest: Sample | None = None

    def keep(self, payload: bytes) -> None:
        """Zenoh thread: never blocks, never touches the loop."""
        previous = self._latest
        self._latest = Sample(payload, time.monotonic(), 1 if previous is None else previous.count + 1)

    @property
    def latest(self) -> Sample | None:
        """The newest sample (None before the first)."""
        return self._latest
