"""Helpers for the deploy tests: the repo's deploy/ folder and its roster, a router process
started with `armhand router`, and client sessions that can reach nothing but that router."""

from __future__ import annotations

import json
import os
import secrets
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import zenoh

from tests.fixtures.process_groups import OWN_GROUP, end_group

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
ROSTER = DEPLOY / "roster.toml"
CLI = [sys.executable, "-m", "armhand.client.cli.main"]


def roster() -> dict:
    with open(ROSTER, "rb") as f:
        return tomllib.load(f)


def roster_names() -> list[str]:
    """The router, the people, the programs: what make-lab-ca certifies by default."""
    doc = roster()
    return [doc["router"]["name"], *doc.get("people", {}), *doc.get("identities", {})]


def config_file(identity: str, variant: str) -> Path:
    """The generated Zenoh config of a person or program for a variant (lan, routed, mtls, usrpwd).
    The unsecured variants know no identity: a person's are shared, a second identity on a
    machine (the coordinator) uses the machine's."""
    doc = roster()
    anonymous = variant in ("lan", "routed")
    if identity in doc.get("people", {}):
        return DEPLOY / "people" / (f"{variant}.json5" if anonymous else f"{identity}/{variant}.json5")
    host = doc["identities"][identity].get("host", identity)
    folder = DEPLOY / "hosts" / host / ("" if host == identity or anonymous else identity)
    return folder / f"{variant}.json5"


def localized(source: Path, target: Path, replacements: dict[str, str]) -> Path:
    """A copy of a deploy config with lab paths/addresses replaced (e.g. /etc/armhand/pki ->
    a temporary CA), so the tests exercise the very files a lab installs."""
    text = source.read_text()
    for old, new in replacements.items():
        assert old in text, f"{source} no longer contains {old!r}: update the test's localisation"
        text = text.replace(old, new)
    target.write_text(text)
    return target


def usrpwd_dictionary(tmp: Path) -> tuple[Path, str]:
    """deploy/security/users.txt with its placeholders replaced by real passwords, mode 600 (what
    the lab installs): (path, the replacement for "change-me-" to use in the hosts' files)."""
    real = f"pw-{secrets.token_hex(8)}-"
    path = localized(DEPLOY / "security" / "users.txt", tmp / "users.txt", {"change-me-": real})
    path.chmod(0o600)
    return path, real


def client_config(endpoint: str, extra: dict[str, object] | None = None, file: Path | None = None) -> zenoh.Config:
    """Client mode, no scouting: the only way out is the router at `endpoint`."""
    config = zenoh.Config.from_file(str(file)) if file else zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    for key, value in (extra or {}).items():
        config.insert_json5(key, json.dumps(value))
    return config


class RouterProcess:
    """`armhand router` until stop(); its output lines are kept as they come (`lines`)."""

    def __init__(self, config: Path, endpoint: str) -> None:
        argv = [*CLI, "router", "--zenoh-config", str(config), "--listen", endpoint, "--no-multicast-scouting"]
        self.process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                        env=dict(os.environ, PYTHONUNBUFFERED="1"), **OWN_GROUP)
        self.lines: list[str] = []
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        try:
            self.wait_for(lambda line: line.startswith("ready"), timeout=20)
        except (RuntimeError, TimeoutError):
            self.stop()
            raise

    def _read(self) -> None:
        for line in self.process.stdout:
            with self._changed:
                self.lines.append(line)
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    def wait_for(self, predicate, timeout: float) -> str:
        """The first output line satisfying `predicate` (RuntimeError if the router exits first)."""
        deadline = time.monotonic() + timeout
        with self._changed:
            seen = 0
            while True:
                for line in self.lines[seen:]:
                    if predicate(line):
                        return line
                seen = len(self.lines)
                if self.process.poll() is not None and not self._reader.is_alive():
                    raise RuntimeError("armhand router exited:\n" + "".join(self.lines))
                if time.monotonic() > deadline:
                    raise TimeoutError(f"no such router line within {timeout} s:\n" + "".join(self.lines[-20:]))
                self._changed.wait(0.1)

    def stop(self) -> int:
        end_group(self.process, timeout=10)
        self._reader.join(timeout=5)
        return self.process.returncode


def make_pki(directory: Path, *names: str) -> Path:
    """deploy/pki/make-lab-ca into `directory` (the script the lab runs, not a test double)."""
    subprocess.run([str(DEPLOY / "pki" / "make-lab-ca"), str(directory), *names], check=True, capture_output=True)
    return directory


def host_config_file(identity: str, variant: str, tmp: Path, endpoint: str, pki: Path | None = None,
                     password: str | None = None) -> Path:
    """The generated config of `identity` pointed at a loopback router, a test CA and (usrpwd)
    the real password prefix of usrpwd_dictionary."""
    address = endpoint.split("/", 1)[1]
    source = config_file(identity, variant)
    text = source.read_text()
    replacements = {old: address for old in ("router.lab:7447", "router.lab:7448") if old in text}
    if pki is not None:
        replacements["/etc/armhand/pki"] = str(pki)
    if password is not None:
        replacements["change-me-"] = password
    return localized(source, tmp / f"{identity}.{variant}.json5", replacements)


def host_config(identity: str, variant: str, tmp: Path, endpoint: str, pki: Path | None = None,
                password: str | None = None) -> zenoh.Config:
    return zenoh.Config.from_file(str(host_config_file(identity, variant, tmp, endpoint, pki, password)))


def get_ok(session: zenoh.Session, key: str, attempts: int = 1, timeout: float = 1.0, payload: bytes | None = None
           ) -> list[bytes]:
    """The ok replies' payloads; retried while a fresh queryable's declaration is still on its way."""
    for _ in range(attempts):
        replies = [r.ok.payload.to_bytes() for r in session.get(key, payload=payload, timeout=timeout)
                   if r.ok is not None]
        if replies:
            return replies
        time.sleep(0.05)
    return []
