"""Where an identity comes from (the Zenoh config's certificate CN or user name, --identity,
env ARMHAND_IDENTITY), when a server requires one, and the identity keys themselves."""

from __future__ import annotations

import argparse
import base64
import json
import shutil
import subprocess
from pathlib import Path

import pytest
import zenoh

from armhand.runtime.identity import ENV, config_is_secured, identity_from_config, resolve
from armhand.runtime.zenoh_config import (
    add_arguments,
    add_require_identity_argument,
    identity_from_args,
    require_identity_from_args,
)
from armhand.schemas import KeySpace
from armhand.schemas.keys import check_identity

needs_openssl = pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl is not installed")


def certificate(tmp_path: Path, cn: str) -> tuple[Path, Path]:
    """A self-signed client certificate with subject CN `cn`, made by openssl."""
    stem = "".join(c if c.isalnum() else "_" for c in cn)
    cert, key = tmp_path / f"{stem}.pem", tmp_path / f"{stem}.key"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                    "-keyout", str(key), "-out", str(cert), "-subj", f"/O=armhand lab/CN={cn}", "-days", "2"],
                   check=True, capture_output=True)
    return cert, key


def mtls_config(cert: Path, key: Path, *, enabled: bool = True) -> zenoh.Config:
    return zenoh.Config.from_json5(json.dumps({
        "mode": "client",
        "connect": {"endpoints": ["tls/router.lab:7447"]},
        "transport": {"link": {"tls": {"enable_mtls": enabled, "root_ca_certificate": str(cert),
                                       "connect_certificate": str(cert), "connect_private_key": str(key)}}},
    }))


def usrpwd_config(user: str) -> zenoh.Config:
    return zenoh.Config.from_json5(
        json.dumps({"transport": {"auth": {"usrpwd": {"user": user, "password": "s3cret-9f"}}}})
    )


@needs_openssl
def test_identity_is_the_certificate_cn_under_mtls(tmp_path):
    cert, key = certificate(tmp_path, "alice")
    config = mtls_config(cert, key)
    assert identity_from_config(config) == "alice"
    assert config_is_secured(config)
    # mTLS off: the certificate authenticates nobody, so there is no identity.
    plain = mtls_config(cert, key, enabled=False)
    assert identity_from_config(plain) is None and not config_is_secured(plain)


@needs_openssl
def test_identity_from_an_inline_certificate(tmp_path):
    cert, _key = certificate(tmp_path, "coordinator")
    config = zenoh.Config()
    config.insert_json5("transport/link/tls/enable_mtls", "true")
    config.insert_json5(
        "transport/link/tls/connect_certificate_base64", json.dumps(base64.b64encode(cert.read_bytes()).decode())
    )
    assert identity_from_config(config) == "coordinator"


@needs_openssl
def test_a_cn_that_is_not_one_key_chunk_is_refused_clearly(tmp_path):
    cert, key = certificate(tmp_path, "Lab Operator")
    with pytest.raises(ValueError, match="'Lab Operator' is not one key chunk"):
        identity_from_config(mtls_config(cert, key))
    with pytest.raises(ValueError, match="cannot read the client certificate"):
        identity_from_config(mtls_config(tmp_path / "missing.pem", key))


@needs_openssl
def test_the_user_name_wins_over_the_certificate(tmp_path):
    cert, key = certificate(tmp_path, "alice")
    config = mtls_config(cert, key)
    config.insert_json5("transport/auth/usrpwd/user", json.dumps("bob"))
    assert identity_from_config(config) == "bob"


def test_identity_is_the_user_name_under_user_password():
    config = usrpwd_config("operator-2")
    assert identity_from_config(config) == "operator-2"
    assert config_is_secured(config)
    assert identity_from_config(zenoh.Config()) is None and not config_is_secured(zenoh.Config())
    with pytest.raises(ValueError, match="not one key chunk"):
        identity_from_config(usrpwd_config("bob/arm"))


def test_explicit_beats_env_beats_config(monkeypatch):
    config = usrpwd_config("from-config")
    monkeypatch.delenv(ENV, raising=False)
    assert resolve(None, config) == "from-config"
    assert resolve(None, zenoh.Config()) is None
    monkeypatch.setenv(ENV, "from-env")
    assert resolve(None, config) == "from-env"
    assert resolve("explicit", config) == "explicit"
    with pytest.raises(ValueError, match="not one key chunk"):
        resolve("*", config)  # a wildcard is nobody


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    add_require_identity_argument(parser, "arm")
    return parser


def test_identity_flag_and_env(monkeypatch, tmp_path):
    monkeypatch.setenv(ENV, "carol")
    args = _parser().parse_args([])
    assert args.identity == "carol" and identity_from_args(args) == "carol"
    args = _parser().parse_args(["--identity", "dave"])
    assert identity_from_args(args) == "dave"
    monkeypatch.delenv(ENV)
    config_file = tmp_path / "usrpwd.json5"
    config_file.write_text(json.dumps({"transport": {"auth": {"usrpwd": {"user": "erin", "password": "x7-long"}}}}))
    assert identity_from_args(_parser().parse_args(["--zenoh-config", str(config_file)])) == "erin"
    assert identity_from_args(_parser().parse_args([])) is None


def test_require_identity_follows_flag_then_settings_then_the_config(tmp_path):
    secured = tmp_path / "usrpwd.json5"
    secured.write_text(json.dumps({"transport": {"auth": {"usrpwd": {"user": "arm-pc", "password": "x7-long"}}}}))
    parser = _parser()
    assert require_identity_from_args(parser.parse_args([]), {}) is False  # unsecured: nothing changes
    assert require_identity_from_args(parser.parse_args(["--zenoh-config", str(secured)]), {}) is True
    assert (
        require_identity_from_args(parser.parse_args(["--zenoh-config", str(secured)]), {"require_identity": False})
        is False
    )
    assert require_identity_from_args(parser.parse_args([]), {"require_identity": True}) is True
    assert require_identity_from_args(parser.parse_args(["--no-require-identity", "--zenoh-config", str(secured)]),
                                      {"require_identity": True}) is False
    assert require_identity_from_args(parser.parse_args(["--require-identity"]), {"require_identity": False}) is True
    with pytest.raises(ValueError, match="require_identity must be true or false"):
        require_identity_from_args(parser.parse_args([]), {"require_identity": "yes"})


def test_identity_keys():
    keys = KeySpace("lab2/cell")
    assert keys.cmd_as("arm", "alice") == "lab2/cell/arm/cmd/as/alice"
    assert keys.cmd_as("hand", "*") == "lab2/cell/hand/cmd/as/*"
    assert keys.lease_of("alice", "run-1") == "lab2/cell/lease/alice/run-1"
    assert keys.lease_of("alice") == "lab2/cell/lease/alice/*"
    assert keys.lease("run-1") == "lab2/cell/lease/run-1"  # anonymous leases keep their key
    for bad in ("", "a b", "-x", ".hidden", "a/b", "**", "$*", "x" * 65):
        with pytest.raises(ValueError, match="identity"):
            check_identity(bad)
        with pytest.raises(ValueError):
            keys.cmd_as("arm", bad)
    with pytest.raises(ValueError, match="no identity keys for 'coord'"):
        keys.cmd_as("coord", "alice")
    assert check_identity("arm-pc.lab_2") == "arm-pc.lab_2"
