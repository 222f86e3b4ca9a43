"""Access control on the router, with each authentication the deployment offers (mTLS subjects by
certificate common name, user/password subjects by user name), on the generated deploy/ files
themselves: an operator's command reaches the arm's queryable, a logger's does not; a camera
publishes on P/vision/** but not on P/arm/state. (test_attacks.py: the attacks on the cell.)"""

from __future__ import annotations

import shutil
import threading
import time

import pytest
import zenoh

from tests.deploy.deploy_helpers import DEPLOY, get_ok, host_config, localized, make_pki, usrpwd_dictionary

VARIANTS = {
    "mtls": ("router-mtls-acl.json5", "tls/"),
    "usrpwd": ("router-usrpwd-acl.json5", "tcp/"),
}


@pytest.fixture(params=list(VARIANTS))
def cell(request, router_process, zenoh_endpoint, tmp_path):
    """open(host) -> a session of that host, through an ACL router of the variant."""
    variant = request.param
    router_file, scheme = VARIANTS[variant]
    pki = password = None
    if variant == "mtls":
        if shutil.which("openssl") is None:
            pytest.skip("openssl is not installed (make-lab-ca needs it)")
        pki = make_pki(tmp_path / "pki", "router", "arm-pc", "vision-pc", "logger-pc", "alice")
        replacements = {"/etc/armhand/pki": str(pki)}
    else:
        dictionary, password = usrpwd_dictionary(tmp_path)
        replacements = {"/etc/armhand/users.txt": str(dictionary)}
    endpoint = zenoh_endpoint.replace("tcp/", scheme)
    router_process(localized(DEPLOY / "security" / router_file, tmp_path / "router.json5", replacements), endpoint)
    sessions: list[zenoh.Session] = []

    def open_host(host: str) -> zenoh.Session:
        session = zenoh.open(host_config(host, variant, tmp_path, endpoint, pki, password))
        sessions.append(session)
        return session

    yield open_host
    for session in reversed(sessions):
        session.close()


class ArmStub:
    """The arm server's side of P/arm/cmd: counts the queries that reach it."""

    def __init__(self, session: zenoh.Session) -> None:
        self.count = 0
        self.queryable = session.declare_queryable("armhand/arm/cmd", self._answer)

    def _answer(self, query: zenoh.Query) -> None:
        with query:
            self.count += 1
            query.reply(query.key_expr, b"ok")


def test_only_commanders_reach_the_arm(cell):
    arm = ArmStub(cell("arm-pc"))
    operator, logger = cell("alice"), cell("logger-pc")
    assert get_ok(operator, "armhand/arm/cmd", attempts=40) == [b"ok"]
    reached = arm.count
    assert get_ok(logger, "armhand/arm/cmd", attempts=3, timeout=0.5) == []
    assert arm.count == reached  # denied at the router: the arm never saw it
    arm.queryable.undeclare()


def test_logger_can_read(cell):
    arm_pc, logger = cell("arm-pc"), cell("logger-pc")
    got = threading.Event()
    subscriber = logger.declare_subscriber("armhand/arm/state", lambda sample: got.set())
    deadline = time.monotonic() + 5
    while not got.is_set() and time.monotonic() < deadline:
        arm_pc.put("armhand/arm/state", b"s")
        got.wait(0.05)
    subscriber.undeclare()
    assert got.is_set()


def test_camera_publishes_only_on_vision(cell):
    camera, logger = cell("vision-pc"), cell("logger-pc")
    seen: list[str] = []
    lock = threading.Lock()

    def keep(sample: zenoh.Sample) -> None:
        with lock:
            seen.append(f"{sample.key_expr}={sample.payload.to_string()}")

    subscriber = logger.declare_subscriber("armhand/**", keep)
    deadline = time.monotonic() + 5
    while not seen and time.monotonic() < deadline:  # until the subscription has reached the router
        camera.put("armhand/vision/cam1/objects", b"warmup")
        time.sleep(0.05)
    for _ in range(5):
        camera.put("armhand/arm/state", b"forged")
    camera.put("armhand/vision/cam1/objects", b"end")  # same link, sent after: when it arrives, the rest did
    deadline = time.monotonic() + 5
    while "armhand/vision/cam1/objects=end" not in seen and time.monotonic() < deadline:
        time.sleep(0.02)
    subscriber.undeclare()
    with lock:
        assert "armhand/vision/cam1/objects=end" in seen
        assert not [s for s in seen if s.startswith("armhand/arm/")], seen
