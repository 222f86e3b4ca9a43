"""`armhand router` with user/password authentication refuses to start (exit 2, saying what to
fix) while its dictionary holds the shipped template's placeholders or an empty password, or
is open to group or others; with real passwords, mode 600, it starts."""

from __future__ import annotations

import json
import subprocess

import pytest

from tests.deploy.deploy_helpers import CLI, DEPLOY, localized, usrpwd_dictionary

TEMPLATE = DEPLOY / "security" / "users.txt"


def _router(tmp_path, dictionary, endpoint, extra: dict | None = None) -> subprocess.CompletedProcess:
    config = localized(DEPLOY / "security" / "router-usrpwd-acl.json5", tmp_path / "router.json5",
                       {"/etc/armhand/users.txt": str(dictionary)})
    argv = [*CLI, "router", "--zenoh-config", str(config), "--listen", endpoint, "--no-multicast-scouting"]
    if extra:  # a user/password for the router's own login, as a lab might add
        text = config.read_text().replace('dictionary_file: "', f'user: "router", password: {json.dumps(extra)}, '
                                          'dictionary_file: "')
        config.write_text(text)
    return subprocess.run(argv, capture_output=True, text=True, timeout=60)


def test_the_shipped_template_is_refused_as_it_is(tmp_path, zenoh_endpoint):
    result = _router(tmp_path, TEMPLATE, zenoh_endpoint)
    assert result.returncode == 2, result.stdout + result.stderr
    assert str(TEMPLATE) in result.stderr and "ready" not in result.stdout


def test_template_placeholders_are_refused_naming_the_users(tmp_path, zenoh_endpoint):
    copy = localized(TEMPLATE, tmp_path / "users.txt", {})
    copy.chmod(0o600)  # private: only the placeholders are wrong
    result = _router(tmp_path, copy, zenoh_endpoint)
    assert result.returncode == 2
    assert "placeholder" in result.stderr and "alice" in result.stderr and "coordinator" in result.stderr


def test_an_empty_password_is_refused(tmp_path, zenoh_endpoint):
    dictionary, _ = usrpwd_dictionary(tmp_path)
    dictionary.write_text(dictionary.read_text() + "carol:\n")
    result = _router(tmp_path, dictionary, zenoh_endpoint)
    assert result.returncode == 2 and "carol" in result.stderr, result.stderr


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o620])
def test_a_dictionary_open_to_others_is_refused_with_the_mode_to_set(tmp_path, zenoh_endpoint, mode):
    dictionary, _ = usrpwd_dictionary(tmp_path)
    dictionary.chmod(mode)
    result = _router(tmp_path, dictionary, zenoh_endpoint)
    assert result.returncode == 2 and f"chmod 600 {dictionary}" in result.stderr, result.stderr


def test_a_placeholder_for_the_routers_own_login_is_refused(tmp_path, zenoh_endpoint):
    dictionary, _ = usrpwd_dictionary(tmp_path)
    result = _router(tmp_path, dictionary, zenoh_endpoint, extra="change-me-router")
    assert result.returncode == 2 and "own login" in result.stderr, result.stderr


def test_real_private_passwords_start(router_process, tmp_path, zenoh_endpoint):
    dictionary, _ = usrpwd_dictionary(tmp_path)
    config = localized(DEPLOY / "security" / "router-usrpwd-acl.json5", tmp_path / "router.json5",
                       {"/etc/armhand/users.txt": str(dictionary)})
    router = router_process(config, zenoh_endpoint)
    assert any(line.startswith("ready") for line in router.lines)
