"""Which serial ports to probe: the system's (pyserial's list_ports), the ones given with
--port, and the ones the service settings name ([arm] port, [hand] port of --config), each
once however many names lead to it (a /tmp/ssc32 link and its /dev/pts/N are one port)."""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass, field
from typing import Any

from armhand.runtime.serial_link import LineFraming

try:  # pyserial comes with the device servers; a client-only machine lists ports from sysfs
    from serial.tools import list_ports as _list_ports  # type: ignore[import-untyped]
except ImportError:
    _list_ports = None

__all__ = ["PortRequest", "by_id_names", "gather", "system_ports"]

_BY_ID = "/dev/serial/by-id"


@dataclass
class PortRequest:
    """One port to probe, with where it was named and what the settings expect there."""

    path: str
    real: str
    sources: list[str] = field(default_factory=list)
    description: str = ""
    hwid: str = ""
    # From --config: the roles the settings give this port (one, unless they clash) and the
    # speed they expect there.
    roles: list[str] = field(default_factory=list)
    ssc32_baud: int | None = None
    cr1_framing: LineFraming | None = None

    @property
    def listed_only(self) -> bool:
        """Found by listing alone (nobody named it): a port with nothing behind it is normal."""
        return self.sources == ["listed"]


def system_ports() -> tuple[list[dict[str, str]], str]:
    """The system's serial ports (device, description, hwid) and how they were listed."""
    if _list_ports is not None:
        found = [{"device": p.device, "description": p.description or "", "hwid": p.hwid or ""}
                 for p in sorted(_list_ports.comports(), key=lambda p: p.device)]
        return found, "from pyserial's list_ports"
    found = []
    for tty in sorted(glob.glob("/sys/class/tty/*/device")):
        name = tty.split("/")[-2]
        subsystem = os.path.basename(os.path.realpath(os.path.join(tty, "subsystem")))
        if name.startswith("ttyS") and subsystem == "platform":
            continue  # the placeholder 8250 ports every kernel registers (pyserial skips them too)
        found.append({"device": f"/dev/{name}", "description": name, "hwid": subsystem})
    return found, "from /sys/class/tty (pyserial is not installed here)"


def by_id_names() -> dict[str, str]:
    """Real device -> its stable /dev/serial/by-id name (USB adapters only)."""
    names: dict[str, str] = {}
    for link in sorted(glob.glob(os.path.join(_BY_ID, "*"))):
        names.setdefault(os.path.realpath(link), link)
    return names


def gather(given: list[str], settings: dict[str, dict[str, Any]], *, listing: bool = True
           ) -> tuple[list[PortRequest], str]:
    """Every port to probe, in the order: named in the settings, given with --port, listed."""
    requests: dict[str, PortRequest] = {}

    def add(path: str, source: str) -> PortRequest:
        real = os.path.realpath(path)
        request = requests.setdefault(real, PortRequest(path, real))
        if source not in request.sources:
            request.sources.append(source)
        return request

    for role in ("arm", "hand"):
        table = settings.get(role) or {}
        if not table.get("port"):
            continue
        request = add(str(table["port"]), f"--config [{role}]")
        request.roles.append(role)
        if role == "hand":
            request.ssc32_baud = int(table.get("baud", 115200))
        else:
            request.cr1_framing = LineFraming.parse(int(table.get("baud", 9600)), str(table.get("framing", "8E2")))
    for path in given:
        add(path, "--port")
    how = "not listed (--no-list)"
    if listing:
        listed, how = system_ports()
        for entry in listed:
            request = add(entry["device"], "listed")
            request.description, request.hwid = entry["description"], entry["hwid"]
    return list(requests.values()), how
