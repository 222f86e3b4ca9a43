"""File permissions the cell depends on: the Zenoh identity's secrets, and access to the
serial ports.

A private key, a password dictionary or a config holding a password must be the user's own
and closed to group and others (0600): Zenoh reads it as the user that runs the service,
and anyone else who can read it can act as that host. Certificates are public (the lab's
make-lab-ca writes them 0644) but must not be writable by others, or someone could swap the
CA the router is trusted by."""

from __future__ import annotations

import grp
import json
import os
import pwd
import stat
from pathlib import Path

import zenoh

from armhand.client.doctor.findings import Finding

__all__ = ["check_port_access", "check_zenoh_files"]

AREA = "files"
_TLS = "transport/link/tls"
_SECRETS = ("listen_private_key", "connect_private_key")
_PUBLIC = ("root_ca_certificate", "listen_certificate", "connect_certificate")


def _me() -> str:
    return _user(os.getuid())


def _user(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return str(uid)


def _group(gid: int) -> str:
    try:
        return grp.getgrgid(gid).gr_name
    except KeyError:
        return str(gid)


def _setting(config: zenoh.Config, key: str) -> object:
    try:
        return json.loads(config.get_json(key) or "null")
    except (zenoh.ZError, ValueError):
        return None


def _file_check(path: Path, what: str, problems, ok: str) -> Finding:
    """A file's stat: `problems(path, info, mode)` lists what is wrong with it (one Finding
    joins them), `ok` describes it when nothing is."""
    try:
        info = path.stat()
    except OSError as error:
        return Finding(AREA, str(path), "problem", f"{what}: cannot read it ({error.strerror})")
    mode = stat.S_IMODE(info.st_mode)
    wrong = problems(path, info, mode)
    if wrong:
        return Finding(AREA, str(path), "problem", f"{what}: " + "; ".join(wrong), {"mode": f"{mode:04o}"})
    return Finding(AREA, str(path), "ok", f"{what}: mode {mode:04o}, {ok}", {"mode": f"{mode:04o}"})


def _secret_problems(path: Path, info: os.stat_result, mode: int) -> list[str]:
    wrong = []
    if mode & 0o077:
        wrong.append(f"mode {mode:04o} lets group or others read it: chmod 600 {path}")
    if info.st_uid != os.getuid():
        wrong.append(f"it belongs to {_user(info.st_uid)}, not to you ({_me()}): only the user that runs the "
                     f"service should own it (run the doctor as that user, or chown it)")
    if not os.access(path, os.R_OK):
        wrong.append("you cannot read it")
    return wrong


def _public_problems(path: Path, info: os.stat_result, mode: int) -> list[str]:
    if mode & 0o022:
        return [f"mode {mode:04o} lets others change it: chmod 644 {path}"]
    if not os.access(path, os.R_OK):
        return [f"you cannot read it (mode {mode:04o}, owner {_user(info.st_uid)})"]
    return []


def _secret(path: Path, what: str) -> Finding:
    return _file_check(path, what, _secret_problems, "yours")


def _public(path: Path, what: str) -> Finding:
    return _file_check(path, what, _public_problems, "not writable by others")


def check_zenoh_files(config_path: Path | None) -> list[Finding]:
    """The Zenoh config file and the keys, certificates and password files it names."""
    if config_path is None:
        return [Finding(AREA, "zenoh config", "ok",
                        "none given (--zenoh-config): no keys, certificates or passwords to check")]
    try:
        config = zenoh.Config.from_file(str(config_path))
    except (zenoh.ZError, OSError) as error:
        return [Finding(AREA, str(config_path), "problem", f"the Zenoh config does not load: {error}")]
    findings = []
    password = _setting(config, "transport/auth/usrpwd/password")
    if password:
        findings.append(_secret(config_path, "Zenoh config holding a password"))
    else:
        findings.append(_public(config_path, "Zenoh config"))
    for name in _SECRETS:
        value = _setting(config, f"{_TLS}/{name}")
        if isinstance(value, str) and value:
            findings.append(_secret(Path(value), f"TLS private key ({name})"))
    for name in _PUBLIC:
        value = _setting(config, f"{_TLS}/{name}")
        if isinstance(value, str) and value:
            findings.append(_public(Path(value), f"TLS certificate ({name})"))
    dictionary = _setting(config, "transport/auth/usrpwd/dictionary_file")
    if isinstance(dictionary, str) and dictionary:
        findings.append(_secret(Path(dictionary), "password dictionary"))
    return findings


def check_port_access(path: str) -> Finding | None:
    """A problem when this user cannot open the port for reading and writing, with the fix."""
    try:
        info = os.stat(path)
    except OSError:
        return None  # the probe says it is missing
    if os.access(path, os.R_OK | os.W_OK):
        return None
    mode = stat.S_IMODE(info.st_mode)
    group = _group(info.st_gid)
    owner = f"{_user(info.st_uid)}:{group} {mode:04o}"
    fix = (f"add yourself to the group {group} (sudo usermod -aG {group} {_me()}, then log in again)"
           if mode & 0o060 == 0o060 else f"ask for read-write access to it (it is {owner})")
    return Finding("serial ports", path, "problem", f"you ({_me()}) cannot open it read-write ({owner}): {fix}",
                   {"mode": f"{mode:04o}", "group": group})
