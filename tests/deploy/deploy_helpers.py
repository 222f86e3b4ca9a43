"""Helpers for the deploy tests: the repo's deploy/ folder, a router process started with
`armhand router`, and client sessions that can reach nothing but that router."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import zenoh

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
CLI = [sys.executable, "-m", "armhand.client.cli.main"]


def localized(source: Path, target: Path, replacements: dict[str, str]) -> Path:
    """A copy of a deploy config with lab paths/addresses replaced (e.g. /etc/armhand/pki ->
    a temporary CA), so the tests exercise the very files a lab installs."""
    text = source.read_text()
    for old, new in replacements.items():
        text = text.replace(old, new)
    target.write_text(text)
    return target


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
    def __init__(self, config: Path, endpoint: str) -> None:
        argv = [*CLI, "router", "--zenoh-config", str(config), "--listen", endpoint, "--no-multicast-scouting"]
        self.process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                        env=dict(os.environ, PYTHONUNBUFFERED="1"))
        self.lines: list[str] = []
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            line = self.process.stdout.readline()
            if not line:
                raise RuntimeError("armhand router exited:\n" + "".join(self.lines))
            self.lines.append(line)
            if line.startswith("ready"):
                return
        raise RuntimeError("armhand router did not get ready:\n" + "".join(self.lines))

    def stop(self) -> int:
        if self.process.poll() is None:
            self.process.terminate()
        try:
            rest, _ = self.process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            rest, _ = self.process.communicate()
        self.lines.append(rest or "")
        return self.process.returncode


def make_pki(directory: Path, *hosts: str) -> Path:
    """deploy/pki/make-lab-ca into `directory` (the script the lab runs, not a test double)."""
    subprocess.run([str(DEPLOY / "pki" / "make-lab-ca"), str(directory), *hosts], check=True, capture_output=True)
    return directory


def host_config(host: str, variant: str, tmp: Path, endpoint: str, pki: Path | None = None) -> zenoh.Config:
    """deploy/hosts/<host>/<variant>.json5 pointed at a loopback router and a test CA."""
    address = endpoint.split("/", 1)[1]
    replacements = {"router.lab:7447": address, "router.lab:7448": address}
    if pki is not None:
        replacements["/etc/armhand/pki"] = str(pki)
    path = localized(DEPLOY / "hosts" / host / f"{variant}.json5", tmp / f"{host}.{variant}.json5", replacements)
    return zenoh.Config.from_file(str(path))


def get_ok(session: zenoh.Session, key: str, attempts: int = 1, timeout: float = 1.0) -> list[bytes]:
    """The ok replies' payloads; retried while a fresh queryable's declaration is still on its way."""
    for _ in range(attempts):
        replies = [r.ok.payload.to_bytes() for r in session.get(key, timeout=timeout) if r.ok is not None]
        if replies:
            return replies
        time.sleep(0.05)
    return []
