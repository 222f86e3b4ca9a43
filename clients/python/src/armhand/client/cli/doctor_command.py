"""`armhand doctor`: what a lab checks first. Which serial port is the SSC-32 and which the
CR1 (with versions), whether the Zenoh path to the router works, which services are alive
and what their states say, whether the hosts' clocks agree well enough for synchronised
starts, and whether the keys and ports have the permissions they need."""

from __future__ import annotations

import argparse
import asyncio
import getpass
import os
import socket
import tomllib
from pathlib import Path
from typing import Any

import zenoh

from armhand.client.doctor.clocks import clock_findings
from armhand.client.doctor.findings import Report
from armhand.client.doctor.network import SERVICES, check_network
from armhand.client.doctor.permissions import check_zenoh_files
from armhand.client.doctor.ports import gather
from armhand.client.doctor.serial_check import check_ports, which_is_which
from armhand.runtime import Node, logs
from armhand.runtime.file_arguments import is_stdin
from armhand.runtime.zenoh_config import CONFIG_ENV, config_from_args, keys_from_args, settings_from_args

HELP = "find the SSC-32 and CR1 ports; check Zenoh, services, clocks, permissions"
DESCRIPTION = """Check what the cell needs, and say what is wrong and how to fix it.

Serial ports: every port the system lists (pyserial's list_ports), the ones given with
--port, and the [arm] / [hand] ports of --config are probed for an SSC-32 (VER at 115200,
then 38400, 9600 and 2400 8N1) and a CR1 (the read-only R-protocol query DSTATE at 9600
8E2), and the report says which is which, with the SSC-32's version and the CR1's state.
Only those queries are written; at a wrong speed a device sees garbage, which neither acts
on. Each port's settings are restored afterwards. A port another program has open (a device
server, a terminal program) is not probed, as a query would cut into its exchanges; the
doctor sees only the processes of its own user (all of them as root), so when a device
server of another user runs, it probes only the ports named with --port or --config.

Network (skipped with --serial-only): the Zenoh session reaches a router (or peers), the
services of --expect are alive (P/alive/*), their states say connected and no fault, and
the clocks of the hosts that publish a state agree: the arm's and the hand's host within
2 ms (synchronised starts add their offset to the start skew), the coordinator's within
50 ms of them. Offsets come from the publication stamps.

Files: the keys and password files the Zenoh config names are the user's own and mode 0600,
certificates not writable by others; the serial ports are readable and writable.

  armhand doctor                                    everything, on this PC
  armhand doctor --serial-only --port /tmp/cr1 --port /tmp/ssc32 --no-list
  armhand doctor --config /etc/armhand/services.toml --zenoh-config /etc/armhand/zenoh-arm.json5

Exit status 0 when nothing is wrong, 1 when the report has a problem, 2 bad arguments.
--json prints the same report as JSON."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", action="append", default=[], metavar="PATH",
                        help="also probe this port, e.g. /dev/ttyUSB0 or a simulator's --link (repeatable)")
    parser.add_argument("--no-list", action="store_true",
                        help="probe only the ports of --port and --config, not every port the system lists")
    parser.add_argument("--serial-only", action="store_true",
                        help="serial ports and file permissions only: no Zenoh, services or clocks")
    parser.add_argument("--expect", default=",".join(SERVICES), metavar="SERVICES",
                        help="services that must be alive, comma-separated (default %(default)s; '' for none)")
    parser.add_argument("--timeout", type=float, default=3.0,
                        help="seconds to wait for the services' states (default %(default)s)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")


def run(args: argparse.Namespace) -> int:
    logs.configure(args.log_level)
    report = asyncio.run(diagnose(args))
    if args.json:
        print(report.to_json())
    else:
        print(f"armhand doctor on {socket.gethostname()} as {getpass.getuser()}\n")
        print(report.to_text())
    return report.exit_code()


def _settings(args: argparse.Namespace, report: Report) -> dict[str, dict[str, Any]]:
    try:
        return {role: settings_from_args(args, role) for role in ("arm", "hand")}
    except (OSError, tomllib.TOMLDecodeError, ValueError) as error:
        report.add("files", str(args.config), "problem", f"the service settings (--config) do not load: {error}")
        return {}


async def _network(args: argparse.Namespace, report: Report) -> set[str]:
    """The network checks; returns the device services whose state says connected."""
    expect = tuple(s.strip() for s in args.expect.split(",") if s.strip())
    try:
        config = config_from_args(args)
    except (zenoh.ZError, OSError, ValueError) as error:
        report.add("zenoh", "config", "problem", f"the Zenoh config does not load: {error}")
        return set()
    try:
        node = await Node.open(config, keys_from_args(args), "doctor")
    except zenoh.ZError as error:
        reason = str(error).split("  at ", 1)[0]  # Zenoh appends the Rust source location
        report.add("zenoh", "session", "problem", f"cannot open a Zenoh session: {reason} (in client mode a router "
                   "must answer at --connect; is it running, and is this the right endpoint?)")
        return set()
    try:
        findings, stamps, connected = await check_network(node, config, expect=expect, timeout=args.timeout)
        report.extend(findings)
        report.extend(clock_findings(stamps))
        return connected
    finally:
        node.close()


async def diagnose(args: argparse.Namespace) -> Report:
    report = Report()
    requests, listed_how = gather(args.port, _settings(args, report), listing=not args.no_list)
    serial = asyncio.create_task(check_ports(requests, listed_how))
    connected: set[str] = set()
    try:
        if not args.serial_only:
            connected = await _network(args, report)
    finally:
        port_findings = await serial
    report.extend(port_findings)
    report.add_finding(which_is_which(port_findings, connected))
    report.extend(check_zenoh_files(_zenoh_file(args)))
    return report


def _zenoh_file(args: argparse.Namespace) -> Path | None:
    """The Zenoh config file the session used (--zenoh-config, else env ZENOH_CONFIG); None for
    standard input, which has no permissions to check."""
    if is_stdin(args.zenoh_config):
        return None
    if args.zenoh_config:
        return Path(args.zenoh_config)
    named = os.environ.get(CONFIG_ENV)
    return Path(named) if named else None
