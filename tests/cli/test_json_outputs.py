"""`--json` on the commands that print state: `armhand state` against a hand server on the
SSC-32 simulator (real pty), `armhand coord status|stop|run` against a coordinator on a real
Zenoh session, and `armhand router` as a process, whose start line names what `armhand list`
then finds in its admin space."""

from __future__ import annotations

import asyncio
import contextlib
import json
import subprocess
import sys

import pytest

from armhand.arm.server import ArmServer
from armhand.arm.simulator import CR1Simulator
from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.service import Coordinator
from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace
from tests.fixtures.cli_in_process import run_cli, run_cli_blocking
from tests.fixtures.hand_cell import PREFIX, hand_cell
from tests.fixtures.process_groups import OWN_GROUP, end_group
from tests.fixtures.zenoh_helpers import free_port, listen_config

CLI = [sys.executable, "-m", "armhand.client.cli.main"]


@pytest.mark.timeout(60)
async def test_state_json_is_one_object_and_a_missing_state_exits_4(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        cell.server.node.declare_alive("hand")  # as `armhand serve hand` does
        flags = ["--prefix", PREFIX, "--connect", zenoh_endpoint, "--no-multicast-scouting"]
        result = await run_cli("state", "hand", "--json", "--timeout", "20", *flags)
        assert result.returncode == 0, result.stderr
        document = json.loads(result.stdout)
        assert document["alive"] == ["hand"] and set(document) == {"alive", "hand"}
        assert document["hand"]["connected"] is True and document["hand"]["seq"] >= 1

        missing = await run_cli("state", "arm", "hand", "--json", "--timeout", "1", *flags)
        assert missing.returncode == 4 and "arm: no state within 1.0 s" in missing.stderr
        partial = json.loads(missing.stdout)
        assert partial["arm"] is None and partial["hand"]["connected"] is True

        text = await run_cli("state", "hand", "--timeout", "20", *flags)  # the text output as it was
        assert text.stdout.startswith("alive: hand\nhand seq=") and "[connected]" in text.stdout


@contextlib.asynccontextmanager
async def coordinator(endpoint: str, devices: tuple[str, ...] = ()):
    """A coordinator on its own session listening on `endpoint`, connected to the device
    servers listening on `devices` (none: no device alive)."""
    config = build_config(listen=[endpoint], connect=list(devices), multicast_scouting=False)
    node = await Node.open(config, KeySpace(PREFIX), "coord")
    stop = asyncio.Event()
    task = asyncio.create_task(Coordinator(node, load_cell_config()).run(stop))
    try:
        yield
    finally:
        stop.set()
        await task
        node.close()


@pytest.mark.timeout(60)
async def test_coord_status_stop_and_run_in_json(zenoh_endpoint):
    async with coordinator(zenoh_endpoint):
        flags = ["--prefix", PREFIX, "--connect", zenoh_endpoint, "--no-multicast-scouting"]
        async with asyncio.timeout(20):  # its queryable reaches the new session a moment after it opens
            while (status := await run_cli("coord", "status", "--json", *flags)).returncode == 3:
                await asyncio.sleep(0.1)
        assert status.returncode == 0, status.stderr
        assert len(status.stdout.splitlines()) == 1 and json.loads(status.stdout)["state"] == "idle"
        assert json.loads((await run_cli("coord", "--json", "status", *flags)).stdout)["state"] == "idle"

        stopped = await run_cli("coord", "stop", "--json", *flags)
        assert stopped.returncode == 0 and json.loads(stopped.stdout) == {"ok": True, "was_running": False}

        refused = await run_cli("coord", "run", "pick", "--json", *flags)
        assert refused.returncode == 1 and refused.stdout == ""
        assert "refused (not_ready): arm and hand servers are not running" in refused.stderr


@contextlib.asynccontextmanager
async def arm_server(tmp_path, endpoint: str):
    """The arm server on the CR1 simulator (real pty), alive, under the hand cell's prefix."""
    port = str(tmp_path / "cr1")
    sim = CR1Simulator(link_path=port)
    await sim.start()
    node = await Node.open(listen_config(endpoint), KeySpace(PREFIX), "arm")
    node.declare_alive("arm")
    server = ArmServer(node, port)
    stop = asyncio.Event()
    task = asyncio.create_task(server.run(stop))
    try:
        async with asyncio.timeout(20):
            while not server.line.connected:
                await asyncio.sleep(0.02)
        yield
    finally:
        stop.set()
        await task
        node.close()
        await sim.stop()


@pytest.mark.timeout(120)
async def test_coord_run_json_prints_the_reply_then_the_states_to_done(tmp_path, zenoh_endpoint):
    arm_endpoint, coord_endpoint = (f"tcp/127.0.0.1:{free_port()}" for _ in range(2))
    sequence = tmp_path / "home-hand.json"
    sequence.write_text(json.dumps({"name": "home-hand", "steps": [{"name": "home", "hand": {"op": "home"}}]}))
    async with hand_cell(tmp_path, zenoh_endpoint) as cell, arm_server(tmp_path, arm_endpoint):
        cell.server.node.declare_alive("hand")
        async with coordinator(coord_endpoint, (zenoh_endpoint, arm_endpoint)):
            flags = ["--prefix", PREFIX, "--connect", coord_endpoint, "--no-multicast-scouting"]
            async with asyncio.timeout(30):  # until the coordinator has seen both devices alive and their states
                while (run := await run_cli("coord", "run", str(sequence), "--json", *flags)).returncode in (1, 3) \
                        and ("refused (not_ready)" in run.stderr or "no coord service answers" in run.stderr):
                    await asyncio.sleep(0.1)
    assert run.returncode == 0, run.stderr
    accepted, *states = [json.loads(line) for line in run.stdout.splitlines()]
    assert accepted["ok"] is True and accepted["sequence"] == "home-hand" and accepted["steps"] == 1
    assert states and {s["sequence"] for s in states} == {"home-hand"} and states[-1]["state"] == "done"


@pytest.mark.timeout(60)
def test_router_json_start_line_names_the_router_list_then_finds(zenoh_endpoint):
    router = subprocess.Popen([*CLI, "router", "--json", "--listen", zenoh_endpoint, "--no-multicast-scouting"],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, **OWN_GROUP)
    try:
        start = json.loads(router.stdout.readline())
        assert start["mode"] == "router" and zenoh_endpoint in start["locators"]
        assert json.loads(router.stdout.readline()) == {"event": "ready"}
        listed = run_cli_blocking("list", "--json", "--connect", zenoh_endpoint, "--zenoh-mode", "client",
                                  "--no-multicast-scouting")
        document = json.loads(listed.stdout)
        assert [r["zid"] for r in document["routers"]] == [start["zid"]]  # its admin space is readable
        joined = json.loads(router.stdout.readline())
        got = run_cli_blocking("echo", "--get", "@/*/router", "--json", "--connect", zenoh_endpoint,
                               "--zenoh-mode", "client", "--no-multicast-scouting")
        (answer,) = [json.loads(line) for line in got.stdout.splitlines()]
        assert got.returncode == 0 and (answer["type"], answer["reply"]) == ("json", "ok")
        assert answer["key"] == f"@/{start['zid']}/router" and answer["message"]["zid"] == start["zid"]
        assert joined == {"event": "joined", "whatami": "client", "zid": document["session"]["zid"]}
    finally:
        status = end_group(router)
    rest = [json.loads(line) for line in router.stdout.read().splitlines()]
    assert status == 0 and rest[-1] == {"event": "closed"}
