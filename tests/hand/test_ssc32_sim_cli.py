"""`armhand sim ssc32` as a process: startup line, a working port, clean exit on signals."""

import argparse
import asyncio
import os
import re
import signal
import subprocess
import sys

import pytest

from armhand.hand import sim_command
from armhand.runtime.serial_link import SerialLink

# What the `armhand` entry point does with this module, until it exists.
LAUNCHER = (
    "import argparse, sys, armhand.hand.sim_command as m; "
    "p = argparse.ArgumentParser(); m.add_arguments(p); "
    "raise SystemExit(m.run(p.parse_args(sys.argv[1:])))"
)


ENTRY_POINT = ["-m", "armhand.client.cli.main", "sim", "ssc32"]


def start(*arguments, via_entry_point=False):
    launcher = ENTRY_POINT if via_entry_point else ["-c", LAUNCHER]
    return subprocess.Popen([sys.executable, *launcher, *arguments],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_module_interface():
    assert isinstance(sim_command.HELP, str) and "\n" not in sim_command.HELP
    parser = argparse.ArgumentParser()
    sim_command.add_arguments(parser)
    args = parser.parse_args(["--link", "/tmp/x", "--baud", "9600", "--initial-pulse", "1500"])
    assert (args.link, args.baud, args.initial_pulse) == ("/tmp/x", 9600, 1500)
    assert parser.parse_args([]).baud == 115200
    with pytest.raises(SystemExit):
        parser.parse_args(["--baud", "12345"])


@pytest.mark.parametrize("signum, via_entry_point", [
    (signal.SIGTERM, False), (signal.SIGINT, False), (signal.SIGINT, True)])
def test_prints_path_serves_and_exits_cleanly(tmp_path, signum, via_entry_point):
    if via_entry_point:
        pytest.importorskip("armhand.client.cli.main")
    link_path = tmp_path / "ssc32"
    process = start("--link", str(link_path), "--baud", "38400", via_entry_point=via_entry_point)
    try:
        line = process.stdout.readline()
        match = re.fullmatch(r"ssc32 simulator on (/dev/pts/\d+) link (\S+)\n", line)
        assert match, line
        assert os.readlink(link_path) == match.group(1)

        async def talk():
            async with await SerialLink.open(match.group(2), baudrate=38400) as link:
                link.write(b"VER\r")
                return await link.read_until(b"\r", 2)
        assert asyncio.run(talk()) == b"SSC32-V2.50USB\r"
        process.send_signal(signum)
        assert process.wait(timeout=5) == 0
        assert not link_path.is_symlink()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        process.stdout.close()
        process.stderr.close()


def test_refuses_to_replace_a_regular_file(tmp_path):
    occupied = tmp_path / "occupied"
    occupied.write_text("keep me")
    process = start("--link", str(occupied))
    try:
        assert process.wait(timeout=10) == 1
        assert "not a symlink" in process.stderr.read()
        assert occupied.read_text() == "keep me"
    finally:
        process.stdout.close()
        process.stderr.close()
