"""The lab's topology drawn from deploy/roster.toml: the router in the middle, each machine
with the identities that run on it and what they serve, command or publish, and the people
who command the cell from their own computers."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from armhand.tools.pictures.svg import MUTED, Drawing

MACHINE_FILL = "#eef4fb"
MACHINE_EDGE = "#4a78a8"
ROUTER_FILL = "#fdf1e2"
ROUTER_EDGE = "#c07a2c"
PERSON_FILL = "#eef7ee"
PERSON_EDGE = "#4c8a4c"


@dataclass
class Machine:
    name: str
    roles: list[str] = field(default_factory=list)  # one line per identity


def machines_of(roster: dict) -> list[Machine]:
    """Machines in the roster's order, each with a line per identity running on it."""
    machines: dict[str, Machine] = {}
    for name, identity in roster.get("identities", {}).items():
        host = identity.get("host", name)
        does = [f"serves {', '.join(identity['serves'])}"] if identity.get("serves") else []
        if identity.get("commands"):
            does.append("commands")
        if identity.get("publishes"):
            does.append(f"publishes {', '.join(identity['publishes'])}")
        machines.setdefault(host, Machine(host)).roles.append(f"{name}: {'; '.join(does) or 'reads'}")
    return list(machines.values())


def topology_svg(roster: dict) -> str:
    machines = machines_of(roster)
    people = list(roster.get("people", {}))
    router = roster.get("router", {})
    box_w, gap, line_h = 260, 24, 20
    width = max(len(machines) * (box_w + gap) + gap, 900)
    box_h = 46 + line_h * max(len(m.roles) for m in machines)
    height = 170 + box_h + 50
    d = Drawing(width, height)
    d.text(width / 2, 30, f"the lab: key prefix {roster.get('prefix', 'armhand')!r}, from deploy/roster.toml", size=17,
           anchor="middle", bold=True)  # fmt: skip
    router_w, router_x, router_y = 340, width / 2 - 170, 56
    machines_y = 170
    left = (width - len(machines) * (box_w + gap) + gap) / 2
    # People's computers on the router's row, beside it (half to the left, half to the right):
    # their dashed lines then cross no machine.
    person_w, person_h = 180, 52
    people_y = router_y + (62 - person_h) / 2
    people_x = []
    for i in range(len(people)):
        k = i // 2
        people_x.append(router_x - (k + 1) * (person_w + 2 * gap) if i % 2 == 0
                        else router_x + router_w + 2 * gap + k * (person_w + 2 * gap))
    # Lines first, so the boxes cover them.
    for i in range(len(machines)):
        d.line(left + i * (box_w + gap) + box_w / 2, machines_y, width / 2, router_y + 62)
    for x in people_x:
        d.line(x + person_w / 2, people_y + person_h / 2, width / 2, router_y + 31, dash="6 5")
    for i, machine in enumerate(machines):
        x = left + i * (box_w + gap)
        d.rect(x, machines_y, box_w, box_h, fill=MACHINE_FILL, stroke=MACHINE_EDGE, radius=8)
        d.text(x + 12, machines_y + 24, machine.name, size=16, bold=True)
        for j, role in enumerate(machine.roles):
            d.text(x + 12, machines_y + 48 + j * line_h, role, size=12.5)
    d.rect(router_x, router_y, router_w, 62, fill=ROUTER_FILL, stroke=ROUTER_EDGE, radius=8)
    d.text(width / 2, router_y + 25, f"Zenoh router  {', '.join(router.get('names', [router.get('name', '')]))}",
           size=16, anchor="middle", bold=True)  # fmt: skip
    d.text(width / 2, router_y + 46, f"mTLS :{router.get('tls_port', '?')}  ·  TCP :{router.get('tcp_port', '?')}  ·  "
           "access control per identity", size=12.5, anchor="middle", fill=MUTED)  # fmt: skip
    for person, x in zip(people, people_x, strict=True):
        d.rect(x, people_y, person_w, person_h, fill=PERSON_FILL, stroke=PERSON_EDGE, radius=8)
        d.text(x + person_w / 2, people_y + 22, person, size=15, anchor="middle", bold=True)
        about = roster["people"][person].get("about", "")
        d.text(x + person_w / 2, people_y + 40, f"{about}, own certificate", size=12, anchor="middle", fill=MUTED)
    d.text(width / 2, height - 14, "solid: machines of the cell  ·  dashed: people's computers (clients)", size=12,
           anchor="middle", fill=MUTED)  # fmt: skip
    return d.svg()


def read_roster(path: Path) -> dict:
    return tomllib.loads(path.read_text())
