"""Rate, intervals, gaps and age of the messages on each key, over a window of the latest
messages (as `ros2 topic hz` does), for `armhand hz`.

Intervals are between arrivals (stamped on Zenoh's thread). Gaps come from each message's
`seq` per publisher `run` (armhand.client.monitor.streams: a jump is a gap, a new run a
restart, not a gap). Age is arrival minus the message's own stamp `t`: it includes the
clock offset between the two machines."""

from __future__ import annotations

import itertools
import math
import statistics
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import msgspec

from armhand.client.monitor.streams import KeyStats


class _Stamp(msgspec.Struct):
    """The part of any publication's stamp hz reads; other fields are ignored."""

    seq: int | None = None
    run: str = ""
    t: float | None = None


_STAMP = msgspec.msgpack.Decoder(_Stamp)


def stamp_of(payload: bytes) -> _Stamp | None:
    """The message's stamp, or None when the payload is no map with a usable one."""
    try:
        return _STAMP.decode(payload)
    except (msgspec.DecodeError, msgspec.ValidationError):
        return None


@dataclass
class KeyRate:
    window: int
    messages: int = 0
    stamped: int = 0  # messages that carried a seq
    seqs: KeyStats = field(default_factory=KeyStats)
    _arrivals: deque[float] = field(init=False)
    _ages: deque[float] = field(init=False)

    def __post_init__(self) -> None:
        self._arrivals = deque(maxlen=self.window + 1)  # window intervals need one arrival more
        self._ages = deque(maxlen=self.window)

    def add(self, monotonic: float, wall: float, payload: bytes) -> None:
        self.messages += 1
        self._arrivals.append(monotonic)
        stamp = stamp_of(payload)
        if stamp is None:
            return
        if stamp.seq is not None:
            self.stamped += 1
            self.seqs.observe_seq(stamp.run, stamp.seq)
        if stamp.t is not None and math.isfinite(stamp.t) and stamp.t > 0:
            self._ages.append(wall - stamp.t)

    def report(self) -> dict[str, Any]:
        """The figures over the window; None where there is nothing to tell yet."""
        times = list(self._arrivals)
        intervals = [b - a for a, b in itertools.pairwise(times)]
        mean = statistics.fmean(intervals) if intervals else None
        ages = list(self._ages)
        return {
            "messages": self.messages,
            "rate_hz": 1.0 / mean if mean else None,
            "min_s": min(intervals) if intervals else None,
            "max_s": max(intervals) if intervals else None,
            "std_dev_s": statistics.pstdev(intervals) if intervals else None,
            "window": len(intervals),
            "gaps": self.seqs.gaps if self.stamped else None,
            "missing": self.seqs.missing if self.stamped else None,
            "out_of_order": self.seqs.out_of_order if self.stamped else None,
            "restarts": max(0, len(self.seqs.runs) - 1) if self.stamped else None,
            "age_s": statistics.fmean(ages) if ages else None,
            "age_max_s": max(ages) if ages else None,
        }


class Rates:
    """One KeyRate per key seen."""

    def __init__(self, window: int) -> None:
        self.window = window
        self.keys: dict[str, KeyRate] = {}

    def add(self, key: str, monotonic: float, wall: float, payload: bytes) -> None:
        rate = self.keys.get(key)
        if rate is None:
            rate = self.keys[key] = KeyRate(self.window)
        rate.add(monotonic, wall, payload)

    @property
    def messages(self) -> int:
        return sum(rate.messages for rate in self.keys.values())

    def reports(self) -> list[dict[str, Any]]:
        return [{"key": key, **rate.report()} for key, rate in sorted(self.keys.items())]


def _s(value: float | None, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}f} s"


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e3:.1f} ms"


def report_line(report: dict[str, Any]) -> str:
    """One key's figures on one line, for a terminal."""
    rate = "-" if report["rate_hz"] is None else f"{report['rate_hz']:.2f} Hz"
    gaps = ("gaps - (no seq)" if report["gaps"] is None
            else f"gaps {report['gaps']} (missing {report['missing']}, reordered {report['out_of_order']}, "
                 f"restarts {report['restarts']})")
    age = "" if report["age_s"] is None else f"  age {_ms(report['age_s'])} (max {_ms(report['age_max_s'])})"
    return (f"{report['key']}  rate {rate}  min {_s(report['min_s'])}  max {_s(report['max_s'])}  "
            f"std dev {_s(report['std_dev_s'], 5)}  window {report['window']}  {gaps}{age}")
