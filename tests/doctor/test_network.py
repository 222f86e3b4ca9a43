"""The doctor's network checks on real Zenoh (loopback): a router reached or not, the services
alive and what their states say (the hand server on its simulator), and the clock offsets
from the publication stamps."""

from __future__ import annotations

import zenoh

from armhand.client.doctor.clocks import DEVICE_TOLERANCE_S, Stamps, clock_findings
from armhand.client.doctor.network import check_network
from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace
from tests.fixtures.hand_cell import PREFIX, hand_cell
from tests.fixtures.zenoh_helpers import connect_config

# The doctor waits its whole timeout for a service that is not there (what these tests ask of
# it): a short one, still many times the hand's state period (about 10 ms).
MISSING_WAIT_S = 3.0
NOTHING_ALIVE_WAIT_S = 1.0


async def _check(endpoint: str, prefix: str, expect: tuple[str, ...], timeout: float):
    config = connect_config(endpoint)
    node = await Node.open(config, KeySpace(prefix), "doctor")
    try:
        return await check_network(node, config, expect=expect, timeout=timeout)
    finally:
        node.close()


async def test_a_live_hand_server_and_a_missing_arm(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        cell.server.node.declare_alive("hand")  # as `armhand serve hand` does around the server
        findings, stamps, connected = await _check(zenoh_endpoint, PREFIX, ("arm", "hand"), MISSING_WAIT_S)
    by = {f.subject: f for f in findings}
    # The hand server's session listens as a peer: no router, but a peer reached directly.
    assert by["router"].status == "note" and "reaches no router" in by["router"].message
    assert by["alive"].status == "problem" and by["alive"].message.endswith("; not alive: arm")
    assert by["arm"].status == "problem" and "start `armhand serve arm`" in by["arm"].message
    assert (by["hand state"].status, by["hand state"].message) == ("ok", "connected, no fault")
    assert connected == {"hand"}
    assert stamps.count("hand") >= 1 and stamps.runs["hand"] and not stamps.count("arm")
    clocks = {f.subject: f for f in clock_findings(stamps)}
    # One machine, one clock: whatever the delay, nowhere near a second.
    assert abs(clocks["hand server"].details["offset_ms"]) < 1000
    assert "arm vs hand" not in clocks


async def test_the_zenoh_path_through_a_router(zenoh_endpoint):
    router = zenoh.open(build_config(listen=[zenoh_endpoint], multicast_scouting=False, mode="router"))
    try:
        findings, _, connected = await _check(zenoh_endpoint, "armhand-doctor-test", (), NOTHING_ALIVE_WAIT_S)
    finally:
        router.close()
    by = {f.subject: f for f in findings}
    assert by["router"].status == "ok" and f"via {zenoh_endpoint}" in by["router"].message
    assert str(router.info.zid())[:8] in by["router"].message
    assert by["alive"].status == "problem" and "no service is alive under prefix 'armhand-doctor-test'" in (
        by["alive"].message)
    assert connected == set()


def test_clock_offsets_between_the_hosts():
    stamps = Stamps()
    for i in range(10):  # arrival minus stamp: the arm's host 5 ms ahead of the hand's
        stamps.add("arm", "a", 100.0 + i, 100.0 + i + 0.0052 - 0.0002 * (i % 3))
        stamps.add("hand", "h", 100.0 + i, 100.0 + i + 0.0002 - 0.0002 * (i % 3))
        stamps.add("coord", "c", 100.0 + i, 100.0 + i - 0.2)
    by = {f.subject: f for f in clock_findings(stamps)}
    assert by["arm server"].details["offset_ms"] == 5.2 and by["hand server"].details["offset_ms"] == 0.2
    pair = by["arm vs hand"]
    assert pair.status == "problem" and pair.details["offset_ms"] == 5.0
    assert pair.details["tolerance_ms"] == DEVICE_TOLERANCE_S * 1000
    assert "differ by 5.0 ms (tolerance 2 ms" in pair.message and "chrony" in pair.message
    assert by["coordinator vs arm"].status == "problem" and by["coordinator vs hand"].status == "problem"
    assert by["coordinator"].status == "note"  # 200 ms behind this machine

    close = Stamps()
    close.add("arm", "a", 10.0, 10.0005)
    close.add("hand", "h", 10.0, 10.0)
    assert {f.subject: f.status for f in clock_findings(close)}["arm vs hand"] == "ok"
    assert clock_findings(Stamps())[0].message == "no state arrived, so no clock to compare"
