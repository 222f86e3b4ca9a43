"""`armhand up --config ... --connect ROUTER` joins an existing (lab) router instead of starting its own."""

from __future__ import annotations

import asyncio
import signal
import sys

import pytest

from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace, decode_plain, encode

pytestmark = pytest.mark.cell


async def test_up_services_join_the_given_router(tmp_path, zenoh_endpoint):
    config = tmp_path / "kin-pc.toml"
    config.write_text('[up]\nservices = ["kin"]\n')

    router = await Node.open(build_config(listen=[zenoh_endpoint], multicast_scouting=False, mode="router"),
                             KeySpace("armhand-t-up"), "lab-router")
    up = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "armhand.client.cli.main", "up", "--config", str(config), "--prefix", "armhand-t-up",
        "--connect", zenoh_endpoint, "--no-multicast-scouting", "--zenoh-mode", "client",
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT)
    try:
        async with asyncio.timeout(90):
            line = ""
            while "cell up" not in line:
                line = (await up.stdout.readline()).decode()
                assert line, "armhand up exited early"
        assert "on the lab network" in line
        reply = decode_plain(await router.request("armhand-t-up/kin/arm/fk", encode({"q": [0, 30, 100, 0, 45, 0]})))
        assert reply["flag"] == 7
        up.send_signal(signal.SIGTERM)
        async with asyncio.timeout(15):
            assert await up.wait() == 0
        assert await router.alive("armhand-t-up/alive/*") == []
    finally:
        if up.returncode is None:
            up.kill()
        router.close()
