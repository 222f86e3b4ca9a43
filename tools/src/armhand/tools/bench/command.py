"""`armhand bench`: the benchmarks, as tables (or JSON with --json).

Each part is its own module of armhand.tools.bench, imported only when asked for, so one
part that fails to import does not hide the others."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
import time
from collections.abc import Callable

from armhand.runtime import exit_codes

HELP = "benchmarks (kin, arm, hand, stop, coord, monitor, start, rest, load)"
DESCRIPTION = """Run benchmarks on this machine and print their tables.

  kin   FK/IK throughput at N = 1, 100, 10,000, with the peers that are installed
        (py-opw-kinematics, EAIK, roboticstoolbox-python: `uv sync --extra bench`, or
        armhand-tools[peers]) on the same
        arm and targets, after checking they model the same arm, and the ratios; and the
        kinematics service's round trip next to a raw Zenoh echo (the transport's floor)
  arm   arm server: state rate against the link's maximum, command latency
  hand  hand server: state rate against the link, a move handed to the port and onto the
        line next to a Zenoh echo, the lead a synchronised start needs, CPU at rest of the
        server and the SSC-32 simulator
  stop  a STOP's request to its bytes on the line while a moving device is polled (arm,
        hand), and the coordinator's abort to both STOPs on the wires (a STOP sent to it,
        a CR1 alarm)
  coord start and end skew of synchronised arm+hand steps, as the simulators saw them; the
        pick-and-place's time per step, predicted against measured and against what the
        simulators did
  monitor  the Rerun monitor's CPU cost at the devices' full state rates
  start each process's CPU to alive and to its kernels loaded; `armhand up --sim` to every
        service alive and both devices connected, `armhand demo` whole, warm and on an empty
        kernel cache
  rest  CPU of every process of `armhand up --sim` over 10 s at rest, with the state rates
  load  the cell on simulators (every service its own process) with N subscriber processes
        and M commanding clients: state delivery, event seq gaps, command latency, RSS of
        every process (60 s when asked for alone, 10 s within the whole report)

Speed claims in the README come from these tables, with the machine they ran on.

Exit status: 0 every part measured, 1 a part failed (the others still run), 2 an unknown part."""

# part -> [(title, module, run function, format function)]
PARTS: dict[str, list[tuple[str, str, str, str]]] = {
    "kin": [
        ("kinematics throughput", "armhand.tools.bench.kinematics", "run_kinematics_bench", "format_rows"),
        ("kinematics service round trip", "armhand.tools.bench.kin_service", "run_service_bench", "format_rows"),
        ("envelope check", "armhand.tools.bench.kinematics", "run_envelope_bench", "format_envelope_rows"),
    ],
    "arm": [("arm server", "armhand.tools.bench.arm", "run_arm_bench", "format_rows")],
    "hand": [("hand server", "armhand.tools.bench.hand", "run_hand_bench", "format_rows")],
    "stop": [
        ("STOP request to STOP bytes", "armhand.tools.bench.stop", "run_stop_bench", "format_rows"),
        ("coordinator abort to both STOPs", "armhand.tools.bench.stop_abort", "run_abort_bench", "format_rows"),
    ],
    "coord": [
        ("coordinator sync skew", "armhand.tools.bench.coord", "run_coord_bench", "format_rows"),
        ("coordinator sequence timing", "armhand.tools.bench.coord", "run_sequence_bench", "format_sequence_rows"),
    ],
    "monitor": [("monitor cost", "armhand.tools.bench.monitor", "run_monitor_bench", "format_rows")],
    "start": [("start-up", "armhand.tools.bench.startup", "run_start_bench", "format_rows")],
    "rest": [("CPU at rest", "armhand.tools.bench.rest", "run_rest_bench", "format_rows")],
    "load": [("load on the simulated cell", "armhand.tools.load.run", "run_load_bench", "format_rows")],
}
# The load part's length: 60 s when asked for alone, shorter within the whole report.
LOAD_ALONE_S, LOAD_IN_REPORT_S = 60.0, 10.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("parts", nargs="*", metavar="PART", help=f"what to measure: {', '.join(PARTS)} (default: all)")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of tables")
    load = parser.add_argument_group("load")
    load.add_argument("--duration", type=float, metavar="S",
                      help=f"seconds of load (default {LOAD_ALONE_S:g}; {LOAD_IN_REPORT_S:g} within the whole report)")
    load.add_argument(
        "--subscribers", type=int, default=10, metavar="N", help="subscriber processes (default %(default)s)"
    )
    load.add_argument("--commanders", type=int, default=5, metavar="N", help="commanding clients (default %(default)s)")


def _options(part: str, args: argparse.Namespace, whole_report: bool) -> dict:
    """Keyword arguments of a part's run function from the command line."""
    if part != "load":
        return {}
    duration = args.duration if args.duration is not None else (LOAD_IN_REPORT_S if whole_report else LOAD_ALONE_S)
    return {"duration_s": duration, "subscribers": args.subscribers, "commanders": args.commanders}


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
    return (
        f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()} {platform.release()}"
    )


def describe_load() -> str:
    """The load average when the run starts: other work on the machine shows in every number."""
    try:
        one, five, fifteen = os.getloadavg()
    except OSError:
        return "unknown"
    return f"{one:.2f} {five:.2f} {fifteen:.2f} (1, 5, 15 min)"


def run(args: argparse.Namespace) -> int:
    unknown = [p for p in args.parts if p not in PARTS]
    if unknown:
        print(f"armhand bench: unknown part {', '.join(unknown)}; choose from {', '.join(PARTS)}", file=sys.stderr)
        return exit_codes.USAGE
    machine, load_average = describe_machine(), describe_load()
    started = time.strftime("%Y-%m-%d %H:%M:%S %Z")
    report: dict = {"machine": machine, "load_average_at_start": load_average, "started": started, "results": {}}
    if not args.json:
        print(f"machine: {machine}\nstarted {started}; load average at start {load_average}\n")
    code = 0
    for part in args.parts or list(PARTS):
        options = _options(part, args, whole_report=not args.parts)
        for title, module, run_name, format_name in PARTS[part]:
            measure, fmt = _load(module, run_name), _load(module, format_name)
            if measure is None or fmt is None:
                note = f"{title}: not available here (module {module} does not import)"
                report["results"][title] = {"skipped": note}
                if not args.json:
                    print(note + "\n")
                continue
            if not args.json:
                print(f"== {title}", flush=True)
            try:
                rows = measure(**options)
            except Exception as error:  # one broken part must not hide the others
                code = exit_codes.REFUSED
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
