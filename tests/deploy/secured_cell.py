"""The secured lab on loopback, for the attack tests (test_attacks.py):

- the generated mTLS + ACL router (deploy/security/router-mtls-acl.json5) localized to a test
  CA from deploy/pki/make-lab-ca and 127.0.0.1;
- the arm, hand and coordinator servers as processes, each with its generated config
  (arm-pc, hand-pc, coordinator) and the hosts' services.toml pointed at the simulators;
- the CR1 and SSC-32 simulators in a thread of this process, so a test reads what reached the
  devices (their motion records), not what a server says;
- an observer session as logger-pc (a reader) that records every publication and token it is
  delivered, and sessions under any name of the roster, or under INTRUDER (a CN the lab CA
  signed but the roster does not know)."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import zenoh

from armhand.arm.simulator.cr1_simulator import CR1Simulator
from armhand.hand.simulator import Ssc32Simulator
from armhand.schemas import decode_plain, encode
from tests.deploy.deploy_helpers import CLI, DEPLOY, RouterProcess, host_config_file, localized, make_pki, roster_names
from tests.fixtures.process_groups import OWN_GROUP, end_group
from tests.fixtures.zenoh_helpers import free_port

P = "armhand"
INTRUDER = "intruder"
SERVERS = {"arm": "arm-pc", "hand": "hand-pc", "coord": "coordinator"}


class Simulators:
    """Both simulators on an event loop in a thread of their own (the test is synchronous)."""

    def __init__(self, workdir: Path) -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, name="simulators", daemon=True)
        self.thread.start()
        self.cr1 = CR1Simulator(link_path=str(workdir / "cr1"))
        self.ssc32 = Ssc32Simulator(link_path=str(workdir / "ssc32"))
        self.call(self.cr1.start())
        self.call(self.ssc32.start())

    def call(self, coro, timeout: float = 30.0):
        return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout)

    def read(self, function):
        """function() evaluated on the simulators' loop: a consistent look at their state."""
        async def on_loop():
            return function()
        return self.call(on_loop())

    def motions(self) -> tuple[int, int]:
        """How many arm motions and hand moves the devices have run so far."""
        return self.read(lambda: (len(self.cr1.controller.motions), len(self.ssc32.model.move_history)))

    def moving(self) -> tuple[bool, bool]:
        return self.read(lambda: (self.cr1.snapshot().moving, self.ssc32.moving))

    def last_arm_motion(self):
        return self.read(lambda: self.cr1.controller.motions[-1])

    def close(self) -> None:
        for simulator in (self.ssc32, self.cr1):
            with contextlib.suppress(Exception):  # teardown: the rest must still go
                self.call(simulator.stop(), timeout=10)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(timeout=10)


class Observer:
    """logger-pc's session: every put and liveliness change it is delivered, in order."""

    def __init__(self, session: zenoh.Session) -> None:
        self.records: list[tuple[str, str, object]] = []  # (kind "put"/"alive"/"gone", key, value)
        self._changed = threading.Condition()
        self._entities = [
            session.declare_subscriber(f"{P}/**", self._on_put),
            session.liveliness().declare_subscriber(f"{P}/**", self._on_token, history=True),
        ]

    def _keep(self, record) -> None:
        with self._changed:
            self.records.append(record)
            self._changed.notify_all()

    def _on_put(self, sample: zenoh.Sample) -> None:
        raw = sample.payload.to_bytes()
        try:
            value = decode_plain(raw)
        except Exception:  # a forged or sentinel payload: keep the bytes
            value = raw
        self._keep(("put", str(sample.key_expr), value))

    def _on_token(self, sample: zenoh.Sample) -> None:
        self._keep(("alive" if sample.kind == zenoh.SampleKind.PUT else "gone", str(sample.key_expr), None))

    def mark(self) -> int:
        with self._changed:
            return len(self.records)

    def since(self, mark: int) -> list[tuple[str, str, object]]:
        with self._changed:
            return list(self.records[mark:])

    def wait_for(self, predicate, timeout: float = 10.0, since: int = 0):
        """The first record from `since` on satisfying predicate(kind, key, value)."""
        deadline = time.monotonic() + timeout
        with self._changed:
            index = since
            while True:
                for record in self.records[index:]:
                    if predicate(*record):
                        return record
                index = len(self.records)
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no such record within {timeout} s; last: {self.records[-5:]}")
                self._changed.wait(left)

    def alive(self) -> set[str]:
        present: set[str] = set()
        for kind, key, _ in self.since(0):
            if kind == "alive":
                present.add(key)
            elif kind == "gone":
                present.discard(key)
        return present

    def latest(self, key: str, predicate=lambda value: True, since: int = 0, timeout: float = 10.0) -> dict:
        """The next publication on `key` from `since` on that satisfies predicate(value)."""
        return self.wait_for(lambda kind, k, v: kind == "put" and k == key and isinstance(v, dict) and predicate(v),
                             timeout, since)[2]


