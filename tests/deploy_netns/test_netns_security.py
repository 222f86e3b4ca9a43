"""Multi-host, with the secured router (deploy/security/router-mtls-acl.json5):
mutual TLS keeps out a host without a lab certificate, and the access-control list keeps an
authenticated monitor (D, logger-pc) and a camera (vision-pc) from commanding the arm."""

from __future__ import annotations

import json
import time

import pytest

from tests.deploy_netns.netns_cell import ARM_EVENT, ARM_STATE, events, operator_ok, states, wait_still
from tests.deploy_netns.netns_lab import DEPLOY, OPERATOR
from tests.deploy_netns.netns_process import run_once

pytestmark = pytest.mark.cell

NO_SERVICE = 3  # `armhand arm` exit status: nothing answered (what a refused query looks like)


@pytest.fixture(scope="module")
def foreign_pki(tmp_path_factory):
    """The operator's certificate from another CA: right name, wrong signer."""
    directory = tmp_path_factory.mktemp("foreign-pki")
    run_once([str(DEPLOY / "pki" / "make-lab-ca"), str(directory), OPERATOR], timeout=60).check_returncode()
    return directory


def probe(lab, overrides: dict) -> dict:
    result = lab.python("c", "netns_session_probe.py", str(lab.host_config(OPERATOR)), json.dumps(overrides))
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_only_a_host_with_a_lab_certificate_opens_a_session(healthy_lab, foreign_pki):
    lab = healthy_lab
    with_certificate = probe(lab, {})
    assert with_certificate == {"opened": True, "routers": 1}
    no_certificate = probe(lab, {"transport/link/tls/connect_certificate": None,
                                 "transport/link/tls/connect_private_key": None})
    assert no_certificate["opened"] is False, no_certificate
    foreign = probe(lab, {"transport/link/tls/connect_certificate": str(foreign_pki / f"{OPERATOR}.crt"),
                          "transport/link/tls/connect_private_key": str(foreign_pki / f"{OPERATOR}.key")})
    assert foreign["opened"] is False, foreign


def _unchanged_after(lab, since: int, before: dict, quiet_s: float = 1.0) -> list[dict]:
    """Arm states from `since` on, once `quiet_s` has passed; asserts the arm stood still."""
    time.sleep(quiet_s)
    after = states(lab, ARM_STATE, since)
    assert after, "no arm state reached D meanwhile"
    assert not any(s["moving"] for s in after)
    drift = max(abs(a - b) for s in after for a, b in zip(s["q"], before["q"], strict=False))
    assert drift < 0.01, f"the arm moved {drift:.3f} deg"
    return after


def test_authenticated_monitor_cannot_move_the_arm(healthy_lab):
    lab = healthy_lab
    before = wait_still(lab)
    target = [q + 15 for q in before["q"]]
    since = lab.d_watch.mark()
    refused = lab.armhand("d", "logger-pc", "arm", "mvj", *map(str, target))
    assert refused.returncode == NO_SERVICE, (refused.returncode, refused.stdout, refused.stderr)
    _unchanged_after(lab, since, before)
    # The query was dropped at the router: the arm server never saw it (it reports every
    # command it takes or refuses on P/arm/event).
    assert not [e for e in events(lab, ARM_EVENT, since) if e.get("op") == "mvj"]


def test_camera_cannot_query_the_arm_but_the_operator_can(healthy_lab):
    lab = healthy_lab
    before = wait_still(lab)
    since = lab.d_watch.mark()
    # ovrd leaves a trace in every ArmState: had the camera's query arrived, D would see 37.
    camera = lab.armhand("c", "vision-pc", "arm", "ovrd", "37")
    assert camera.returncode == NO_SERVICE, (camera.returncode, camera.stdout, camera.stderr)
    after = _unchanged_after(lab, since, before)
    assert {s["ovrd"] for s in after} == {before["ovrd"]}
    assert not [e for e in events(lab, ARM_EVENT, since) if e.get("op") == "ovrd"]
    # Same host, same command, the operator's certificate: it goes through (and is undone).
    operator_ok(lab, "arm", "ovrd", "37")
    operator_ok(lab, "arm", "ovrd", str(before["ovrd"]))
    assert 37 in {s["ovrd"] for s in states(lab, ARM_STATE, since)}
