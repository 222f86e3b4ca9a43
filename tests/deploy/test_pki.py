"""deploy/pki/make-lab-ca: keys (the CA's too) mode 600 and certificates 644 whatever the umask;
it refuses to put the CA where lab hosts read their configuration; only the router's
certificate is a server certificate with the router's names, every other one is clientAuth
only with CN = its identity, so a host certificate installed as the router's is refused by
every client while the real one works."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
from pathlib import Path

import pytest
import zenoh

from tests.deploy.deploy_helpers import DEPLOY, host_config, localized, roster_names

pytestmark = pytest.mark.skipif(
    shutil.which("openssl") is None, reason="openssl is not installed (make-lab-ca needs it)"
)
MAKE_LAB_CA = DEPLOY / "pki" / "make-lab-ca"


def _run(*args: str, umask: int | None = None) -> subprocess.CompletedProcess:
    argv = [str(MAKE_LAB_CA), *args]
    if umask is not None:  # what a careless shell profile gives the script
        argv = ["sh", "-c", f'umask {umask:03o}; exec "$@"', "sh", *argv]
    return subprocess.run(argv, capture_output=True, text=True, timeout=120)


def _extension(cert: Path, name: str) -> str:
    return subprocess.run(["openssl", "x509", "-in", str(cert), "-noout", "-ext", name],
                          capture_output=True, text=True, check=True).stdout


@pytest.fixture(scope="module")
def pki(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("pki") / "lab"
    result = _run(str(directory), umask=0)
    assert result.returncode == 0, result.stderr
    return directory


def test_every_roster_name_gets_a_certificate_keys_600_certificates_644(pki):
    for name in roster_names():
        assert stat.S_IMODE((pki / f"{name}.key").stat().st_mode) == 0o600, name
        assert stat.S_IMODE((pki / f"{name}.crt").stat().st_mode) == 0o644, name
    assert stat.S_IMODE((pki / "ca.key").stat().st_mode) == 0o600
    assert stat.S_IMODE((pki / "ca.crt").stat().st_mode) == 0o644


def test_only_the_router_is_a_server_and_every_cn_is_its_identity(pki):
    router = _extension(pki / "router.crt", "extendedKeyUsage,subjectAltName")
    assert "TLS Web Server Authentication" in router
    for name in ("DNS:router", "DNS:router.lab", "DNS:localhost", "IP Address:127.0.0.1"):
        assert name in router, router
    for name in roster_names()[1:]:
        usage = _extension(pki / f"{name}.crt", "extendedKeyUsage")
        assert "TLS Web Client Authentication" in usage and "Server" not in usage, (name, usage)
        assert "Subject Alternative Name" not in _extension(pki / f"{name}.crt", "subjectAltName"), name
        subject = subprocess.run(["openssl", "x509", "-in", str(pki / f"{name}.crt"), "-noout", "-subject"],
                                 capture_output=True, text=True, check=True).stdout
        assert subject.strip().replace(" ", "") == f"subject=CN={name}"


def test_extra_router_names_from_the_environment(tmp_path):
    env = dict(os.environ, ARMHAND_PKI_SAN="IP:192.168.1.10")
    subprocess.run([str(MAKE_LAB_CA), str(tmp_path), "router", "alice"], check=True, capture_output=True, env=env)
    assert "192.168.1.10" in _extension(tmp_path / "router.crt", "subjectAltName")
    assert "192.168.1.10" not in _extension(tmp_path / "alice.crt", "subjectAltName")


@pytest.mark.parametrize("target", ["/etc/armhand/pki", "/etc", "/opt/armhand/pki", "/usr/local/share/armhand",
                                    "/srv/pki", "/var/lib/armhand/pki"])
def test_refuses_to_put_the_ca_where_hosts_read(target):
    existed = Path(target).exists()
    result = _run(target)
    assert result.returncode == 2
    assert "refusing" in result.stderr and "~/armhand-pki" in result.stderr, result.stderr
    assert Path(target).exists() == existed  # nothing was created
    if not existed:
        assert not Path(target).exists()


def test_refuses_a_link_into_etc(tmp_path):
    link = tmp_path / "looks-private"
    link.symlink_to("/etc")
    result = _run(str(link / "armhand" / "pki"))
    assert result.returncode == 2 and "/etc/armhand/pki" in result.stderr, result.stderr


@pytest.mark.parametrize("verify_name", [True, False])
def test_a_host_certificate_cannot_serve_as_the_router(pki, router_process, zenoh_endpoint, tmp_path, verify_name):
    endpoint = zenoh_endpoint.replace("tcp/", "tls/")
    source = DEPLOY / "security" / "router-mtls-acl.json5"
    forged = localized(source, tmp_path / "forged-router.json5", {
        "/etc/armhand/pki/router.": f"{pki}/arm-pc.", "/etc/armhand/pki": str(pki)})
    router = router_process(forged, endpoint)
    config = host_config("alice", "mtls", tmp_path, endpoint, pki)
    # Without the name check only the certificate's usage (clientAuth, no serverAuth) refuses it.
    config.insert_json5("transport/link/tls/verify_name_on_connect", json.dumps(verify_name))
    with pytest.raises(zenoh.ZError):
        zenoh.open(config).close()
    router.stop()
    real = localized(source, tmp_path / "router.json5", {"/etc/armhand/pki": str(pki)})
    router_process(real, endpoint)
    config = host_config("alice", "mtls", tmp_path, endpoint, pki)
    config.insert_json5("transport/link/tls/verify_name_on_connect", json.dumps(verify_name))
    with zenoh.open(config) as session:
        assert session.info.routers_zid()
