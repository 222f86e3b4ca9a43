"""The processes that need no compiled kernels never load numba: the SSC-32 simulator, the
hand server on it and the vision simulator as real processes (their memory maps hold no
numba or llvmlite library while they run and publish), and the client's commands
(`armhand hand state`, `armhand state`: no numba among the modules they import)."""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys

import pytest

from armhand.cell.supervisor import CLI, Supervisor
from armhand.client.cell import Cell
from armhand.client.connection import open_node

pytestmark = pytest.mark.timeout(120)
JIT_LIBRARIES = ("/numba/", "/llvmlite/")


def jit_libraries_mapped(pid: int) -> list[str]:
    with open(f"/proc/{pid}/maps") as maps:
        return sorted({line.split()[-1] for line in maps if any(lib in line for lib in JIT_LIBRARIES)})


async def imported_modules(*args: str, env: dict[str, str]) -> tuple[int, set[str]]:
    """Exit status and every module a CLI command imported (python -X importtime)."""
    process = await asyncio.create_subprocess_exec(
        *CLI, *args, stdin=asyncio.subprocess.DEVNULL, stdout=asyncio.subprocess.DEVNULL,
        stderr=asyncio.subprocess.PIPE, env=dict(env, PYTHONPROFILEIMPORTTIME="1"))
    _, err = await process.communicate()
    modules = {line.rsplit("|", 1)[-1].strip() for line in err.decode().splitlines() if line.startswith("import time:")}
    return process.returncode, modules


async def test_hand_side_and_client_processes_load_no_jit(tmp_path):
    supervisor = Supervisor("armhand-nojit-test", log_level="warning", workdir=tmp_path)
    ssc32 = str(tmp_path / "ssc32")
    await supervisor.start_router()
    try:
        await supervisor.spawn("sim ssc32", "sim", "ssc32", "--link", ssc32, ready_word="simulator on",
                               network=False)
        await supervisor.spawn("hand", "serve", "hand", "--port", ssc32)
        await supervisor.spawn("vision", "sim", "vision")
        await supervisor.wait_alive(["hand", "vision-cam0"], timeout=60)
        cell = Cell(await open_node(prefix=supervisor.prefix, connect=[supervisor.endpoint],
                                    multicast_scouting=False, mode="client", name="test"))
        try:
            async with asyncio.timeout(30):  # the hand server on its line, the camera publishing
                while not (await cell.hand.state(10)).get("connected"):
                    await asyncio.sleep(0.05)
                seen = asyncio.Event()
                cell.node.subscribe(cell.node.keys.vision_objects(), lambda _key, _payload: seen.set())
                await seen.wait()
        finally:
            cell.close()
        for child in supervisor.children:
            assert jit_libraries_mapped(child.process.pid) == [], child.name

        env = dict(os.environ)
        flags = supervisor.client_flags
        status, modules = await imported_modules("hand", "state", *flags, env=env)
        assert status == 0  # it ran and answered
        assert "armhand.client.cli.device_commands" in modules
        assert "numba" not in modules
        status, modules = await imported_modules("state", "hand", *flags, env=env)
        assert status == 0
        assert "armhand.client.cli.registry" in modules
        assert "numba" not in modules
    finally:
        await supervisor.stop()


def test_the_python_client_api_imports_no_jit():
    code = ("import sys, armhand.client, armhand.client.cell, armhand.client.cli.main; "
            "print('numba' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert result.stdout.strip() == "False"
