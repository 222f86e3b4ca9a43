"""`armhand sim cr1` as a process: the startup line, a working port, a clean exit on signals."""

from __future__ import annotations

import argparse
import asyncio
import os
import re
import signal
import subprocess
import sys

import pytest

from armhand.arm import sim_command
from armhand.runtime.serial_link import SerialLink
from tests.arm.cr1_session import CR1_LINE

ENTRY_POINT = [sys.executable, "-m", "armhand.client.cli.main", "sim", "cr1"]


def test_module_interface():
    assert isinstance(sim_command.HELP, str) and "\n" not in sim_command.HELP
    parser = argparse.ArgumentParser()
    sim_command.add_arguments(parser)
    args = parser.parse_args([])
    assert (args.link, args.baud, args.framing, args.speed_factor) == (None, 9600, "8E2", 1.0)
    args = parser.parse_args(["--link", "/tmp/x", "--baud", "19200", "--initial-joints", "0,0,90,0,30,0"])
    assert (args.link, args.baud, args.initial_joints) == ("/tmp/x", 19200, (0, 0, 90, 0, 30, 0))
    for bad in (["--initial-joints", "1,2,3"], ["--speed-factor", "0"]):
        with pytest.raises(SystemExit):
            parser.parse_args(bad)


def test_help_through_the_entry_point():
    result = subprocess.run([*ENTRY_POINT, "--help"], capture_output=True, text=True, timeout=30, check=False)
    assert result.returncode == 0
    assert "--link" in result.stdout and "--baud" in result.stdout and "--speed-factor" in result.stdout


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_prints_its_path_serves_and_exits_cleanly(tmp_path, signum):
    link_path = tmp_path / "cr1"
    process = subprocess.Popen([*ENTRY_POINT, "--link", str(link_path)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stdout.readline()
        match = re.fullmatch(r"cr1 simulator on (/dev/pts/\d+) link (\S+)\n", line)
        assert match, line
        assert os.readlink(link_path) == match.group(1)

        async def talk():
            async with await SerialLink.open(str(link_path), CR1_LINE) as link:
                link.write(b"1;1;DSTATE\r")
                return await link.read_until(b"\r", 3)

        assert asyncio.run(talk()) == b"QoK01060;1;0\r"
        process.send_signal(signum)
        assert process.wait(timeout=10) == 0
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
    result = subprocess.run(
        [*ENTRY_POINT, "--link", str(occupied)], capture_output=True, text=True, timeout=30, check=False
    )
    assert result.returncode == 1
    assert "not a symlink" in result.stderr
    assert occupied.read_text() == "keep me"
