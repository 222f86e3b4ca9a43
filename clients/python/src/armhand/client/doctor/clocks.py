"""Clock offsets between the hosts that publish a state, from the publication stamps.

Every publication carries `t`, the publisher's UNIX time when it sent it. Arriving here at
our time r, `r - t` is the one-way delay minus the publisher's offset; its smallest value
over many messages is the least delay minus the offset, so `-(min(r - t))` is the offset
less the least one-way delay (tens of µs on loopback, well under 1 ms on a lab LAN).
Between two publishers that bias mostly cancels.

Why it matters: a synchronised step gives the arm and the hand server the same `start_at`,
and each starts its device at that moment by its own clock, so whatever their clocks
disagree by adds straight to the start skew (goal 5 ms; 2.4 ms p99 on one machine). The
coordinator picks `start_at` 0.35 s ahead by its clock, and a server refuses one more than
20 ms in its past."""

from __future__ import annotations

from dataclasses import dataclass, field

from armhand.client.doctor.findings import Finding, Status

__all__ = ["COORD_TOLERANCE_S", "DEVICE_TOLERANCE_S", "Stamps", "clock_findings"]

AREA = "clocks"
# Between the arm's and the hand's host: 2 ms of offset leaves room in the 5 ms start-skew goal
# for the skew the servers measure with one clock.
DEVICE_TOLERANCE_S = 0.002
# Between the coordinator (or this machine) and a device host: NTP on a LAN holds a few ms;
# beyond 50 ms time sync is not running, and a synchronised start is late on one side.
COORD_TOLERANCE_S = 0.05
_NAMES = {"arm": "arm server", "hand": "hand server", "coord": "coordinator"}


@dataclass
class Stamps:
    """Arrival time minus publication stamp, per publisher, and the publishers' run ids."""

    delays: dict[str, list[float]] = field(default_factory=dict)
    runs: dict[str, set[str]] = field(default_factory=dict)

    def add(self, service: str, run: str, arrived: float, stamp: float) -> None:
        self.delays.setdefault(service, []).append(arrived - stamp)
        self.runs.setdefault(service, set()).add(run)

    def count(self, service: str) -> int:
        return len(self.delays.get(service, []))

    def offset_s(self, service: str) -> float | None:
        """The publisher's clock minus ours (seconds), None without a message."""
        delays = self.delays.get(service)
        return -min(delays) if delays else None


def _ms(seconds: float) -> str:
    return f"{seconds * 1000:+.1f} ms"


def clock_findings(stamps: Stamps) -> list[Finding]:
    findings = []
    offsets = {s: o for s in ("arm", "hand", "coord") if (o := stamps.offset_s(s)) is not None}
    if not offsets:
        return [Finding(AREA, "offsets", "note", "no state arrived, so no clock to compare")]
    for service, offset in offsets.items():
        n = stamps.count(service)
        text = f"{_ms(offset)}: its clock minus this machine's, from {n} stamps (reads low by the one-way delay)"
        status: Status = "ok"
        if abs(offset) > COORD_TOLERANCE_S:
            status = "note"
            text += (f"; beyond {COORD_TOLERANCE_S * 1000:.0f} ms: a start_at sent from this machine lands that "
                     "far off on it (run NTP, e.g. chrony, on both)")
        findings.append(Finding(AREA, _NAMES[service], status, text,
                                {"offset_ms": round(offset * 1000, 3), "stamps": n}))
    if "arm" in offsets and "hand" in offsets:
        apart = offsets["arm"] - offsets["hand"]
        ok = abs(apart) <= DEVICE_TOLERANCE_S
        text = (f"the arm's and the hand's host differ by {abs(apart) * 1000:.1f} ms (tolerance "
                f"{DEVICE_TOLERANCE_S * 1000:.0f} ms: synchronised starts add this to their 5 ms start-skew goal)")
        if not ok:
            text += "; synchronise both PCs' clocks (chrony against the same server, or PTP)"
        findings.append(Finding(AREA, "arm vs hand", "ok" if ok else "problem", text,
                                {"offset_ms": round(apart * 1000, 3), "tolerance_ms": DEVICE_TOLERANCE_S * 1000}))
    for device in ("arm", "hand"):
        if "coord" in offsets and device in offsets:
            apart = offsets["coord"] - offsets[device]
            ok = abs(apart) <= COORD_TOLERANCE_S
            text = (f"the coordinator's and the {device}'s host differ by {abs(apart) * 1000:.1f} ms (tolerance "
                    f"{COORD_TOLERANCE_S * 1000:.0f} ms: it starts synchronised steps 0.35 s ahead by its clock)")
            if not ok:
                text += "; synchronise the PCs' clocks (chrony against the same server)"
            findings.append(Finding(AREA, f"coordinator vs {device}", "ok" if ok else "problem", text,
                                    {"offset_ms": round(apart * 1000, 3),
                                     "tolerance_ms": COORD_TOLERANCE_S * 1000}))
    return findings
