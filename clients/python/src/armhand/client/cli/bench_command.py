"""`armhand bench`: the benchmarks, as tables (or JSON with --json).

Each part lives with the code it measures and is imported only when asked for, so a
machine without (say) the arm service can still run the others."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
from collections.abc import Callable

HELP = "benchmarks (kin, arm, hand, coord, monitor)"
DESCRIPTION = """Run benchmarks on this machine and print their tables.

  kin   FK/IK throughput at N = 1, 100, 10,000 (with py-opw-kinematics as a peer when
        installed) and the kinematics service's round trip next to a raw Zenoh echo
  arm   arm server: state rate against the link's maximum, command latency
  hand  hand server: command latency, wire time of a 16-servo move, state rate
  coord start and end skew of synchronised arm+hand steps, as the simulators saw them
  monitor  the Rerun monitor's CPU cost at the devices' full state rates

Speed claims in the README come from these tables, with the machine they ran on."""

# part -> [(title, module, run function, format function)]
PARTS: dict[str, list[tuple[str, str, str, str]]] = {
    "kin": [
        ("kinematics throughput", "armhand.kinematics.bench", "run_kinematics_bench", "format_rows"),
        ("kinematics service round trip", "armhand.kinematics.service_bench", "run_service_bench", "format_rows"),
    ],
    "arm": [("arm server", "armhand.arm.bench", "run_arm_bench", "format_rows")],
    "hand": [("hand server", "armhand.hand.bench", "run_hand_bench", "format_rows")],
    "coord": [("coordinator sync skew", "armhand.coordinator.bench", "run_coord_bench", "format_rows")],
    "monitor": [("monitor cost", "armhand.client.monitor.bench", "run_monitor_bench", "format_rows")],
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("parts", nargs="*", metavar="PART", help=f"what to measure: {', '.join(PARTS)} (default: all)")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of tables")


def _load(module: str, name: str) -> Callable | None:
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return None


def describe_machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            model = next((line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name")), model)
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()} {platform.release()}"


def run(args: argparse.Namespace) -> int:
    unknown = [p for p in args.parts if p not in PARTS]
    if unknown:
        print(f"armhand bench: unknown part {', '.join(unknown)}; choose from {', '.join(PARTS)}", file=sys.stderr)
        return 2
    machine = describe_machine()
    report: dict = {"machine": machine, "results": {}}
    if not args.json:
        print(f"machine: {machine}\n")
    code = 0
    for part in args.parts or list(PARTS):
        for title, module, run_name, format_name in PARTS[part]:
            measure, fmt = _load(module, run_name), _load(module, format_name)
            if measure is None or fmt is None:
                note = f"{title}: not available here (module {module} is not built or not installed)"
                report["results"][title] = {"skipped": note}
                if not args.json:
                    print(note + "\n")
                continue
            if not args.json:
                print(f"== {title}", flush=True)
            try:
                rows = measure()
            except Exception as error:  # one broken part must not hide the others
                code = 1
                report["results"][title] = {"error": f"{type(error).__name__}: {error}"}
                if not args.json:
                    print(f"failed: {type(error).__name__}: {error}\n")
                continue
            report["results"][title] = rows
            if not args.json:
                print(fmt(rows) + "\n", flush=True)
    if args.json:
        print(json.dumps(report, indent=2))
    return code
