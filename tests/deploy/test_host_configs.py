"""deploy/hosts/* and deploy/people/*: every identity of the roster has its Zenoh configs, each
loads with zenoh.Config.from_file and has the properties the deployment relies on (its own
certificate or user name); every services.toml parses and names only services and keys that
the services really read (the keys are taken from the serve commands' own flags, so a renamed
flag makes this fail instead of a silently ignored setting)."""

from __future__ import annotations

import argparse
import importlib
import json
import tomllib

import pytest
import zenoh

from armhand.cell.up_command import SERVICES
from tests.deploy.deploy_helpers import DEPLOY, config_file, roster

ROSTER = roster()
PEOPLE = tuple(ROSTER["people"])
PROGRAMS = tuple(ROSTER["identities"])
HOSTS = tuple(n for n, e in ROSTER["identities"].items() if e.get("host", n) == n)  # machines
VARIANTS = ("lan", "routed", "mtls", "usrpwd")
CASES = [(i, v) for i in PROGRAMS + PEOPLE for v in VARIANTS]
SERVE_MODULES = {
    "arm": "armhand.arm.serve_command",
    "hand": "armhand.hand.serve_command",
    "kin": "armhand.kinservice.serve_command",
    "coord": "armhand.coordinator.serve_command",
}


def _known_keys(service: str) -> set[str]:
    """The [service] table keys: the serve command's own flags (settings_from_args mirrors them)."""
    parser = argparse.ArgumentParser()
    importlib.import_module(SERVE_MODULES[service]).add_arguments(parser)
    return {action.dest for action in parser._actions if action.dest != "help"}


def _get(config: zenoh.Config, key: str):
    return json.loads(config.get_json(key))


def test_every_machine_has_its_files_and_a_second_identity_its_own_folder():
    assert sorted(p.name for p in (DEPLOY / "hosts").iterdir()) == sorted(HOSTS)
    for host in HOSTS:
        others = {n for n, e in ROSTER["identities"].items() if e.get("host", n) == host and n != host}
        assert {p.name for p in (DEPLOY / "hosts" / host).iterdir()} == {
            "services.toml", *(f"{v}.json5" for v in VARIANTS), *others}
        for other in others:  # the coordinator on arm-pc: its own certificate, its own files
            assert {p.name for p in (DEPLOY / "hosts" / host / other).iterdir()} == {"mtls.json5", "usrpwd.json5"}
    assert {p.name for p in (DEPLOY / "people").iterdir()} == {*PEOPLE, "lan.json5", "routed.json5"}


@pytest.mark.parametrize(("identity", "variant"), CASES, ids=[f"{i}-{v}" for i, v in CASES])
def test_zenoh_config_loads_and_detects_a_vanished_host_fast(identity, variant):
    config = zenoh.Config.from_file(str(config_file(identity, variant)))
    lease_ms, keep_alive = _get(config, "transport/link/tx/lease"), _get(config, "transport/link/tx/keep_alive")
    # A lease of 1000 ms notices a frozen host in about 0.8 s: inside the 1.5 s budget.
    assert lease_ms <= 1000 and keep_alive >= 3
    if variant == "lan":
        assert _get(config, "mode") == "peer" and _get(config, "scouting/multicast/enabled") is True
        return
    # Behind the router every host is a client: a peer could be reached directly, around the ACL.
    assert _get(config, "mode") == "client"
    assert _get(config, "scouting/multicast/enabled") is False
    endpoints = _get(config, "connect/endpoints")
    assert endpoints and all("router.lab" in e for e in endpoints)
    if variant == "mtls":
        assert all(e.startswith("tls/") for e in endpoints)
        tls = _get(config, "transport/link/tls")
        assert tls["connect_certificate"] == f"/etc/armhand/pki/{identity}.crt"
        assert tls["connect_private_key"] == f"/etc/armhand/pki/{identity}.key"
        assert tls["root_ca_certificate"].endswith("/ca.crt") and tls["verify_name_on_connect"] is True
        assert tls["enable_mtls"] is True  # else the client presents no certificate and is refused
    if variant == "usrpwd":
        assert _get(config, "transport/auth/usrpwd/user") == identity


@pytest.mark.parametrize("host", HOSTS)
def test_services_toml_names_known_services_and_keys(host):
    with open(DEPLOY / "hosts" / host / "services.toml", "rb") as f:
        document = tomllib.load(f)
    assert set(document) <= {"up", *SERVE_MODULES}, f"unknown tables {set(document) - {'up', *SERVE_MODULES}}"
    services = document["up"]["services"]  # always explicit: a missing list means "every service"
    assert set(services) <= set(SERVICES) and set(document["up"]) == {"services"}
    for service in SERVE_MODULES:
        unknown = set(document.get(service, {})) - _known_keys(service)
        assert not unknown, f"[{service}] has keys no service reads: {unknown}"
    for device in ("arm", "hand"):
        if device in services:
            assert document[device]["port"], f"{host} runs {device} but names no serial port"


@pytest.mark.parametrize("host", HOSTS)
def test_services_toml_runs_what_the_roster_says_the_machine_serves(host):
    with open(DEPLOY / "hosts" / host / "services.toml", "rb") as f:
        services = set(tomllib.load(f)["up"]["services"])
    served = {s for n, e in ROSTER["identities"].items() if e.get("host", n) == host for s in e.get("serves", [])}
    assert services == served
