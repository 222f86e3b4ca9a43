"""`armhand doctor` as a process, with both simulators running on their ptys (each its own
`armhand sim` process): it says which pty is the CR1 and which the SSC-32, as text and as
JSON, and its exit code follows the problems it found."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

CLI = [sys.executable, "-m", "armhand.client.cli.main"]


@contextlib.contextmanager
def simulator(kind: str, link: Path) -> Iterator[str]:
    """`armhand sim <kind> --link LINK` until the block ends; yields the pty path it printed."""
    process = subprocess.Popen([*CLI, "sim", kind, "--link", str(link), "--log-level", "warning"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)  # its own group, ended whole below
    try:
        line = process.stdout.readline()  # the start-up line, written once the pty is there
        assert line.startswith(f"{kind} simulator on /dev/pts/"), (line, process.stderr.read())
        yield line.split()[3]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGTERM)
        process.wait(timeout=30)
        process.stdout.close()
        process.stderr.close()


def doctor(*args: str) -> subprocess.CompletedProcess:
    # No multicast scouting: the doctor must not find the cells other tests run on this machine.
    return subprocess.run([*CLI, "doctor", *args, "--no-multicast-scouting"], capture_output=True, text=True,
                          timeout=120)


@pytest.fixture(scope="module")
def simulators(tmp_path_factory):
    """One pair for the module: the CR1 simulator takes seconds to start (its kinematics)."""
    links = tmp_path_factory.mktemp("links")
    cr1, ssc32 = links / "cr1", links / "ssc32"
    with simulator("cr1", cr1) as cr1_pty, simulator("ssc32", ssc32) as ssc32_pty:
        yield {"cr1": (str(cr1), cr1_pty), "ssc32": (str(ssc32), ssc32_pty)}


def _line(text: str, start: str) -> str:
    found = [line for line in text.splitlines() if line.strip().split(" ", 1)[-1].strip().startswith(start)]
    assert len(found) == 1, (start, text)
    return found[0]


@pytest.mark.timeout(180)
def test_says_which_pty_is_which_device(simulators):
    (cr1, cr1_pty), (ssc32, ssc32_pty) = simulators["cr1"], simulators["ssc32"]
    result = doctor("--port", cr1, "--port", ssc32)
    text = result.stdout
    cr1_line = _line(text, f"{cr1} -> {cr1_pty}:")
    assert cr1_line.split()[0] == "ok" and "CR1 controller (MELFA R-protocol) at 9600 8E2" in cr1_line, text
    assert "servo off" in cr1_line and "no alarm" in cr1_line
    ssc32_line = _line(text, f"{ssc32} -> {ssc32_pty}:")
    assert ssc32_line.split()[0] == "ok" and "SSC-32 at 115200 8N1, version SSC32-V2.50USB" in ssc32_line, text
    assert f"which is which: CR1 on {cr1}; SSC-32 on {ssc32}" in text
    # Nothing else runs (no router, no services): that is what fails, and the exit code says so.
    assert result.returncode == 1, text
    problems = [line for line in text.splitlines() if line.strip().startswith("problem")]
    assert problems and all(("router" in p or "alive" in p) for p in problems), problems
    assert "reaches no router and no peer" in text


@pytest.mark.timeout(180)
def test_serial_only_json_and_the_exit_code(simulators):
    (cr1, _), (ssc32, _) = simulators["cr1"], simulators["ssc32"]
    result = doctor("--port", ssc32, "--port", cr1, "--serial-only", "--no-list", "--json")
    assert result.returncode == 0, (result.stdout, result.stderr)
    report = json.loads(result.stdout)
    assert report["ok"] and report["problems"] == 0
    ports = {f["details"]["path"]: f["details"] for f in report["findings"] if "path" in f.get("details", {})}
    assert set(ports) == {cr1, ssc32}
    assert (ports[ssc32]["identified"], ports[ssc32]["framing"], ports[ssc32]["version"]) == (
        "ssc32", "115200 8N1", "SSC32-V2.50USB")
    assert (ports[cr1]["identified"], ports[cr1]["framing"]) == ("cr1", "9600 8E2")
    assert ports[cr1]["answer"].startswith("QoK")
    # The CR1 answered the VER meant for an SSC-32 with an R-protocol error: asked properly next.
    assert ports[cr1]["tried"][0] == {"sent": "VER at 115200 8N1", "answer": "QeR6010"}
    which = next(f for f in report["findings"] if f["subject"] == "which is which")
    assert which["details"] == {"cr1": [cr1], "ssc32": [ssc32]}


@pytest.mark.timeout(180)
def test_settings_that_swap_the_ports_are_a_problem(simulators, tmp_path):
    (cr1, _), (ssc32, _) = simulators["cr1"], simulators["ssc32"]
    settings = tmp_path / "services.toml"
    settings.write_text(f'[arm]\nport = "{ssc32}"\n\n[hand]\nport = "{cr1}"\nbaud = 115200\n')
    result = doctor("--config", str(settings), "--serial-only", "--no-list")
    assert result.returncode == 1
    arm_line = _line(result.stdout, f"{ssc32} -> ")
    assert arm_line.split()[0] == "problem"
    assert f"the settings' [arm] port is the SSC-32, not the CR1; the CR1 is on {cr1}: swap the ports" in arm_line
    hand_line = _line(result.stdout, f"{cr1} -> ")
    assert "the settings' [hand] port is the CR1, not the SSC-32" in hand_line


def test_listed_with_its_distribution_and_a_help():
    listing = subprocess.run([*CLI, "--help"], capture_output=True, text=True, timeout=60)
    line = next(line for line in listing.stdout.splitlines() if line.startswith("  doctor "))
    assert "SSC-32 and CR1" in line and "[needs" not in line
    help_text = subprocess.run([*CLI, "doctor", "--help"], capture_output=True, text=True, timeout=60)
    assert help_text.returncode == 0 and help_text.stdout.startswith("usage: armhand doctor")
    assert "--serial-only" in help_text.stdout and "Exit status 0 when nothing is wrong" in help_text.stdout
