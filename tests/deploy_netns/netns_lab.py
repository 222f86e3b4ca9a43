"""The secured lab of deploy/README.md on namespace hosts, with the repo's own files:

    A  router.lab   `armhand router` with deploy/security/router-mtls-acl.json5
    B  arm-pc + hand-pc   `armhand sim cr1|ssc32` and `armhand serve arm|hand` (one identity each,
                    as the systemd units run them), each with its deploy/hosts/<host>/mtls.json5
    C  alice        an operator: `armhand arm ...` with deploy/people/alice/mtls.json5, plus a
                    watcher of the liveliness tokens
    D  logger-pc    a watcher of every state and event (read-only subject)

Certificates come from deploy/pki/make-lab-ca, one per name of deploy/roster.toml (the
coordinator's own included); the only edits to the deploy files are the /etc/armhand paths
(to the test's CA and simulator ptys). router.lab resolves through each host's /etc/hosts,
as the README asks of a lab."""

from __future__ import annotations

import json
import os
import sys
import tomllib
from pathlib import Path

from tests.deploy_netns.netns_hosts import Topology
from tests.deploy_netns.netns_process import HostProcess, run_once
from tests.fixtures.polling import wait_until  # noqa: F401  (netns_cell and the tests take it from here)

REPO = Path(__file__).resolve().parents[2]
DEPLOY = REPO / "deploy"
HERE = Path(__file__).resolve().parent
PYTHON = sys.executable  # the uv venv's interpreter: the hosts run the installed armhand
ARMHAND = [PYTHON, "-m", "armhand.client.cli.main"]
ENV = dict(os.environ, PYTHONUNBUFFERED="1")
OPERATOR = "alice"  # a person of the roster: commands under her own name


def mtls_configs() -> dict[str, Path]:
    """Every person's and program's generated mTLS config, by identity."""
    with open(DEPLOY / "roster.toml", "rb") as f:
        roster = tomllib.load(f)
    files = {name: DEPLOY / "people" / name / "mtls.json5" for name in roster["people"]}
    for name, entry in roster["identities"].items():
        host = entry.get("host", name)
        files[name] = DEPLOY / "hosts" / host / ("" if host == name else name) / "mtls.json5"
    return files


def localized(source: Path, target: Path, replacements: dict[str, str]) -> Path:
    text = source.read_text()
    for old, new in replacements.items():
        assert old in text, f"{source} no longer contains {old!r}: update the test's localisation"
        text = text.replace(old, new)
    target.write_text(text)
    return target


class Watcher:
    """A netns_watch.py process; its records are the JSON lines it printed, with line index."""

    def __init__(self, topology: Topology, host: str, config: Path, *flags: str) -> None:
        argv = topology.exec_argv(host, [PYTHON, str(HERE / "netns_watch.py"), str(config), *flags])
        self.process = HostProcess(f"watcher on {host}", argv, ENV)

    def ready(self, timeout: float = 30.0) -> Watcher:
        self.process.wait_for(lambda line: '"ready"' in line, timeout=timeout)
        return self

    def mark(self) -> int:
        """An index: records(since=mark) are the ones that arrive from now on."""
        return len(self.process.lines)

    def records(self, since: int = 0) -> list[dict]:
        out = []
        for _, line in self.process.lines[since:]:
            if line.startswith("{"):
                out.append(json.loads(line))
        return out

    def wait_for(self, predicate, timeout: float, since: int = 0) -> dict:
        def matches(line: str) -> bool:
            return line.startswith("{") and predicate(json.loads(line))
        _, _, line = self.process.wait_for(matches, timeout, start=since)
        return json.loads(line)

    def alive(self) -> set[str]:
        """Liveliness keys present now, as this host sees them."""
        present: set[str] = set()
        for record in self.records():
            if "alive" in record:
                (present.add if record["alive"] else present.discard)(record["key"])
        return present


