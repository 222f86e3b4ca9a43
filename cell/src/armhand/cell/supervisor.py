"""Start a cell's processes and keep them until stopped: what `armhand up` and
`armhand demo` run.

The supervisor itself holds a Zenoh session in router mode on loopback; every service is
its own process connecting to it as a client (Zenoh 1.9+ peers do not relay for each
other, so one router joins them). Ctrl-C / SIGTERM stops the children in reverse order."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from armhand.runtime import Node
from armhand.runtime.zenoh_config import build_config
from armhand.schemas import KeySpace

CLI = [sys.executable, "-m", "armhand.client.cli.main"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Child:
    name: str
    argv: list[str]
    ready_word: str | None = None  # a line containing it on stdout means ready (simulators)
    process: asyncio.subprocess.Process | None = None
    output: list[str] = field(default_factory=list)


class Supervisor:
    """`network_flags`, when given, are the Zenoh flags of a lab deployment (e.g.
    `--zenoh-config deploy/hosts/arm-pc/routed.json5`): the children join that network and
    no local router is started; `join(config)` opens the supervisor's own session there."""

    def __init__(
        self,
        prefix: str,
        endpoint: str | None = None,
        log_level: str = "warning",
        workdir: Path | None = None,
        network_flags: list[str] | None = None,
    ) -> None:
        self.prefix = prefix
        self.endpoint = endpoint or f"tcp/127.0.0.1:{free_port()}"
        self.log_level = log_level
        self.workdir = workdir or Path(tempfile.mkdtemp(prefix="armhand-cell-"))
        self.network_flags = network_flags
        self.children: list[Child] = []
        self.router: Node | None = None

    @property
    def client_flags(self) -> list[str]:
        if self.network_flags is not None:
            return ["--prefix", self.prefix, *self.network_flags]
        return [
            "--prefix",
            self.prefix,
            "--connect",
            self.endpoint,
            "--no-multicast-scouting",
            "--zenoh-mode",
            "client",
        ]

    async def join(self, config) -> Node:
        """Use an existing network (a lab router) instead of a local router."""
        self.router = await Node.open(config, KeySpace(self.prefix), "supervisor")
        return self.router

    async def start_router(self) -> Node:
        config = build_config(listen=[self.endpoint], multicast_scouting=False, mode="router")
        # Readable, as deploy/router.json5 has it: `armhand list` shows the sessions and their keys.
        config.insert_json5("adminspace", '{"enabled": true, "permissions": {"read": true, "write": false}}')
        self.router = await Node.open(config, KeySpace(self.prefix), "router")
        return self.router

    async def start_router_process(self) -> Node:
        """The router as its own process (`armhand router`), so that its memory and CPU can
        be watched apart from the supervisor's; the supervisor joins it as a client."""
        await self.spawn("router", "router", "--listen", self.endpoint, "--no-multicast-scouting", "--quiet",
                         ready_word="ready", network=False)
        config = build_config(connect=[self.endpoint], multicast_scouting=False, mode="client")
        self.router = await Node.open(config, KeySpace(self.prefix), "supervisor")
        return self.router

    async def spawn(self, name: str, *args: str, ready_word: str | None = None, network: bool = True) -> Child:
        argv = [*CLI, *args, *(self.client_flags if network else []), "--log-level", self.log_level]
        return await self._launch(Child(name, argv, ready_word))

    async def _launch(self, child: Child) -> Child:
        child.process = await asyncio.create_subprocess_exec(
            *child.argv,
            stdin=asyncio.subprocess.DEVNULL,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.STDOUT,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
        )
        self.children.append(child)
        if child.ready_word:
            async with asyncio.timeout(60):
                while True:
                    line = (await child.process.stdout.readline()).decode(errors="replace")
                    if not line:
                        raise RuntimeError(f"{child.name} exited while starting:\n" + "".join(child.output))
                    child.output.append(line)
                    if child.ready_word in line:
                        break
        asyncio.get_running_loop().create_task(self._drain(child))
        return child

    async def restart(self, name: str) -> Child:
        """Start child `name` again with the same command line (killing it first if it still
        runs): a crashed service comes back without the others restarting."""
        old = next(c for c in reversed(self.children) if c.name == name)
        if old.process is not None and old.process.returncode is None:
            old.process.kill()
            await old.process.wait()
        self.children.remove(old)
        return await self._launch(Child(old.name, old.argv, old.ready_word))

    async def _drain(self, child: Child) -> None:
        """Keep the child's output (its last lines explain a crash) without blocking it."""
        assert child.process is not None
        while line := await child.process.stdout.readline():
            child.output.append(line.decode(errors="replace"))
            del child.output[:-200]

    async def wait_alive(self, services: list[str], timeout: float = 90.0) -> None:
        """Until every service's liveliness token is seen (event-driven: the router's session
        reports tokens as they come); a child that exits meanwhile raises with its output."""
        assert self.router is not None
        node = self.router
        wanted = {node.keys.alive(s) for s in services}
        present: set[str] = set()
        changed = asyncio.Event()

        def on_alive(key: str, alive: bool) -> None:
            (present.add if alive else present.discard)(key)
            changed.set()

        subscriber = node.watch_alive(node.keys.alive("*"), on_alive)
        try:
            async with asyncio.timeout(timeout):
                while not wanted <= present:
                    for child in self.children:
                        if child.process and child.process.returncode is not None:
                            raise RuntimeError(
                                f"{child.name} exited with {child.process.returncode}:\n" + "".join(child.output[-20:])
                            )
                    changed.clear()
                    try:  # a child's exit is not an event here: look again at least every 0.2 s
                        async with asyncio.timeout(0.2):
                            await changed.wait()
                    except TimeoutError:
                        pass
        finally:
            subscriber.undeclare()

    def crashed(self) -> list[Child]:
        return [c for c in self.children if c.process and c.process.returncode not in (None, 0)]

    async def stop(self) -> None:
        for child in reversed(self.children):
            if child.process and child.process.returncode is None:
                child.process.send_signal(signal.SIGTERM)
        for child in reversed(self.children):
            if child.process is None:
                continue
            try:
                async with asyncio.timeout(5):
                    await child.process.wait()
            except TimeoutError:
                child.process.kill()
                await child.process.wait()
        if self.router is not None:
            self.router.close()
            self.router = None


