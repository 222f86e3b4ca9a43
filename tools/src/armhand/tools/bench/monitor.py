"""`armhand bench monitor`: what the monitor costs at the devices' rates, and whether it
keeps every state.

`armhand monitor --save FILE` (the live configuration: 100 ms batches) runs as its own
process; a SyntheticCell process publishes ArmState and HandState through real Zenoh on
loopback, at the devices' rates (arm 10 Hz, hand 100 Hz) and at ten times them. The
monitor's CPU (all its threads: Zenoh, event loop, logging, Rerun) comes from
/proc/<pid>/stat over the steady part of each run; rows are counted in the recording."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PREFIX = "armhand-bench-monitor"
SCENARIOS = (("device rates", 10.0, 100.0), ("10x device rates", 100.0, 1000.0))
CLI = [sys.executable, "-m", "armhand.client.cli.main"]


def _endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def _cpu_share(pid: int, seconds: float) -> float:
    start_cpu, start = _cpu_seconds(pid), time.monotonic()
    time.sleep(seconds)
    return (_cpu_seconds(pid) - start_cpu) / (time.monotonic() - start)


def _rows(path: Path, entity: str) -> int:
    from rerun.chunk import RrdReader

    return sum(c.num_rows for c in RrdReader(path).stream().filter(content=entity).to_chunks() if not c.is_static)


def _scenario(folder: Path, name: str, arm_hz: float, hand_hz: float, seconds: float) -> list[dict]:
    endpoint = _endpoint()
    path = folder / f"{name.replace(' ', '_')}.rrd"
    zenoh = ["--prefix", PREFIX, "--no-multicast-scouting"]
    monitor = subprocess.Popen([*CLI, "monitor", "--save", str(path), "--listen", endpoint, *zenoh],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    publisher = None
    try:
        time.sleep(3.0)  # imports, URDF, subscriptions
        idle = _cpu_share(monitor.pid, 2.0)
        size_before = path.stat().st_size if path.exists() else 0  # the static scene, written at the start
        publisher = subprocess.Popen([sys.executable, "-m", "armhand.tools.synthetic_cell", "--connect", endpoint,
                                      *zenoh, "--duration", str(seconds), "--arm-hz", str(arm_hz),
                                      "--hand-hz", str(hand_hz)],
                                     stdout=subprocess.PIPE, text=True)  # fmt: skip
        time.sleep(2.0)  # the publisher's imports and discovery, then steady traffic
        busy = _cpu_share(monitor.pid, seconds - 2.5)
        out, _ = publisher.communicate(timeout=seconds + 60)
        published = json.loads(out.strip().splitlines()[-1])
        time.sleep(0.5)
    finally:
        if publisher is not None and publisher.poll() is None:
            publisher.kill()
            publisher.wait()
        monitor.send_signal(signal.SIGTERM)
        monitor.wait(60)
    arm_rows, hand_rows = _rows(path, "/plots/arm/joints"), _rows(path, "/plots/hand/joints")
    rate = f"arm {arm_hz:g} Hz + hand {hand_hz:g} Hz"
    budget = (
        {"reference": 10.0, "reference_is": "the monitor's CPU budget"}
        if name == "device rates"
        else {"reference": None, "reference_is": ""}
    )
    return [
        {"measure": f"{name}: monitor CPU ({rate})", "value": 100.0 * busy, "unit": "% core", **budget},
        {"measure": f"{name}: monitor CPU with no traffic", "value": 100.0 * idle, "unit": "% core",
         "reference": None, "reference_is": ""},
        {"measure": f"{name}: arm states recorded / published", "value": float(arm_rows), "unit": "rows",
         "reference": float(published["arm_state"]), "reference_is": "published"},
        {"measure": f"{name}: hand states recorded / published", "value": float(hand_rows), "unit": "rows",
         "reference": float(published["hand_state"]), "reference_is": "published"},
        {"measure": f"{name}: recording growth while moving",
         "value": (path.stat().st_size - size_before) / 1e3 / seconds,
         "unit": "kB/s", "reference": None, "reference_is": "arm and hand moving all the time, 100 ms batches"},
    ]  # fmt: skip


def run_monitor_bench(seconds: float = 8.0) -> list[dict]:
    if not Path("/proc/self/stat").exists():
        raise RuntimeError("this benchmark reads /proc to measure CPU: Linux only")
    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="armhand-bench-monitor-") as folder:
        for name, arm_hz, hand_hz in SCENARIOS:
            rows.extend(_scenario(Path(folder), name, arm_hz, hand_hz, seconds))
    return rows


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'measure':<64} {'value':>9}  {'unit':<6} {'reference':>9}  reference is"]
    for r in rows:
        ref = f"{r['reference']:.1f}" if r["reference"] is not None else "-"
        lines.append(f"{r['measure']:<64} {r['value']:>9.1f}  {r['unit']:<6} {ref:>9}  {r['reference_is']}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_rows(run_monitor_bench()))