class Lab:
    def __init__(self, topology: Topology, workdir: Path) -> None:
        self.topology = topology
        self.workdir = workdir
        self.pki = workdir / "pki"
        self.processes: list[HostProcess] = []
        self.router: HostProcess | None = None
        self.services: dict[str, HostProcess] = {}
        self.c_watch: Watcher | None = None  # the operator's host: liveliness
        self.d_watch: Watcher | None = None  # the logger's host: states, events, liveliness

    # -- files --------------------------------------------------------------------------------

    def make_files(self) -> None:
        # No names: make-lab-ca certifies every name of the roster.
        run_once([str(DEPLOY / "pki" / "make-lab-ca"), str(self.pki)], timeout=60).check_returncode()
        pki = {"/etc/armhand/pki": str(self.pki)}
        localized(DEPLOY / "security" / "router-mtls-acl.json5", self.workdir / "router.json5", pki)
        for identity, source in mtls_configs().items():
            localized(source, self.host_config(identity), pki)
        localized(DEPLOY / "hosts" / "arm-pc" / "services.toml", self.workdir / "arm-pc.toml",
                  {'"/dev/ttyUSB0"': json.dumps(str(self.workdir / "cr1"))})
        localized(DEPLOY / "hosts" / "hand-pc" / "services.toml", self.workdir / "hand-pc.toml",
                  {'"/dev/ttyUSB0"': json.dumps(str(self.workdir / "ssc32"))})

    def host_config(self, identity: str) -> Path:
        return self.workdir / f"{identity}.mtls.json5"

    # -- processes ----------------------------------------------------------------------------

    def start(self, name: str, host: str, argv: list[str]) -> HostProcess:
        process = HostProcess(name, self.topology.exec_argv(host, argv), ENV)
        self.processes.append(process)
        return process

    def start_router(self) -> HostProcess:
        self.router = self.start(
            "router", "a", [*ARMHAND, "router", "--zenoh-config", str(self.workdir / "router.json5")]
        )
        self.router.wait_for(lambda line: line.startswith("ready"), timeout=30)
        return self.router

    def start_cell(self) -> list[HostProcess]:
        """B: the simulators and one server per device under its own identity, all at once, as
        systemd would: a server retries its port until the simulator has made it. Returns the
        simulators (wait for their "simulator on" line)."""
        sims = [self.start(f"sim {d}", "b", [*ARMHAND, "sim", d, "--link", str(self.workdir / link)])
                for d, link in (("cr1", "cr1"), ("ssc32", "ssc32"))]
        for device, identity in (("arm", "arm-pc"), ("hand", "hand-pc")):
            self.services[device] = self.start(device, "b", [
                *ARMHAND, "serve", device, "--config", str(self.workdir / f"{identity}.toml"),
                "--zenoh-config", str(self.host_config(identity)), "--log-level", "warning"])
        return sims

    def watcher(self, host: str, identity: str, *flags: str) -> Watcher:
        watcher = Watcher(self.topology, host, self.host_config(identity), *flags)
        self.processes.append(watcher.process)
        return watcher

    def armhand(self, host: str, identity: str, *args: str, timeout: float = 20.0):
        """One `armhand ...` command on `host` with that identity's config; CompletedProcess."""
        argv = [*ARMHAND, *args, "--zenoh-config", str(self.host_config(identity))]
        return run_once(self.topology.exec_argv(host, argv), timeout=timeout, env=ENV)

    def python(self, host: str, script: str, *args: str, timeout: float = 20.0):
        return run_once(self.topology.exec_argv(host, [PYTHON, str(HERE / script), *args]), timeout=timeout, env=ENV)

    def close(self) -> None:
        """Every process stopped, then the namespaces deleted; safe to call twice."""
        for process in reversed(self.processes):
            process.stop()
        self.processes.clear()
        self.topology.destroy()

    def dump(self) -> str:
        """The recent output of every process (for a failure's message)."""
        return "\n".join(f"--- {p.name} (pid {p.pid}, rc {p.process.poll()})\n{p.tail(15)}" for p in self.processes)

