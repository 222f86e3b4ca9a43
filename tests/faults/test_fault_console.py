"""`armhand sim cr1 --faults`: the fault switches from stdin, for a lab driving a simulator
by hand or from a script; the console's replies, and the fault itself on the real pty."""

from __future__ import annotations

import asyncio
import re
import subprocess
import sys

import pytest

from armhand.runtime.serial_link import LineFraming, SerialLink, SerialTimeout

ENTRY_POINT = [sys.executable, "-m", "armhand.client.cli.main", "sim", "cr1", "--faults"]
CR1_LINE = LineFraming.parse(9600, "8E2")


async def dstate(link_path: str) -> bytes:
    async with await SerialLink.open(link_path, CR1_LINE) as link:
        link.write(b"1;1;DSTATE\r")
        return await link.read_until(b"\r", 1.0)


def test_console_switches_faults_on_and_off(tmp_path):
    link_path = str(tmp_path / "cr1")
    process = subprocess.Popen([*ENTRY_POINT, "--link", link_path], stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def say(command: str) -> str:
        process.stdin.write(command + "\n")
        process.stdin.flush()
        return process.stdout.readline().strip()

    try:
        assert re.match(r"cr1 simulator on /dev/pts/\d+", process.stdout.readline())
        assert asyncio.run(dstate(link_path)).startswith(b"QoK")
        assert say("mute") == "ok: faults on: mute"
        with pytest.raises(SerialTimeout):
            asyncio.run(dstate(link_path))
        assert say("slow 4") == "ok: faults on: mute, slow x4"
        assert say("clear mute") == "ok: faults on: slow x4"
        assert say("clear") == "ok: faults on: none"
        assert asyncio.run(dstate(link_path)).startswith(b"QoK")
        assert say("wobble").startswith("error: unknown fault 'wobble'; known: drop, mute")
        assert say("slow fast").startswith("error: ")
        assert say("alarm 1010") == "ok: faults on: none"
        # Lower case and the number: an alarm is pending.
        assert asyncio.run(dstate(link_path)).startswith(b"Qok01061010;")
        process.terminate()
        assert process.wait(timeout=10) == 0
    finally:
        if process.poll() is None:
            process.kill()