def ask(session: zenoh.Session, key: str, op: str, timeout: float = 10.0, **fields) -> list[tuple[str, object]]:
    """Every reply to {"op": op, **fields} on `key`, from every queryable the router delivers it
    to: [("ok", body) | ("err", refusal)]. [] means the query reached no server at all."""
    replies = session.get(key, payload=encode({"op": op, **fields}), target=zenoh.QueryTarget.ALL,
                          consolidation=zenoh.ConsolidationMode.NONE, timeout=timeout)
    out = []
    for reply in replies:
        sample = reply.ok if reply.ok is not None else reply.err
        raw = sample.payload.to_bytes()
        try:
            body = decode_plain(raw)
        except Exception:  # Zenoh's own errors (a timeout) and forged replies are text
            body = raw
        out.append(("ok" if reply.ok is not None else "err", body))
    return out


class SecuredCell:
    def __init__(self, workdir: Path) -> None:
        self.workdir = workdir
        self.pki = make_pki(workdir / "pki", *roster_names(), INTRUDER)
        self.endpoint = f"tls/127.0.0.1:{free_port()}"
        self.processes: dict[str, subprocess.Popen] = {}
        self.sessions: list[zenoh.Session] = []
        self.router: RouterProcess | None = None
        self.simulators: Simulators | None = None
        router = localized(DEPLOY / "security" / "router-mtls-acl.json5", workdir / "router.json5",
                           {"/etc/armhand/pki": str(self.pki)})
        try:
            self.router = RouterProcess(router, self.endpoint)
            self.simulators = Simulators(workdir)
            for device, identity in SERVERS.items():
                self._serve(device, identity)
            self.observer = Observer(self.session("logger-pc"))
            self.wait_healthy()
        except BaseException:
            self.close()
            raise

    def config(self, identity: str) -> Path:
        """The generated mTLS config of `identity`, localized (INTRUDER: alice's with its certificate)."""
        if identity == INTRUDER:
            path = localized(host_config_file("alice", "mtls", self.workdir, self.endpoint, self.pki),
                             self.workdir / f"{INTRUDER}.mtls.json5", {"/alice.": f"/{INTRUDER}."})
            return path
        return host_config_file(identity, "mtls", self.workdir, self.endpoint, self.pki)

    def session(self, identity: str) -> zenoh.Session:
        session = zenoh.open(zenoh.Config.from_file(str(self.config(identity))))
        self.sessions.append(session)
        return session

    def _serve(self, device: str, identity: str) -> None:
        host = "arm-pc" if device in ("arm", "coord") else "hand-pc"
        ports = {"arm": self.workdir / "cr1", "hand": self.workdir / "ssc32"}
        settings = localized(DEPLOY / "hosts" / host / "services.toml", self.workdir / f"{device}.toml",
                             {'"/dev/ttyUSB0"': json.dumps(str(ports[device]))} if device in ports else {})
        self.start(device, [*CLI, "serve", device, "--config", str(settings), "--zenoh-config",
                            str(self.config(identity)), "--log-level", "warning"])

    def start(self, name: str, argv: list[str]) -> subprocess.Popen:
        """A process whose output goes to <workdir>/<name>.log (shown when the cell fails)."""
        log = open(self.workdir / f"{name}.log", "w")  # noqa: SIM115 - the child holds it open
        process = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                   env=dict(os.environ, PYTHONUNBUFFERED="1"), **OWN_GROUP)
        log.close()
        self.processes[name] = process
        return process

    def output(self, name: str) -> str:
        return (self.workdir / f"{name}.log").read_text()

    def wait_healthy(self, timeout: float = 90.0) -> None:
        """Every server's token seen and the arm's and hand's states saying they reach their device."""
        deadline = time.monotonic() + timeout
        wanted = {f"{P}/alive/{device}" for device in SERVERS}
        while not wanted <= self.observer.alive():
            for name, process in self.processes.items():
                if process.poll() is not None:
                    raise RuntimeError(f"{name} exited with {process.returncode}:\n{self.output(name)}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"not alive: {wanted - self.observer.alive()}\n" +
                                   "\n".join(f"--- {n}\n{self.output(n)[-2000:]}" for n in self.processes))
            time.sleep(0.1)
        for device in ("arm", "hand"):
            self.observer.latest(
                f"{P}/{device}/state", lambda s: s.get("connected"), timeout=max(1.0, deadline - time.monotonic())
            )

    def close(self) -> None:
        for session in reversed(self.sessions):
            with contextlib.suppress(Exception):  # already closed
                session.close()
        for process in self.processes.values():  # all asked first, then each waited for
            if process.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(process.pid, signal.SIGTERM)
        for process in self.processes.values():
            end_group(process, timeout=10)
        if self.simulators is not None:
            self.simulators.close()
        if self.router is not None:
            self.router.stop()
