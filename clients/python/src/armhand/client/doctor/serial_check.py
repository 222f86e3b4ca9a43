"""The serial-port part of the report: every port probed (all at once), what each one is,
and whether that agrees with the service settings."""

from __future__ import annotations

import asyncio
import itertools
import os
from typing import Any

from armhand.client.doctor.findings import Finding, Status
from armhand.client.doctor.permissions import check_port_access
from armhand.client.doctor.port_users import Holder, PortUse, scan
from armhand.client.doctor.ports import PortRequest, by_id_names
from armhand.client.doctor.probe import SSC32_BAUDS, PortIdentity, attempts_for, probe
from armhand.client.doctor.raw_port import PortError

__all__ = ["check_ports", "which_is_which"]

AREA = "serial ports"
_NAMES = {"ssc32": "SSC-32", "cr1": "CR1"}
_ROLE_DEVICE = {"arm": "cr1", "hand": "ssc32"}


def _subject(request: PortRequest) -> str:
    subject = request.path if request.real == request.path else f"{request.path} -> {request.real}"
    if request.description and request.description not in ("n/a", os.path.basename(request.real)):
        subject += f" ({request.description})"  # what the adapter calls itself: how a lab tells two apart
    return subject


def _neither() -> str:
    bauds = ", ".join(str(b) for b in SSC32_BAUDS)
    return f"nothing answered: neither VER (an SSC-32 at {bauds} 8N1) nor DSTATE (a CR1 at 9600 8E2)"


def _served_role(holder: Holder) -> str | None:
    """"arm" or "hand" for an `armhand serve arm|hand ...` process, else None."""
    words = holder.command.split()
    if words[:1] != ["armhand"]:
        return None
    return next((b for a, b in itertools.pairwise(words) if a == "serve" and b in _ROLE_DEVICE), None)


def _described(request: PortRequest, identity: PortIdentity, stable: str | None) -> str:
    if identity.device == "ssc32":
        text = f"SSC-32 at {identity.framing}, version {identity.version}"
    else:
        text = (f"CR1 controller (MELFA R-protocol) at {identity.framing}: {identity.state}; "
                "the R-protocol queries used here report no firmware version")
    if stable and stable != request.path:
        text += f"; stable name {stable}"
    return text


def _against_settings(request: PortRequest, identity: PortIdentity, pty: bool, found: dict[str, list[str]]
                      ) -> tuple[str, str]:
    """(status, sentence) of how the identification agrees with the --config roles."""
    if len(request.roles) > 1:
        return "problem", "the settings name it for both [arm] and [hand]: give each device its own port"
    role = request.roles[0]
    wanted = "cr1" if role == "arm" else "ssc32"
    if identity.device is None:
        return "problem", f"the settings' [{role}] port, but {_neither()}: check the cable, the power and its speed"
    if identity.device != wanted:
        elsewhere = [p for p in found.get(wanted, []) if p != request.path]
        fix = f"; the {_NAMES[wanted]} is on {elsewhere[0]}: swap the ports in the settings" if elsewhere else ""
        return "problem", f"the settings' [{role}] port is the {_NAMES[identity.device]}, not the {_NAMES[wanted]}{fix}"
    configured = str(request.cr1_framing) if role == "arm" else f"{request.ssc32_baud} 8N1"
    if identity.framing != configured and not pty:
        return "problem", f"it answers at {identity.framing}, the settings' [{role}] say {configured}: change them"
    return "ok", f"as the settings' [{role}] port expects"


def _details(request: PortRequest) -> dict[str, Any]:
    return {"path": request.path, "device": request.real, "sources": request.sources,
            "description": request.description, "hwid": request.hwid, "identified": None}


def _not_to_probe(request: PortRequest, use: PortUse, hidden_unknown: list[Holder]) -> Finding | None:
    """Why this port is not probed (missing, closed to this user, in use), None to go ahead."""
    subject, details = _subject(request), _details(request)
    named = not request.listed_only
    if not os.path.exists(request.path):
        return Finding(AREA, subject, "problem", f"no such port (named by {', '.join(request.sources)}): is the "
                       "adapter plugged in (ls /dev/serial/by-id)?", details)
    denied = check_port_access(request.path)
    if denied is not None:
        denied.details.update(details)
        denied.subject = subject
        return denied
    users = use.users_of(request.real)
    if users:
        roles = {_served_role(u) for u in users}
        by_server = None not in roles
        if by_server and len(roles) == 1:
            details["held_by"] = roles.pop()
        details["in_use_by"] = [str(u) for u in users]
        text = (f"in use by {', '.join(str(u) for u in users)}: not probed (a query would cut into its exchanges)"
                + ("" if by_server else "; close that program, then run the doctor again"))
        status: Status = "note" if by_server or not named else "problem"
        return Finding(AREA, subject, status, text, details)
    if hidden_unknown and not named:
        return Finding(AREA, subject, "note", "not probed: a device server runs whose ports the doctor cannot "
                       "see (see 'device servers' below); name the port with --port to probe it anyway", details)
    return None


