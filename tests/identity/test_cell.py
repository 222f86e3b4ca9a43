"""Identities through real processes: the arm and hand servers requiring an identity (the
arm by --require-identity, the hand by require_identity in its [hand] settings table), the
coordinator acting under its own identity (--identity coordinator), an operator process
under env ARMHAND_IDENTITY. Simulators in this process; a router on loopback without ACL.

The coordinator's sequence succeeds only because its moves and its lease come on its
identity keys (the plain key is refused in this mode); the attacks of a second session
that names the coordinator's client id fail; a holder SIGKILLed mid-move (an operator, then
the coordinator) stops both devices through its identity lease token."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import sys

import pytest

from armhand.arm.simulator.cr1_simulator import CR1Simulator
from armhand.cell.supervisor import Supervisor
from armhand.hand.simulator import Ssc32Simulator
from tests.identity.identity_clients import client_as, refused, until_served

pytestmark = pytest.mark.cell

PREFIX = "armhand-t-identity"
LEGS = [[-20.0, 40.0, 90.0, 0.0, 45.0, 0.0], [30.0, 20.0, 110.0, 20.0, 30.0, 30.0]]
STOP_BUDGET_S = 2.5  # liveliness loss, the stop request, the CR1's deceleration

# An operator's own process: holds both leases as alice (from env ARMHAND_IDENTITY) and
# starts a long move on each device, then waits to be killed.
OPERATOR = """
import asyncio, json, sys
from armhand.client import Cell
from armhand.client.lease import lease

async def main(endpoint, prefix, q, shape):
    cell = await Cell.open(prefix=prefix, connect=[endpoint], multicast_scouting=False, mode="client")
    assert cell.identity == "alice", cell.identity
    async with lease(cell, "run1"):
        await cell.arm.mvj(json.loads(q))
        await cell.hand.move(json.loads(shape), ms=8000)
        print("moving", flush=True)
        await asyncio.sleep(120)

