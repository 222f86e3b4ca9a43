"""What arrived on each key: message counts, publisher runs, and gaps found from `seq`.

Every publication carries `run` (the publisher process's random id) and `seq` (+1 per
message of that publisher), so a missing number is a lost message, a smaller one a
duplicate or reordering, and a new `run` a restart (its seq starts again at 1, no gap)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class KeyStats:
    messages: int = 0
    bytes: int = 0
    undecodable: int = 0
    missing: int = 0  # seq numbers never seen
    gaps: int = 0  # places where seq jumped
    out_of_order: int = 0  # seq not above the last one of the same run
    dropped: int = 0  # dropped on purpose by the monitor (images only: drop-oldest)
    runs: list[str] = field(default_factory=list)
    first_seq: int | None = None
    last_seq: dict[str, int] = field(default_factory=dict)

    def observe_seq(self, run: str, seq: int) -> int:
        """Record one message's stamp; returns how many seq numbers went missing before it."""
        last = self.last_seq.get(run)
        if last is None:
            self.runs.append(run)
            self.last_seq[run] = seq
            if self.first_seq is None:
                self.first_seq = seq
            return 0
        if seq <= last:
            self.out_of_order += 1
            return 0
        self.last_seq[run] = seq
        missing = seq - last - 1
        if missing:
            self.gaps += 1
            self.missing += missing
        return missing


class StreamStats:
    """Counts per key. Written by the logging thread only; read once it has stopped."""

    def __init__(self) -> None:
        self.keys: dict[str, KeyStats] = {}

    def of(self, key: str) -> KeyStats:
        stats = self.keys.get(key)
        if stats is None:
            stats = self.keys[key] = KeyStats()
        return stats

    @property
    def total_messages(self) -> int:
        return sum(s.messages for s in self.keys.values())

    @property
    def total_missing(self) -> int:
        return sum(s.missing for s in self.keys.values())

    def as_rows(self) -> list[dict]:
        return [
            {"key": key, "messages": s.messages, "bytes": s.bytes, "runs": len(s.runs), "gaps": s.gaps,
             "missing": s.missing, "out_of_order": s.out_of_order, "undecodable": s.undecodable, "dropped": s.dropped}
            for key, s in sorted(self.keys.items())
        ]  # fmt: skip

    def table(self) -> str:
        rows = self.as_rows()
        if not rows:
            return "no messages"
        width = max(len("key"), *(len(r["key"]) for r in rows))
        head = (
            f"{'key':<{width}}  {'messages':>8}  {'runs':>4}  {'gaps':>4}  {'missing':>7}  {'reordered':>9}  "
            f"{'bad':>4}  {'dropped':>7}"
        )
        lines = [head]
        for r in rows:
            lines.append(f"{r['key']:<{width}}  {r['messages']:>8}  {r['runs']:>4}  {r['gaps']:>4}  {r['missing']:>7}  "
                         f"{r['out_of_order']:>9}  {r['undecodable']:>4}  {r['dropped']:>7}")
        return "\n".join(lines)
