"""`armhand router` with deploy/router.json5: two client-mode sessions that can reach only the
router exchange a query and a reply through it, and SIGTERM closes the router cleanly."""

from __future__ import annotations

import json

import pytest
import zenoh

from tests.deploy.deploy_helpers import DEPLOY, client_config


def test_router_config_is_router_with_admin_space_and_short_lease():
    config = zenoh.Config.from_file(str(DEPLOY / "router.json5"))
    assert json.loads(config.get_json("mode")) == "router"
    assert json.loads(config.get_json("adminspace/enabled")) is True
    assert json.loads(config.get_json("transport/link/tx/lease")) <= 1000
    endpoints = json.loads(config.get_json("listen/endpoints"))
    assert endpoints and all(e.split("/")[0] in ("tcp", "tls") for e in endpoints)


def test_clients_meet_through_the_router(router_process, zenoh_endpoint):
    router = router_process(DEPLOY / "router.json5", zenoh_endpoint)
    assert any(zenoh_endpoint in line for line in router.lines), router.lines  # it prints its endpoints

    server = zenoh.open(client_config(zenoh_endpoint))
    caller = zenoh.open(client_config(zenoh_endpoint))
    try:
        assert server.info.routers_zid() and not server.info.peers_zid()

        def answer(query: zenoh.Query) -> None:
            with query:
                query.reply(query.key_expr, b"pong:" + query.payload.to_bytes())

        queryable = server.declare_queryable("armhand/test/ping", answer)
        replies = []
        for _ in range(50):  # the queryable's declaration travels through the router first
            replies = [r for r in caller.get("armhand/test/ping", payload=b"1", timeout=2.0) if r.ok is not None]
            if replies:
                break
        assert [r.ok.payload.to_bytes() for r in replies] == [b"pong:1"]
        queryable.undeclare()
    finally:
        caller.close()
        server.close()

    assert router.stop() == 0
    assert "router closed" in "".join(router.lines)


@pytest.mark.parametrize("path", sorted(DEPLOY.rglob("*.json5")), ids=lambda p: str(p.relative_to(DEPLOY)))
def test_every_deploy_json5_loads(path):
    zenoh.Config.from_file(str(path))  # the parser zenohd uses too (zenoh-config)
