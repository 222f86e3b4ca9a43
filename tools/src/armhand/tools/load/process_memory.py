"""Resident memory of processes over time, from /proc/<pid>/status (Linux; no psutil)."""

from __future__ import annotations

import asyncio
import statistics
import time


def rss_kib(pid: int) -> int | None:
    """VmRSS in KiB, or None once the process is gone."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except (OSError, ValueError):
        pass
    return None


class MemorySampler:
    """Samples every process's RSS at a fixed interval over a window."""

    def __init__(self, pids: dict[str, int], interval_s: float = 0.5) -> None:
        self.pids = pids
        self.interval_s = interval_s
        self.samples: list[tuple[float, dict[str, int | None]]] = []

    def sample(self) -> None:
        self.samples.append((time.monotonic(), {name: rss_kib(pid) for name, pid in self.pids.items()}))

    async def run(self, until: float) -> None:
        """Sample until the monotonic time `until`, the last sample at it: what happens
        after the window (clients closing their sessions) is not the run's."""
        while True:
            self.sample()
            left = until - time.monotonic()
            if left <= 0:
                return
            await asyncio.sleep(min(self.interval_s, left))

    def summary(self) -> list[dict]:
        """Per process: RSS at the start, the middle and the end of the sampled window, and
        the growth over its second half. Each point is the median of the samples within
        5 % of the window around it, so one transient allocation does not decide it."""
        if not self.samples:
            return []
        t0, t1 = self.samples[0][0], self.samples[-1][0]
        span = max(t1 - t0, 1e-9)

        def around(name: str, where: float) -> float | None:
            values = [s[name] for t, s in self.samples if abs((t - t0) / span - where) <= 0.05 and s[name] is not None]
            return statistics.median(values) if values else None

        rows = []
        for name, pid in self.pids.items():
            start, middle, end = around(name, 0.0), around(name, 0.5), around(name, 1.0)
            growth = end - middle if end is not None and middle is not None else None
            rows.append({"process": name, "pid": pid, "start_kib": start, "middle_kib": middle, "end_kib": end,
                         "growth_second_half_kib": growth,
                         "growth_second_half_pct": 100.0 * growth / middle if growth is not None and middle else None,
                         "samples": len(self.samples)})  # fmt: skip
        return rows
