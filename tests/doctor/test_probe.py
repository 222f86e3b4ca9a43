"""The probe on real ptys: a stand-in SSC-32 that answers only at the speed its jumpers say
(it reads the speed the driver set, which a pty keeps), a port where nothing answers, the
port's settings restored afterwards, and a port a device server holds left alone."""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import subprocess
import sys
import termios

import pytest

from armhand.client.doctor.port_users import scan
from armhand.client.doctor.ports import PortRequest
from armhand.client.doctor.probe import attempts_for, classify, describe_dstate, probe
from armhand.client.doctor.serial_check import check_ports, which_is_which
from armhand.hand.simulator import Ssc32Simulator
from tests.fixtures.zenoh_helpers import free_port


def port(link: str, *sources: str, **settings) -> PortRequest:
    return PortRequest(link, os.path.realpath(link), list(sources), **settings)


class JumperedSsc32:
    """A pty whose device side answers VER only when the driver set `baud`, as a real board
    behind a real line would (at any other speed it sees garbage and stays silent)."""

    def __init__(self, link: str, baud: int | None, version: str = "SSC32-V2.50USB") -> None:
        self.master, self.slave = os.openpty()
        os.symlink(os.ttyname(self.slave), link)
        self.speed = getattr(termios, f"B{baud}") if baud else None  # None: silent at every speed
        self.version = version.encode()
        self.heard: list[tuple[int, bytes]] = []  # (speed the driver had set, line)
        self._partial = bytearray()
        asyncio.get_running_loop().add_reader(self.master, self._on_input)

    def _on_input(self) -> None:
        try:
            data = os.read(self.master, 1024)
        except OSError:
            return
        for byte in data:
            if byte != 0x0D:
                self._partial.append(byte)
                continue
            speed = termios.tcgetattr(self.slave)[4]
            self.heard.append((speed, bytes(self._partial)))
            if speed == self.speed and bytes(self._partial).strip().upper() == b"VER":
                os.write(self.master, self.version + b"\r")
            self._partial.clear()

    def close(self) -> None:
        asyncio.get_running_loop().remove_reader(self.master)
        os.close(self.master)
        os.close(self.slave)


async def test_finds_an_ssc32_on_a_jumper_speed_and_restores_the_port(tmp_path):
    link = str(tmp_path / "ssc32")
    board = JumperedSsc32(link, 9600)
    before = termios.tcgetattr(board.slave)
    try:
        identity = await probe(link, attempts_for())
    finally:
        after = termios.tcgetattr(board.slave)
        board.close()
    assert (identity.device, identity.framing, identity.version) == ("ssc32", "9600 8N1", "SSC32-V2.50USB")
    # 115200 first (the factory setting), then the CR1's query, then the other jumper speeds.
    assert [t["sent"] for t in identity.tried] == [
        "VER at 115200 8N1", "1;1;DSTATE at 9600 8E2", "VER at 38400 8N1", "VER at 9600 8N1"]
    assert [t["answer"] for t in identity.tried[:-1]] == ["", "", ""]
    assert [line for _, line in board.heard] == [b"VER", b"1;1;DSTATE", b"VER", b"VER"]
    assert after == before


async def test_a_configured_speed_is_tried_first(tmp_path):
    link = str(tmp_path / "ssc32")
    board = JumperedSsc32(link, 38400)
    try:
        identity = await probe(link, attempts_for(ssc32_baud=38400))
    finally:
        board.close()
    assert identity.framing == "38400 8N1" and len(identity.tried) == 1


async def test_a_port_where_nothing_answers(tmp_path):
    # Two silent ports, probed at once: each probe waits out every framing's answer time.
    links = [str(tmp_path / "silent-named"), str(tmp_path / "silent-listed")]
    boards = [JumperedSsc32(link, None) for link in links]
    try:
        named, listed = await asyncio.gather(check_ports([port(links[0], "--port")], "not listed"),
                                             check_ports([port(links[1], "listed")], "listed"))
    finally:
        for board in boards:
            board.close()
    assert named[0].status == "problem" and listed[0].status == "note"
    assert named[0].message.startswith("nothing answered: neither VER (an SSC-32 at 115200, 38400, 9600, 2400 8N1) "
                                       "nor DSTATE (a CR1 at 9600 8E2)")
    assert named[0].details["identified"] is None
    assert which_is_which(named, set()).message == "no SSC-32 and no CR1 found on any port"


async def test_a_missing_port_is_a_problem(tmp_path):
    missing = str(tmp_path / "ttyUSB9")
    findings = await check_ports([port(missing, "--config [hand]", roles=["hand"])], "")
    assert findings[0].status == "problem" and "no such port" in findings[0].message


def test_answers_in_words():
    assert classify(b"SSC32-V2.50USB\r") == ("ssc32", "SSC32-V2.50USB")
    assert classify(b"QeR6010\r") == ("cr1", "QeR6010")
    assert classify(b"") == (None, "")
    assert classify(b"\xff\x00\x13") == (None, "3 unreadable bytes")
    assert classify(b"hello\r") == (None, "text 'hello'")
    assert describe_dstate("QoKA1060;1;0") == "servo on, operation right (CNTL) on, standing still, no alarm"
    assert describe_dstate("QoKE1000;1;0") == "servo on, operation right (CNTL) on, moving, no alarm"
    assert describe_dstate("Qok01071010;1;0") == ("servo off, operation right (CNTL) off, standing still, "
                                                  "EMERGENCY STOP pressed, alarm 1010 pending")
    assert describe_dstate("QeR6010") == "refused DSTATE with error 6010"


@pytest.mark.timeout(120)
async def test_a_port_a_device_server_holds_is_not_probed(tmp_path):
    link = str(tmp_path / "ssc32")
    sim = Ssc32Simulator(link_path=link)
    await sim.start()
    server = subprocess.Popen(  # noqa: ASYNC220 (started once; the test then waits on the simulator)
        [sys.executable, "-m", "armhand.client.cli.main", "serve", "hand", "--port", link,
         "--listen", f"tcp/127.0.0.1:{free_port()}", "--no-multicast-scouting", "--log-level", "warning"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)  # its group: killed below
    request = port(link, "--port")
    try:
        async with asyncio.timeout(60):  # the server has the port open and has polled through it
            while not (server.pid in [holder.pid for holder in scan().users_of(request.real)]
                       and any(line.raw.startswith(b"QP") for line in sim.received_lines)):
                assert server.poll() is None, server.stderr.read()
                await asyncio.sleep(0.05)
        sim.received_lines.clear()
        findings = await check_ports([request], "not listed")
        assert not any(line.raw.strip() == b"VER" for line in sim.received_lines)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=30)
        server.stderr.close()
        await sim.stop()
    held = findings[0]
    assert held.status == "note" and f"pid {server.pid}, user " in held.message
    assert "armhand serve hand --port" in held.message and "not probed" in held.message
    assert held.details["held_by"] == "hand"
    # With its state saying connected, the summary knows the port all the same.
    assert which_is_which(findings, {"hand"}).message == f"SSC-32 on {link}"
    assert held.status == "ok"
