"""The lab of the unit tests: hosts (folders standing for their roots) holding the deploy
folder's own config files pointed at a loopback router, device simulators whose ptys are owned
like serial ports, and a test session's view of who is alive. Every process started here is
stopped by close()."""

from __future__ import annotations

import grp
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import msgspec
import zenoh

from tests.deploy.deploy_helpers import CLI, DEPLOY, client_config
from tests.fixtures.zenoh_helpers import free_port
from tests.units.service_user import install_bin, service_user
from tests.units.unit_files import load
from tests.units.unit_process import Host, ServiceProcess, wait_until

P = "armhand"


def localized(source: Path, target: Path, replacements: dict[str, str], optional: dict[str, str] | None = None) -> Path:
    """A deploy file for this lab; a replacement the file no longer needs fails loudly."""
    text = source.read_text()
    for old, new in replacements.items():
        assert old in text, f"{source} has no {old!r} any more: update the unit tests' localization"
        text = text.replace(old, new)
    for old, new in (optional or {}).items():
        text = text.replace(old, new)
    target.write_text(text)
    target.chmod(0o644)
    return target


class Simulator:
    """`armhand sim cr1|ssc32 --link PATH` as root; its pty made a serial port: root:dialout 0660."""

    def __init__(self, kind: str, link: Path):
        self.kind, self.link = kind, link
        self.process = subprocess.Popen([*CLI, "sim", kind, "--link", str(link)], stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True)
        self.output: list[str] = []
        threading.Thread(target=lambda: self.output.extend(self.process.stdout), daemon=True).start()

    def ready(self, timeout: float = 60.0) -> None:
        """Wait for its pty, then give the pty to root:dialout 0660."""
        wait_until(lambda: self.link.is_symlink() or self.process.poll() is not None, timeout, f"sim {self.kind}")
        assert self.process.poll() is None, f"armhand sim {self.kind} exited: {''.join(self.output)}"
        device = os.path.realpath(self.link)
        os.chown(device, 0, grp.getgrnam("dialout").gr_gid)
        os.chmod(device, 0o660)

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


class AliveWatch:
    """P/alive/* as a test session sees it (with history: tokens already there count)."""

    def __init__(self, session: zenoh.Session):
        self.alive: set[str] = set()
        self.first_seen: dict[str, float] = {}  # time.monotonic() of each token's first arrival
        self._subscriber = session.liveliness().declare_subscriber(f"{P}/alive/*", self._on, history=True)

    def _on(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[1]
        (self.alive.add if sample.kind == zenoh.SampleKind.PUT else self.alive.discard)(name)
        self.first_seen.setdefault(name, time.monotonic())


def ask(session: zenoh.Session, key: str, body: dict, timeout: float = 5.0) -> tuple[bool, dict] | None:
    """(answered ok, the decoded reply) of one query; None without a reply (no queryable yet:
    a service declares its token first, its queryables once it is set up)."""
    replies = list(session.get(key, payload=msgspec.msgpack.encode(body), timeout=timeout))
    if not replies:
        return None
    sample = replies[0].ok or replies[0].err
    return replies[0].ok is not None, msgspec.msgpack.decode(sample.payload.to_bytes())


def request(session: zenoh.Session, key: str, body: dict, within: float = 30.0) -> dict:
    """The ok reply, asking again while nobody answers yet (for up to `within` s)."""
    answer = wait_until(lambda: ask(session, key, body), within, f"a reply on {key}", interval=0.1)
    assert answer[0], f"{key}: {answer[1]}"
    return answer[1]


def dump(processes) -> str:
    return "\n".join(f"--- {p.name} ({'running' if p.running() else p.process.returncode}):\n{p.log()[-3000:]}"
                     for p in processes)


class Lab:
    def __init__(self, root: Path):
        self.root = root
        self.user = service_user()
        self.port = free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.links = {"cr1": root / "dev" / "cr1", "ssc32": root / "dev" / "ssc32"}
        (root / "dev").mkdir(mode=0o755)
        self.logs = root / "logs"
        self.logs.mkdir()
        self.hosts: dict[str, Host] = {}
        self.started: list[ServiceProcess] = []
        self.simulators: list[Simulator] = []

    def host(self, name: str, zenoh_from: str | None = None, services_from: str | None = None) -> Host:
        """Host `name` with /etc/armhand/zenoh.json5 and zenoh-<service>.json5
        (deploy/hosts/<zenoh_from>/routed.json5, the router at this lab's port) and services.toml
        (deploy/hosts/<services_from>/, the simulators' ptys for /dev/ttyUSB0)."""
        host = self.hosts[name] = Host(name, self.root / name)
        if zenoh_from:
            localized(DEPLOY / "hosts" / zenoh_from / "routed.json5", host.etc / "zenoh.json5",
                      {"router.lab:7447": f"127.0.0.1:{self.port}"})
            for service in ("arm", "hand", "kin", "coord"):  # armhand-serve@<service> reads its own
                shutil.copyfile(host.etc / "zenoh.json5", host.etc / f"zenoh-{service}.json5")
        if services_from:
            link = self.links["ssc32" if services_from == "hand-pc" else "cr1"]
            localized(DEPLOY / "hosts" / services_from / "services.toml", host.etc / "services.toml",
                      {'"/dev/ttyUSB0"': f'"{link}"'})
        return host

    def client_config(self) -> zenoh.Config:
        """A test session that reaches nothing but this lab's router."""
        return client_config(self.endpoint)

    def router_config(self, host: Host) -> None:
        localized(
            DEPLOY / "router.json5",
            host.etc / "router.json5",
            {"tcp/0.0.0.0:7447": self.endpoint},
            optional={"multicast: { enabled: true, listen: true }": "multicast: { enabled: false, listen: false }"},
        )

    def service(self, name: str, unit_name: str, host: str, role: str | None = None, **kwargs) -> ServiceProcess:
        """Start unit `unit_name` on `host`, from the install of `role` (default: the host's)."""
        process = ServiceProcess(name, load(unit_name), self.hosts[host], install_bin(role or host), self.user,
                                 self.logs, **kwargs).start()
        self.started.append(process)
        return process

    def simulator(self, kind: str) -> Simulator:
        simulator = Simulator(kind, self.links[kind])
        self.simulators.append(simulator)
        return simulator

    def close(self) -> None:
        for process in self.started:
            process.terminate()
        for process in self.started:
            if process.process is not None:
                process.wait(10)
        for simulator in self.simulators:
            simulator.stop()
