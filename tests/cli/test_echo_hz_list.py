"""`armhand echo`, `armhand hz` and `armhand list` against a hand server on the SSC-32
simulator (real pty) behind a real Zenoh router, and against publishers the test drives
itself: decoding through the schemas and the fallbacks, rates and seq gaps, and the
services, keys, routers and sessions the admin space shows. The commands run in-process
(tests/fixtures/cli_in_process.py)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import time

import msgspec
import pytest
import zenoh

from armhand.client.cli.echo_format import NoField, hide_arrays, pick_field, pretty, truncate
from armhand.client.cli.key_watch import resolve_key_expr
from armhand.client.key_messages import decode_payload, json_line
from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace, Message, encode
from armhand.schemas.vision import VisionImage
from tests.fixtures.cli_in_process import run_cli
from tests.fixtures.hand_cell import PREFIX, hand_cell
from tests.fixtures.zenoh_helpers import free_port, listen_config


@contextlib.contextmanager
def admin_router(connect_to: str):
    """A router with its admin space readable (as deploy/router.json5 has it), joined to the
    peer at `connect_to`; yields (router session, its endpoint)."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    config = build_config(listen=[endpoint], connect=[connect_to], multicast_scouting=False, mode="router")
    config.insert_json5("adminspace", '{"enabled": true, "permissions": {"read": true, "write": false}}')
    router = zenoh.open(config)
    try:
        yield router, endpoint
    finally:
        router.close()


async def joined(router: zenoh.Session, zid: str, timeout: float = 20.0) -> None:
    """Until the router has a session with `zid` (Zenoh has no event for it in Python)."""
    async with asyncio.timeout(timeout):
        while zid not in {str(z) for z in router.info.peers_zid()}:
            await asyncio.sleep(0.05)


def client_flags(endpoint: str) -> list[str]:
    return ["--prefix", PREFIX, "--connect", endpoint, "--zenoh-mode", "client", "--no-multicast-scouting"]


def json_lines(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.strip()]