async def _probe_one(request: PortRequest, use: PortUse, hidden_unknown: list[Holder],
                     stable: dict[str, str]) -> tuple[Finding, PortIdentity | None, bool]:
    skipped = _not_to_probe(request, use, hidden_unknown)
    if skipped is not None:
        return skipped, None, False
    subject, details = _subject(request), _details(request)
    named = not request.listed_only
    pty = request.real.startswith("/dev/pts/")
    details["pseudo_terminal"] = pty
    try:
        identity = await probe(request.path, attempts_for(request.ssc32_baud, request.cr1_framing))
    except PortError as error:
        return Finding(AREA, subject, "problem" if named else "note", str(error), details), None, False
    details.update(identified=identity.device, framing=identity.framing, version=identity.version,
                   answer=identity.answer, state=identity.state, tried=identity.tried)
    if identity.device is None:
        return Finding(AREA, subject, "problem" if named else "note", _neither(), details), identity, pty
    text = _described(request, identity, stable.get(request.real))
    if pty:
        text += " (a pseudo-terminal passes any speed, so its baud is not tested)"
    return Finding(AREA, subject, "ok", text, details), identity, pty


async def check_ports(requests: list[PortRequest], listed_how: str) -> list[Finding]:
    """A finding per port (its details say what it is: `identified`, or `held_by` the server
    of a role when in use), the listing, and the device servers the doctor cannot see into."""
    use = scan()
    hidden_unknown = use.hidden_unknown
    stable = by_id_names()
    results = await asyncio.gather(*(_probe_one(r, use, hidden_unknown, stable) for r in requests))
    found: dict[str, list[str]] = {}
    for request, (_, identity, _) in zip(requests, results, strict=True):
        if identity is not None and identity.device is not None:
            found.setdefault(identity.device, []).append(request.path)
    findings = []
    for request, (finding, identity, pty) in zip(requests, results, strict=True):
        if request.roles and identity is not None:
            status, sentence = _against_settings(request, identity, pty, found)
            if identity.device is None:  # the sentence repeats why
                finding.message = sentence
            else:
                finding.message += f"; {sentence}"
            if status == "problem":
                finding.status = "problem"
        findings.append(finding)
    findings.append(Finding(AREA, "listing", "ok", f"{len(requests)} port(s) to look at; the system's {listed_how}",
                            {"how": listed_how}))
    for holder in hidden_unknown:
        findings.append(Finding(AREA, "device servers", "note", f"{holder} may hold a port the doctor cannot see (run "
                                "it as root or as that user to see which); ports only listed were not probed"))
    return findings


def which_is_which(findings: list[Finding], connected: set[str]) -> Finding:
    """The summary line: which port is which device, from the probes, and for a port a device
    server holds, from that server (its process names the port, its state says connected)."""
    found: dict[str, list[str]] = {}
    ports = [f for f in findings if f.area == AREA and "path" in f.details]
    if not ports:
        return Finding(AREA, "which is which", "note", "no serial port listed or given (--port)")
    for finding in ports:
        device = finding.details.get("identified")
        role = finding.details.get("held_by")
        if device is None and role in connected:
            device = finding.details["identified_by_server"] = _ROLE_DEVICE[role]
            finding.status = "ok"
            finding.message = (f"{_NAMES[device]}: its {role} server ({finding.details['in_use_by'][0]}) holds it and "
                               "says connected; not probed, as a query would cut into its exchanges")
        if device is not None:
            found.setdefault(device, []).append(finding.details["path"])
    if not found:
        return Finding(AREA, "which is which", "note", "no SSC-32 and no CR1 found on any port")
    which = "; ".join(f"{_NAMES[d]} on {', '.join(paths)}" for d, paths in sorted(found.items()))
    twice = [_NAMES[d] for d, paths in found.items() if len(paths) > 1]
    return Finding(AREA, "which is which", "note" if twice else "ok",
                   which + (f" (more than one {', '.join(twice)})" if twice else ""), found)
