"""The doctor's file checks: the secrets a Zenoh config names (private keys, a password in the
config itself, the router's password dictionary) are the user's own and 0600; certificates
are not writable by others."""

from __future__ import annotations

import json
import os

import pytest

from armhand.client.doctor.permissions import check_zenoh_files


def _file(path, mode: int, text: str = "x") -> str:
    path.write_text(text)
    path.chmod(mode)
    return str(path)


def _mtls_config(tmp_path, key_mode: int, cert_mode: int) -> tuple:
    key = _file(tmp_path / "hand-pc.key", key_mode)
    cert = _file(tmp_path / "hand-pc.crt", cert_mode)
    ca = _file(tmp_path / "ca.crt", 0o644)
    config = tmp_path / "mtls.json5"
    tls = {"root_ca_certificate": ca, "connect_certificate": cert, "connect_private_key": key, "enable_mtls": True}
    _file(config, 0o644, json.dumps({"mode": "client", "transport": {"link": {"tls": tls}}}))  # JSON is json5
    return config, key, cert, ca


def test_keys_0600_and_certificates_readable_are_fine(tmp_path):
    config, key, cert, ca = _mtls_config(tmp_path, 0o600, 0o644)
    findings = {f.subject: f for f in check_zenoh_files(config)}
    assert set(findings) == {str(config), key, cert, ca}
    assert all(f.status == "ok" for f in findings.values()), findings
    assert findings[key].message == "TLS private key (connect_private_key): mode 0600, yours"


def test_an_open_key_and_a_writable_certificate_are_problems(tmp_path):
    config, key, cert, _ = _mtls_config(tmp_path, 0o644, 0o666)
    findings = {f.subject: f for f in check_zenoh_files(config)}
    assert findings[key].status == "problem"
    assert f"mode 0644 lets group or others read it: chmod 600 {key}" in findings[key].message
    assert findings[cert].status == "problem" and f"lets others change it: chmod 644 {cert}" in findings[cert].message


def test_a_password_in_the_config_makes_it_a_secret_and_a_missing_key_a_problem(tmp_path):
    dictionary = _file(tmp_path / "users.txt", 0o640, "hand-pc:secret\n")
    config = tmp_path / "usrpwd.json5"
    usrpwd = {"user": "hand-pc", "password": "secret", "dictionary_file": dictionary}
    tls = {"connect_private_key": str(tmp_path / "absent.key")}
    transport = {"auth": {"usrpwd": usrpwd}, "link": {"tls": tls}}
    _file(config, 0o644, json.dumps({"mode": "client", "transport": transport}))
    findings = {f.subject: f for f in check_zenoh_files(config)}
    assert findings[str(config)].status == "problem"
    assert findings[str(config)].message.startswith("Zenoh config holding a password: mode 0644")
    assert findings[dictionary].status == "problem" and "chmod 600" in findings[dictionary].message
    absent = findings[str(tmp_path / "absent.key")]
    assert absent.status == "problem" and "cannot read it (No such file or directory)" in absent.message


@pytest.mark.skipif(os.getuid() != 0, reason="giving a file to another user needs root")
def test_a_key_of_another_user(tmp_path):
    config, key, _, _ = _mtls_config(tmp_path, 0o600, 0o644)
    os.chown(key, 65534, -1)
    finding = {f.subject: f for f in check_zenoh_files(config)}[key]
    assert finding.status == "problem" and "not to you" in finding.message


def test_no_config_and_a_broken_one(tmp_path):
    assert [f.status for f in check_zenoh_files(None)] == ["ok"]
    broken = tmp_path / "broken.json5"
    broken.write_text("{ mode: ")
    [finding] = check_zenoh_files(broken)
    assert finding.status == "problem" and finding.message.startswith("the Zenoh config does not load")
