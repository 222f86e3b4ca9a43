"""What the doctor found: one Finding a line of the report, grouped by area, as text or JSON.

A finding is `ok`, a `note` (worth knowing, nothing to fix: a built-in port with nothing
behind it) or a `problem` (something to fix before the cell can run); the exit code is 1
when there is any problem."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

Status = Literal["ok", "note", "problem"]

# The order the report prints the areas in: the order a lab brings a cell up.
AREAS = ("serial ports", "zenoh", "services", "clocks", "files")


@dataclass
class Finding:
    area: str
    subject: str
    status: Status
    message: str
    details: dict[str, Any] = field(default_factory=dict)


@dataclass
class Report:
    findings: list[Finding] = field(default_factory=list)

    def add(self, area: str, subject: str, status: Status, message: str, **details: Any) -> Finding:
        finding = Finding(area, subject, status, message, details)
        self.findings.append(finding)
        return finding

    def add_finding(self, finding: Finding) -> None:
        self.findings.append(finding)

    def extend(self, findings: list[Finding]) -> None:
        self.findings.extend(findings)

    @property
    def problems(self) -> list[Finding]:
        return [f for f in self.findings if f.status == "problem"]

    @property
    def ok(self) -> bool:
        return not self.problems

    def exit_code(self) -> int:
        return 0 if self.ok else 1

    def to_json(self) -> str:
        return json.dumps({
            "ok": self.ok,
            "problems": len(self.problems),
            "notes": sum(f.status == "note" for f in self.findings),
            "findings": [asdict(f) for f in self._ordered()],
        }, indent=2, default=str)  # fmt: skip

    def to_text(self) -> str:
        lines: list[str] = []
        for area in [*AREAS, *sorted({f.area for f in self.findings} - set(AREAS))]:
            chosen = [f for f in self._ordered() if f.area == area]
            if not chosen:
                continue
            lines.append(area)
            for finding in chosen:
                head = f"  {finding.status:<8} {finding.subject}: "
                body = finding.message.splitlines() or [""]
                lines.append(head + body[0])
                lines.extend(" " * len(head) + more for more in body[1:])
            lines.append("")
        problems, notes = len(self.problems), sum(f.status == "note" for f in self.findings)
        lines.append("all good" if not problems and not notes else
                     f"{_count(problems, 'problem')}, {_count(notes, 'note')}"
                     + (" (exit 1)" if problems else ""))
        return "\n".join(lines)

    def _ordered(self) -> list[Finding]:
        rank = {area: i for i, area in enumerate(AREAS)}
        return sorted(self.findings, key=lambda f: rank.get(f.area, len(AREAS)))


def _count(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")