asyncio.run(main(*sys.argv[1:]))
"""


def sequence(name: str, legs: int) -> dict:
    return {"name": name, "steps": [
        {"name": f"leg {i + 1}", "arm": {"op": "mvj", "target": LEGS[i % 2]}, "shape": ("power", "open")[i % 2]}
        for i in range(legs)
    ]}  # fmt: skip


async def _wait(predicate, timeout: float) -> float:
    loop = asyncio.get_running_loop()
    started = loop.time()
    async with asyncio.timeout(timeout):
        while not predicate():
            await asyncio.sleep(0.01)
    return loop.time() - started


@pytest.mark.timeout(180)
async def test_identities_through_server_processes(tmp_path):
    supervisor = Supervisor(PREFIX, log_level="warning", workdir=tmp_path)
    cr1, ssc32 = CR1Simulator(link_path=str(tmp_path / "cr1")), Ssc32Simulator(link_path=str(tmp_path / "ssc32"))
    settings = tmp_path / "hand.toml"
    settings.write_text("[hand]\nrequire_identity = true\n")
    clients = []
    await cr1.start()
    await ssc32.start()
    try:
        await supervisor.start_router()
        await asyncio.gather(
            supervisor.spawn("arm", "serve", "arm", "--port", str(tmp_path / "cr1"), "--require-identity"),
            supervisor.spawn("hand", "serve", "hand", "--port", str(tmp_path / "ssc32"), "--config", str(settings)),
            supervisor.spawn("coord", "serve", "coord", "--identity", "coordinator"),
        )
        await supervisor.wait_alive(["arm", "hand", "coord"])
        anonymous = await client_as(supervisor.endpoint, PREFIX, None, mode="client")
        alice = await client_as(supervisor.endpoint, PREFIX, "alice", mode="client")
        clients += [anonymous, alice]
        for device in (anonymous.arm, anonymous.hand, alice.arm, alice.hand):
            await until_served(device)
        async with asyncio.timeout(30):
            for device in (anonymous.arm, anonymous.hand):
                while not (await device.state(timeout=30))["connected"]:
                    await asyncio.sleep(0.05)

        # Both servers require an identity: the plain key may stop and read, no more.
        limits = await anonymous.hand.limits()
        shape = [[None if lo != lo or hi != hi or lo == hi else (lo + hi) / 2 for lo, hi in zip(los, his, strict=False)]
                 for los, his in zip(limits["lo"], limits["hi"], strict=False)]
        assert "cmd/as/<your identity>" in await refused(anonymous.arm.cntl(True))
        assert "cmd/as/<your identity>" in await refused(anonymous.hand.move(shape, ms=300))
        assert (await anonymous.arm.stop())["ok"] and (await anonymous.hand.stop())["ok"]
        arm = alice.arm  # alice readies the arm on her key
        await arm.cntl(True)
        await arm.servo(True)
        await arm.jovrd(15)  # slow legs: seconds per move, time to attack and to kill mid-move
        await alice.hand.home()  # the simulated SSC-32 starts as just powered up
        await alice.hand.wait_stop()

        # The coordinator runs under its identity while a second session names its client id.
        accepted = await anonymous.coord.run(sequence=sequence("as coordinator", 2))
        await _wait(lambda: cr1.snapshot().moving, 10)
        for call in (alice.arm.command("mvj", target=LEGS[0], client="coordinator"),
                     alice.hand.command("move", q=shape, client="coordinator"),
                     alice.arm.release("coordinator"), alice.hand.release("coordinator")):
            assert "'coordinator/coordinator'" in await refused(call)
        assert "cmd/as/<your identity>" in await refused(anonymous.arm.release("coordinator"))
        final = await anonymous.coord.follow(accepted["sequence"], timeout=60)
        assert final["state"] == "done", final

        # An operator process holding both leases as alice is SIGKILLed mid-move (the sequence
        # ended at LEGS[1]: back to LEGS[0]).
        events = []
        for device in (anonymous.arm, anonymous.hand):
            device.subscribe(lambda e: events.append(e) if e["kind"] == "lease" and e["level"] == "error" else None,
                             events=True)
        operator = await asyncio.create_subprocess_exec(
            sys.executable, "-c", OPERATOR, supervisor.endpoint, PREFIX, json.dumps(LEGS[0]), json.dumps(shape),
            stdout=asyncio.subprocess.PIPE, env=dict(os.environ, ARMHAND_IDENTITY="alice"))
        try:
            async with asyncio.timeout(30):
                assert (await operator.stdout.readline()).strip() == b"moving"
            await _wait(lambda: cr1.snapshot().moving and ssc32.moving, 5)
            operator.send_signal(signal.SIGKILL)
        finally:
            if operator.returncode is None:
                operator.kill()
            await operator.wait()
        took = await _wait(lambda: not cr1.snapshot().moving and not ssc32.moving, 10)
        assert took <= STOP_BUDGET_S, f"the devices stopped {took:.2f} s after the holder died"
        await _wait(lambda: len(events) >= 2, 5)
        assert all("'alice/run1' vanished" in e["message"] for e in events), events

        # The coordinator SIGKILLed mid-sequence: its token P/lease/coordinator/coordinator goes.
        await arm.wait_stop(timeout_s=30)
        accepted = await anonymous.coord.run(sequence=sequence("killed", 4))
        await _wait(lambda: cr1.snapshot().moving, 10)
        next(c for c in supervisor.children if c.name == "coord").process.send_signal(signal.SIGKILL)
        took = await _wait(lambda: not cr1.snapshot().moving and not ssc32.moving, 10)
        assert took <= STOP_BUDGET_S, f"the devices stopped {took:.2f} s after the coordinator died"
        assert cr1.controller.motions[-1].stopped  # cut short, not finished
        await _wait(lambda: any("'coordinator/coordinator' vanished" in e["message"] for e in events), 5)
    finally:
        for client in clients:
            client.close()
        await supervisor.stop()
        await ssc32.stop()
        await cr1.stop()
