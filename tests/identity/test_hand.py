"""The hand server's identity keys against the SSC-32 simulator over a pty
(tests/fixtures/hand_cell.py): the lease under an identity, require_identity, and that no
refusal put a servo move on the serial line."""

from __future__ import annotations

import asyncio

import pytest

from armhand.client.lease import lease
from tests.fixtures.hand_cell import PREFIX, hand_cell
from tests.identity.identity_clients import client_as, raw_replies, refused, until_served

pytestmark = pytest.mark.timeout(60)


async def _shape(hand, f: float) -> list[list[float | None]]:
    limits = await hand.limits()
    return [[None if lo != lo or hi != hi or lo == hi else lo + f * (hi - lo) for lo, hi in zip(los, his, strict=False)]
            for los, his in zip(limits["lo"], limits["hi"], strict=False)]


async def test_hand_lease_and_require_identity(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        anonymous = cell.client.hand
        shape, other = await _shape(anonymous, 0.3), await _shape(anonymous, 0.8)
        await anonymous.move(shape, ms=100, mode="wait")  # no identity, no lease: as ever
        await anonymous.wait_stop(timeout_s=5)
        alice = await client_as(zenoh_endpoint, PREFIX, "alice")
        bob = await client_as(zenoh_endpoint, PREFIX, "bob")
        try:
            for client in (alice, bob):
                await until_served(client.hand)
            cell.server.lease.require_identity = True
            moves = len(cell.move_lines())
            for call in (anonymous.move(shape, ms=100), anonymous.move_pulses({0: 1500}), anonymous.acquire("run1")):
                assert "cmd/as/<your identity>" in await refused(call)
            assert (await anonymous.get_state())["ok"] and len((await anonymous.limits())["lo"]) == 4

            async with lease(alice, "run1", devices=("hand",)):
                assert alice.node.keys.lease_of("alice", "run1") in cell.server.lease.present
                for call in (bob.hand.command("move", q=shape, ms=100, client="run1"), bob.hand.move(shape, ms=100),
                             bob.hand.move_pulses({0: 1500})):
                    assert "'alice/run1'" in await refused(call)
                assert "only the holder" in await refused(bob.hand.release("run1"))
                assert "cmd/as/<your identity>" in await refused(anonymous.release("run1"))
                replies = await raw_replies(cell.client.node.session, alice.node.keys.cmd_as("hand", "*"),
                                            {"op": "move", "q": shape, "client": "run1"})
                assert [r["code"] for r in replies] == ["forbidden"]
                await asyncio.sleep(0.2)  # anything sent would have reached the controller by now
                assert len(cell.move_lines()) == moves

                await alice.hand.move(other, ms=2000)
                assert len(cell.move_lines()) == moves + 1
                assert (await anonymous.stop())["was_moving"]  # stop is open to anonymous callers
        finally:
            alice.close()
            bob.close()
