"""mTLS with the lab CA from deploy/pki/make-lab-ca and the deploy/security/router-mtls-acl.json5
router: a host with its CA-signed certificate opens a session, a host without a certificate or
with one from another CA cannot."""

from __future__ import annotations

import json
import shutil

import pytest
import zenoh

from tests.deploy.deploy_helpers import DEPLOY, host_config, localized, make_pki

pytestmark = pytest.mark.skipif(
    shutil.which("openssl") is None, reason="openssl is not installed (make-lab-ca needs it)"
)


@pytest.fixture
def tls_router(router_process, zenoh_endpoint, tmp_path):
    pki = make_pki(tmp_path / "pki", "router", "alice")
    config = localized(
        DEPLOY / "security" / "router-mtls-acl.json5", tmp_path / "router.json5", {"/etc/armhand/pki": str(pki)}
    )
    endpoint = zenoh_endpoint.replace("tcp/", "tls/")
    router_process(config, endpoint)
    return endpoint, pki


def test_host_with_lab_certificate_connects(tls_router, tmp_path):
    endpoint, pki = tls_router
    with zenoh.open(host_config("alice", "mtls", tmp_path, endpoint, pki)) as session:
        assert session.info.routers_zid()


def test_host_without_certificate_is_refused(tls_router, tmp_path):
    endpoint, pki = tls_router
    config = host_config("alice", "mtls", tmp_path, endpoint, pki)
    # Trusts the router (knows the CA) but presents no certificate of its own.
    config.insert_json5("transport/link/tls/connect_certificate", "null")
    config.insert_json5("transport/link/tls/connect_private_key", "null")
    with pytest.raises(zenoh.ZError):
        zenoh.open(config).close()


def test_host_with_foreign_certificate_is_refused(tls_router, tmp_path):
    endpoint, pki = tls_router
    foreign = make_pki(tmp_path / "foreign", "alice")  # same name, another CA
    config = host_config("alice", "mtls", tmp_path, endpoint, pki)
    config.insert_json5("transport/link/tls/connect_certificate", json.dumps(str(foreign / "alice.crt")))
    config.insert_json5("transport/link/tls/connect_private_key", json.dumps(str(foreign / "alice.key")))
    with pytest.raises(zenoh.ZError):
        zenoh.open(config).close()


def test_make_lab_ca_reuses_its_ca(tmp_path):
    pki = make_pki(tmp_path / "pki", "router")
    ca = (pki / "ca.crt").read_bytes()
    make_pki(pki, "vision-pc")  # a host added later: the CA (and so every other cert) stays valid
    assert (pki / "ca.crt").read_bytes() == ca and (pki / "router.crt").exists() and (pki / "vision-pc.crt").exists()
