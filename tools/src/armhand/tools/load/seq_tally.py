"""Accounting of one publisher's stream by its stamps (`seq` +1 per message,
`run` per process): what arrived, what is missing, how old it was on arrival."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class SeqTally:
    received: int = 0
    published: int = 0  # seq span seen, summed over the publisher's runs
    gaps: int = 0  # places where seq jumped forward
    missing: int = 0  # messages inside those jumps
    out_of_order: int = 0  # seq not above the last one (duplicate or reordered)
    restarts: int = 0  # a new `run`: the publisher's process restarted
    first_t: float | None = None
    last_t: float | None = None
    ages_s: list[float] = field(default_factory=list)
    _run: str | None = None
    _last_seq: int | None = None

    def see(self, seq: int, run: str, t: float, received_at: float) -> None:
        self.received += 1
        self.ages_s.append(received_at - t)
        if self.first_t is None:
            self.first_t = t
        self.last_t = t
        if run != self._run:
            if self._run is not None:
                self.restarts += 1
            self._run, self._last_seq = run, seq
            self.published += 1
            return
        assert self._last_seq is not None
        if seq <= self._last_seq:
            self.out_of_order += 1
            return
        if seq > self._last_seq + 1:
            self.gaps += 1
            self.missing += seq - self._last_seq - 1
        self.published += seq - self._last_seq
        self._last_seq = seq

    def summary(self) -> dict:
        ages = sorted(self.ages_s)

        def age_ms(q: float) -> float | None:
            return ages[min(len(ages) - 1, int(q * len(ages)))] * 1e3 if ages else None

        span = (self.last_t - self.first_t) if self.first_t is not None and self.last_t is not None else 0.0
        return {
            "received": self.received, "published": self.published, "gaps": self.gaps, "missing": self.missing,
            "out_of_order": self.out_of_order, "restarts": self.restarts, "span_s": span,
            "age_p50_ms": age_ms(0.50), "age_p99_ms": age_ms(0.99), "age_max_ms": ages[-1] * 1e3 if ages else None,
        }  # fmt: skip