async def start_simulated_cell(
    supervisor: Supervisor, *, with_vision: bool = False, router_process: bool = False,
    also: Sequence[tuple[str, Sequence[str]]] = (),
) -> None:
    """Both simulators on ptys, then every service, then wait for their liveliness.
    `router_process`: the router runs as its own process instead of in the supervisor's.
    `also`: more (name, armhand arguments) started with the others, each waited for by its
    liveliness token under that name (a monitor: the cell's first move is then recorded)."""
    cr1 = str(supervisor.workdir / "cr1")
    ssc32 = str(supervisor.workdir / "ssc32")
    await (supervisor.start_router_process() if router_process else supervisor.start_router())
    # Every process at once: each spends its first second importing, and the device servers
    # open their ports with a retry (backoff from 0.2 s) until the simulators have made them.
    spawns = [
        supervisor.spawn("sim cr1", "sim", "cr1", "--link", cr1, ready_word="simulator on", network=False),
        supervisor.spawn("sim ssc32", "sim", "ssc32", "--link", ssc32, ready_word="simulator on", network=False),
        supervisor.spawn("arm", "serve", "arm", "--port", cr1),
        supervisor.spawn("hand", "serve", "hand", "--port", ssc32),
        supervisor.spawn("kin", "serve", "kin"),
        supervisor.spawn("coord", "serve", "coord"),
    ]
    services = ["arm", "hand", "kin", "coord"]
    if with_vision:
        spawns.append(supervisor.spawn("vision", "sim", "vision"))
        services.append("vision-cam0")
    for name, arguments in also:
        spawns.append(supervisor.spawn(name, *arguments))
        services.append(name)
    await asyncio.gather(*spawns)
    await supervisor.wait_alive(services)
