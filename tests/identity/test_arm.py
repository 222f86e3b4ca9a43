"""The arm server's identity keys against the CR1 simulator over a pty (tests/fixtures/arm_cell.py),
with clients on loopback claiming identities by the keys they send on (no router ACL here).

The simulator's received lines show that no refusal put a byte on the serial line."""

from __future__ import annotations

import asyncio

import pytest

from armhand.client.lease import lease
from tests.fixtures.arm_cell import PREFIX, READY_Q, arm_cell
from tests.identity.identity_clients import client_as, raw_replies, refused, until_served

pytestmark = pytest.mark.timeout(90)
OTHER_Q = [20.0, 35.0, 95.0, 0.0, 40.0, 10.0]
FAR_Q = [-40.0, 45.0, 80.0, 30.0, 60.0, 40.0]


async def _clients(cell, *identities):
    clients = [await client_as(cell.endpoint, PREFIX, identity) for identity in identities]
    for client in clients:
        await until_served(client.arm)
    return clients


async def _wait(predicate, timeout: float) -> None:
    async with asyncio.timeout(timeout):
        while not predicate():
            await asyncio.sleep(0.01)


async def test_the_lease_binds_moves_and_release_to_the_identity(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()  # no identity anywhere, no lease: the plain key works as it always did
        anonymous = cell.arm
        alice, bob = await _clients(cell, "alice", "bob")
        try:
            keys = alice.node.keys
            # The anonymous token of the same client id is not alice's: under an identity
            # only P/lease/alice/run1 counts.
            alice.node.declare_token(keys.lease("run1"))
            message = await refused(alice.arm.acquire("run1"), "not_ready")
            assert keys.lease_of("alice", "run1") in message

            async with lease(alice, "run1", devices=("arm",)):
                assert keys.lease_of("alice", "run1") in cell.server.lease.present
                mark = cell.mark()
                # The same client id from another identity, or from the plain key, is not the holder.
                for call in (bob.arm.command("mvj", target=OTHER_Q, client="run1"), bob.arm.mvj(OTHER_Q),
                             anonymous.command("mvj", target=OTHER_Q, client="run1"), anonymous.mov("P_CURR")):
                    assert "'alice/run1'" in await refused(call)
                assert "only the holder" in await refused(bob.arm.release("run1"))
                assert "only the holder" in await refused(anonymous.release("run1"))
                bob.node.declare_token(keys.lease_of("bob", "run1"))
                assert "'alice/run1'" in await refused(bob.arm.acquire("run1"))
                await asyncio.sleep(0.3)  # anything sent would have reached the controller by now
                assert cell.command_lines_since(mark) == []
                assert cell.server.lease.holder == ("alice", "run1")

                await alice.arm.mvj(OTHER_Q, mode="wait")  # the holder moves (the library adds client)
                await alice.arm.wait_stop(timeout_s=10)
                assert cell.command_lines_since(mark), "the holder's move never reached the controller"
                assert (await bob.arm.stop())["ok"]  # stop stays open to everyone
            assert cell.server.lease.holder is None  # released on leaving the block
            await bob.arm.mvj(READY_Q, mode="wait")  # and the others move again
        finally:
            alice.close()
            bob.close()


async def test_require_identity_leaves_anonymous_callers_stop_and_reads(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        # What `serve arm` turns on when its Zenoh config is secured (or --require-identity).
        cell.server.lease.require_identity = True
        anonymous = cell.arm
        (alice,) = await _clients(cell, "alice")
        try:
            mark = cell.mark()
            for call in (anonymous.mvj(OTHER_Q), anonymous.acquire("run1"), anonymous.cntl(False),
                         anonymous.servo(False), anonymous.ovrd(50), anonymous.set_position("P1", current=True)):
                assert "cmd/as/<your identity>" in await refused(call)
            assert (await anonymous.get_state())["ok"] and (await anonymous.get_position())["ok"]
            assert len(await anonymous.get_joints()) == 6 and isinstance(await anonymous.get_flag(), int)
            assert (await anonymous.wait_stop(timeout_s=5))["ok"]
            await asyncio.sleep(0.3)
            # The reads' own lines (JPOSF, PPOSF) are the server's polls; nothing else arrived.
            assert cell.command_lines_since(mark) == []

            async with lease(alice, "run1", devices=("arm",)):
                await alice.arm.mvj(OTHER_Q, mode="wait")
                await _wait(lambda: cell.sim.snapshot().moving, 5)
                assert (await anonymous.stop())["ok"]  # stop is open to anonymous callers too
                await _wait(lambda: not cell.sim.snapshot().moving, 5)
        finally:
            alice.close()


async def test_wildcard_and_bad_identity_keys_get_one_forbidden_reply(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        session, keys = cell.client.node.session, cell.client.node.keys
        mark = cell.mark()
        move = {"op": "mvj", "target": OTHER_Q}
        for key in (keys.cmd_as("arm", "*"), f"{keys.arm_cmd}/as/**", f"{keys.arm_cmd}/**", f"{PREFIX}/arm/*",
                    f"{PREFIX}/arm/**", f"{keys.arm_cmd}/as/-alice", f"{keys.arm_cmd}/as/al$*", f"{PREFIX}/**"):
            replies = await raw_replies(session, key, move)
            assert len(replies) == 1, (key, replies)
            assert replies[0]["code"] == "forbidden", (key, replies)
        await asyncio.sleep(0.3)
        assert cell.command_lines_since(mark) == []
        # The exact keys are answered once each, as ever.
        for key in (keys.arm_cmd, keys.cmd_as("arm", "alice")):
            replies = await raw_replies(session, key, {"op": "get_state"})
            assert [r["ok"] for r in replies] == [True], (key, replies)


async def test_the_holder_vanishing_stops_the_arm_and_other_tokens_do_not(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready(jovrd=10)  # slow joint moves: seconds to lose the holder mid-move
        events = []
        cell.arm.subscribe(lambda e: events.append(e) if e["kind"] == "lease" else None, events=True)
        alice, bob = await _clients(cell, "alice", "bob")
        keys = alice.node.keys
        try:
            alice.node.declare_token(keys.lease_of("alice", "run1"))
            await alice.arm.acquire("run1")
            # Tokens on other keys come and go: bob's own, the anonymous one of the same
            # client id, bob's with alice's client id. None is alice's: her lease stays.
            foreign = [keys.lease_of("bob", "run1"), keys.lease("run1"), keys.lease_of("bob", "alice")]
            tokens = [bob.node.session.liveliness().declare_token(k) for k in foreign]
            await _wait(lambda: set(foreign) <= cell.server.lease.present, 5)
            for token in tokens:
                token.undeclare()
            await _wait(lambda: not set(foreign) & cell.server.lease.present, 5)
            assert cell.server.lease.holder == ("alice", "run1")
            assert not [e for e in events if e["level"] == "error"]

            await alice.arm.command("mvj", target=FAR_Q, client="run1")
            await _wait(lambda: cell.sim.snapshot().moving, 5)
            alice.close()  # her session ends: the token goes with it
            gone = asyncio.get_running_loop().time()
            await _wait(lambda: not cell.sim.snapshot().moving, 3)
            assert asyncio.get_running_loop().time() - gone < 3
            await _wait(lambda: any(e["level"] == "error" for e in events), 3)
            lost = [e for e in events if e["level"] == "error"]
            assert "'alice/run1' vanished" in lost[0]["message"], lost
            assert lost[0]["data"]["identity"] == "alice"
            assert cell.server.lease.holder is None
            await bob.arm.wait_stop(timeout_s=5)
            await bob.arm.mvj(READY_Q)  # free again
        finally:
            alice.close()
            bob.close()