@pytest.mark.timeout(120)
async def test_echo_hz_and_list_see_the_hand_server_through_a_router(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        cell.server.node.declare_alive("hand")  # as `armhand serve hand` does (run_service)
        hand_zid = str(cell.server.node.session.info.zid())
        with admin_router(zenoh_endpoint) as (router, endpoint):
            await joined(router, hand_zid)
            flags = client_flags(endpoint)

            echo = await run_cli("echo", "hand/state", "--count", "3", "--json", "--timeout", "30", *flags)
            assert echo.returncode == 0, echo.stderr
            states = json_lines(echo.stdout)
            assert len(states) == 3
            assert {(s["key"], s["type"]) for s in states} == {(f"{PREFIX}/hand/state", "HandState")}
            seqs = [s["message"]["seq"] for s in states]
            assert seqs == sorted(seqs) and len(set(seqs)) == 3
            assert states[0]["message"]["connected"] is True and len(states[0]["message"]["q"]) == 4

            field = await run_cli("echo", "hand/state", "--once", "--field", "q.0", "--json", "--timeout", "30", *flags)
            assert field.returncode == 0, field.stderr
            assert len(json.loads(field.stdout)) == 5  # the first row of the 4x5 joint matrix, alone

            block = await run_cli("echo", "hand/state", "--once", "--text", "--no-arr", "--timeout", "30", *flags)
            head, *body = block.stdout.splitlines()
            assert head.startswith(f"{PREFIX}/hand/state  [HandState]  seq ") and body[-1] == "---"
            assert "  connected: true" in body and "  q: <array of 4>" in body

            hz = await run_cli("hz", "hand/state", "--count", "20", "--json", "--duration", "60", *flags)
            assert hz.returncode == 0, hz.stderr
            final = [r for r in json_lines(hz.stdout) if r["final"]]
            assert len(final) == 1 and final[0]["key"] == f"{PREFIX}/hand/state"
            assert final[0]["messages"] == 20 and final[0]["window"] == 19
            assert final[0]["rate_hz"] > 0 and final[0]["min_s"] <= final[0]["max_s"]
            assert final[0]["gaps"] == 0 and final[0]["missing"] == 0 and final[0]["age_s"] is not None

            readable_hz = await run_cli("hz", "hand/state", "--count", "5", "--text", "--duration", "60", *flags)
            assert readable_hz.stdout.startswith(f"{PREFIX}/hand/state  rate ")
            assert " gaps 0 (missing 0" in readable_hz.stdout

            listed = await run_cli("list", "--json", *flags)
            assert listed.returncode == 0, listed.stderr
            document = json.loads(listed.stdout)
            hand = next(s for s in document["services"] if s["name"] == "hand")
            assert hand["zid"] == hand_zid and hand["keys_from"] == "admin space"
            assert f"{PREFIX}/hand/state" in hand["publishes"] and f"{PREFIX}/hand/cmd" in hand["serves"]
            (listed_router,) = document["routers"]
            assert listed_router["zid"] == str(router.info.zid()) and endpoint in listed_router["locators"]
            sessions = {s["zid"]: (s["whatami"], s["is"]) for s in listed_router["sessions"]}
            assert sessions[hand_zid] == ("peer", "hand")
            assert sessions[document["session"]["zid"]] == ("client", "this session")
            assert document["session"]["connected"] == [{"zid": listed_router["zid"], "whatami": "router"}]

            readable = await run_cli("list", *flags)
            assert f"services alive under prefix {PREFIX!r}: hand" in readable.stdout
            assert f"publishes  {PREFIX}/hand/event, {PREFIX}/hand/state" in readable.stdout
            assert f"peer   {hand_zid}  hand  (" in readable.stdout


@pytest.mark.timeout(60)
async def test_list_without_a_router_gives_the_key_space_keys(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        cell.server.node.declare_alive("hand")
        listed = await run_cli("list", "--json", "--prefix", PREFIX, "--connect", zenoh_endpoint,
                               "--no-multicast-scouting")
        document = json.loads(listed.stdout)
        hand = next(s for s in document["services"] if s["name"] == "hand")
        assert hand["keys_from"] == "key space" and f"{PREFIX}/hand/cmd" in hand["serves"]
        assert document["routers"] == []


class _Publishers:
    """Publishers the test drives, on a listening peer; `matched` once a subscriber is there."""

    def __init__(self, node: Node, keys: list[str]) -> None:
        loop = asyncio.get_running_loop()
        self.matched = asyncio.Event()
        self.publishers = {key: node.session.declare_publisher(key) for key in keys}
        first = self.publishers[keys[0]]
        self._listener = first.declare_matching_listener(
            lambda status: loop.call_soon_threadsafe(self.matched.set) if status.matching else None)

    def put(self, key: str, payload: bytes) -> None:
        self.publishers[key].put(payload)


@pytest.mark.timeout(60)
async def test_hz_counts_a_skipped_seq_as_a_gap(zenoh_endpoint):
    node = await Node.open(listen_config(zenoh_endpoint), KeySpace(PREFIX), "publisher")
    try:
        key = f"{PREFIX}/test/counter"
        publishers = _Publishers(node, [key])
        hz = asyncio.create_task(run_cli("hz", "test/counter", "--count", "5", "--json", "--duration", "30",
                                         "--prefix", PREFIX, "--connect", zenoh_endpoint, "--no-multicast-scouting"))
        async with asyncio.timeout(20):
            await publishers.matched.wait()
        for seq in (1, 2, 3, 5, 6):  # 4 never sent
            publishers.put(key, encode(Message(seq=seq, run="r1", t=time.time())))
        result = await hz
        assert result.returncode == 0, result.stderr
        (final,) = [r for r in json_lines(result.stdout) if r["final"]]
        assert final["messages"] == 5 and final["gaps"] == 1 and final["missing"] == 1
        assert final["out_of_order"] == 0 and final["restarts"] == 0
    finally:
        node.close()


@pytest.mark.timeout(60)
async def test_echo_decodes_by_schema_and_falls_back_for_other_payloads(zenoh_endpoint):
    node = await Node.open(listen_config(zenoh_endpoint), KeySpace(PREFIX), "publisher")
    try:
        payloads = {
            f"{PREFIX}/hand/state": encode({"q": "not a matrix", "seq": 1}),  # the schema refuses it
            f"{PREFIX}/vision/cam1/image": encode(VisionImage(camera="cam1", image_t=1.0, data=b"\xff\xd8\xff")),
            f"{PREFIX}/raw/map": encode({"a": [1.0, math.nan]}),
            f"{PREFIX}/raw/json": b'{"b": 2}',
            f"{PREFIX}/raw/text": b"hello world",
            f"{PREFIX}/raw/bytes": b"\x00\xff\x10",
        }
        publishers = _Publishers(node, list(payloads))
        echo = asyncio.create_task(run_cli("echo", "**", "--count", str(len(payloads)), "--timeout", "30",
                                           "--prefix", PREFIX, "--connect", zenoh_endpoint, "--no-multicast-scouting"))
        async with asyncio.timeout(20):
            await publishers.matched.wait()
        for key, payload in payloads.items():
            publishers.put(key, payload)
        result = await echo
        assert result.returncode == 0, result.stderr  # not a terminal: JSON lines by default
        by_key = {line["key"]: line for line in json_lines(result.stdout)}
        state = by_key[f"{PREFIX}/hand/state"]
        assert state["type"] == "msgpack" and "not a valid HandState: q" in state["schema_error"]
        image = by_key[f"{PREFIX}/vision/cam1/image"]
        assert image["type"] == "VisionImage" and image["message"]["data"] == "/9j/"  # base64 of the bytes
        assert by_key[f"{PREFIX}/raw/map"] | {"received": 0} == {
            "key": f"{PREFIX}/raw/map", "type": "msgpack", "received": 0, "message": {"a": [1.0, None]}}
        assert (by_key[f"{PREFIX}/raw/json"]["type"], by_key[f"{PREFIX}/raw/json"]["message"]) == ("json", {"b": 2})
        assert by_key[f"{PREFIX}/raw/text"]["message"] == "hello world"
        assert (by_key[f"{PREFIX}/raw/bytes"]["type"], by_key[f"{PREFIX}/raw/bytes"]["message"]) == ("hex", "00ff10")
    finally:
        node.close()


@pytest.mark.timeout(30)
async def test_echo_times_out_with_exit_4_and_refuses_a_bad_key(zenoh_endpoint):
    flags = ["--prefix", PREFIX, "--listen", zenoh_endpoint, "--no-multicast-scouting"]
    silent = await run_cli("echo", "arm/state", "--timeout", "0.3", *flags)
    assert silent.returncode == 4 and f"nothing arrived on {PREFIX}/arm/state within 0.3 s" in silent.stderr
    bad = await run_cli("echo", "arm//state", *flags)
    assert bad.returncode == 2 and "is not a key expression" in bad.stderr and "e.g. 'arm/state'" in bad.stderr
    nothing = await run_cli("echo", "--get", "nobody/serves", "--timeout", "1", *flags)
    assert nothing.returncode == 3 and "nothing answers a get" in nothing.stderr


def test_key_expressions_get_the_prefix_unless_they_have_it():
    assert resolve_key_expr("arm/state", "armhand") == "armhand/arm/state"
    assert resolve_key_expr("**", "lab2") == "lab2/**"
    assert resolve_key_expr("armhand/hand/*", "armhand") == "armhand/hand/*"
    assert resolve_key_expr("@/*/router", "armhand") == "@/*/router"
    assert resolve_key_expr("other/x", "armhand", raw=True) == "other/x"
    assert resolve_key_expr("arm/**/**", "armhand") == "armhand/arm/**"  # made canonical
    with pytest.raises(ValueError, match="'a/b#' is not a key expression"):
        resolve_key_expr("a/b#", "armhand")


def test_decoding_follows_the_key_space_and_writes_strict_json():
    keys = KeySpace("p")
    event = decode_payload(keys, "p/coord/event", encode({"kind": "done", "seq": 3, "t": 1.5}))
    assert event.type == "Event" and event.value["kind"] == "done" and event.value["level"] == "info"
    assert decode_payload(keys, "q/arm/state", encode({"seq": 1})).type == "msgpack"  # another prefix: no schema
    assert decode_payload(keys, "p/raw", b"").type == "empty"
    assert decode_payload(keys, "p/raw", b"42").type == "json"  # text, although it is also a msgpack int
    assert decode_payload(keys, "p/raw", b"\xcc\xc8").value == 200  # a msgpack scalar that is no text
    assert json_line({"x": [math.inf, b"\x01"], 3: True}) == '{"x":[null,"AQ=="],"3":true}'


def test_echo_formatting_picks_fields_hides_and_cuts_arrays():
    message = {"seq": 7, "q": [[1.0, 2.5], [math.nan, 4.0]], "alarm": {"no": 12}, "pw": {15: 1500}, "name": "a: b"}
    assert pick_field(message, "q.1.0") is message["q"][1][0] and pick_field(message, "pw.15") == 1500
    with pytest.raises(NoField, match=r"no field 'alarm.text' \(fields there: no\)"):
        pick_field(message, "alarm.text")
    with pytest.raises(NoField, match=r"give an index 0\.\.1"):
        pick_field(message, "q.2")
    assert hide_arrays(message)["q"] == "<array of 2>"
    assert truncate({"v": list(range(5)), "s": "abcdef"}, 3) == {"v": [0, 1, 2, "... 2 more"],
                                                                 "s": "abc... (3 more characters)"}
    assert pretty(message) == ["seq: 7", "q:", "  - [1, 2.5]", "  - [nan, 4]", "alarm:", "  no: 12",
                               "pw:", "  15: 1500", "name: 'a: b'"]
    assert msgspec.json.decode(json_line(message))["q"][1] == [None, 4.0]
