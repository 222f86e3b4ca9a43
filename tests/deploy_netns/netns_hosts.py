"""Hosts as Linux network namespaces on one switch (iproute2), for the multi-host tests.

One extra namespace holds a bridge (the lab switch); each host gets a veth pair, `eth0` in
the host and a port named after the host on the bridge. Pulling a host's cable is taking
its bridge port down, which is what a real unplugged switch port looks like to both ends:
no FIN, no RST, just silence. Names carry the test run's pid so parallel runs never meet."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
from pathlib import Path

SUBNET = "10.77.0"
NETNS_ETC = Path("/etc/netns")  # `ip netns exec` bind-mounts /etc/netns/<ns>/* over /etc/*


class NetnsUnavailable(RuntimeError):
    """This machine (or user) cannot create network namespaces."""


def _ip(*args: str, timeout: float = 10.0) -> None:
    result = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=timeout)
    if result.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {result.stderr.strip()}")


def _pid_running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _processes_in(ns: str) -> bool:
    result = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True, timeout=10)
    return result.returncode != 0 or bool(result.stdout.strip())


def remove_leftovers(prefix: str = "ah") -> list[str]:
    """Delete namespaces a killed run of these tests left behind (its pid is gone and nothing
    runs inside); returns their names. Only names of the form this module makes are touched."""
    listing = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, timeout=10).stdout
    removed = []
    for line in listing.splitlines():
        name = line.split()[0] if line.strip() else ""
        match = re.fullmatch(rf"{prefix}(\d+)(sw|[a-z])", name)
        if match and not _pid_running(int(match.group(1))) and not _processes_in(name):
            subprocess.run(["ip", "netns", "del", name], capture_output=True, timeout=10)
            shutil.rmtree(NETNS_ETC / name, ignore_errors=True)
            removed.append(name)
    return removed


class Topology:
    """Namespaces `<tag><host>` plus a switch; `address(host)` is the host's IPv4 address."""

    def __init__(self, hosts: list[str], tag: str | None = None) -> None:
        self.tag = tag or f"ah{os.getpid()}"
        self.hosts = list(hosts)
        self.switch = f"{self.tag}sw"
        self._created: list[str] = []
        self._etc_dirs: list[Path] = []

    def namespace(self, host: str) -> str:
        return f"{self.tag}{host}"

    def address(self, host: str) -> str:
        return f"{SUBNET}.{self.hosts.index(host) + 1}"

    def port(self, host: str) -> str:
        """The host's port on the switch (its cable)."""
        return f"p{host}"

    def create(self, etc_hosts: dict[str, str] | None = None) -> None:
        """Build everything; `etc_hosts` maps names to hosts for every host's /etc/hosts (the
        lab's step 'put the names in /etc/hosts'). Partial work is undone on failure."""
        if shutil.which("ip") is None:
            raise NetnsUnavailable("iproute2 (`ip`) is not installed")
        remove_leftovers()
        try:
            _ip("netns", "add", self.switch)
        except RuntimeError as error:
            raise NetnsUnavailable(f"cannot create a network namespace (needs root/CAP_SYS_ADMIN): {error}") from None
        self._created.append(self.switch)
        try:
            self._build(etc_hosts or {})
        except OSError as error:  # a read-only /etc: no per-namespace /etc/hosts here
            self.destroy()
            raise NetnsUnavailable(f"cannot write {NETNS_ETC} for the hosts' /etc/hosts: {error}") from None
        except BaseException:
            self.destroy()
            raise

    def _build(self, etc_hosts: dict[str, str]) -> None:
        # No STP: a port that comes back up forwards at once, as an unmanaged switch does.
        _ip("-n", self.switch, "link", "add", "br0", "type", "bridge", "stp_state", "0")
        _ip("-n", self.switch, "link", "set", "br0", "up")
        hosts_file = "127.0.0.1 localhost\n" + "".join(
            f"{self.address(host)} {name}\n" for name, host in etc_hosts.items())
        for host in self.hosts:
            ns = self.namespace(host)
            _ip("netns", "add", ns)
            self._created.append(ns)
            # Created straight into the namespaces: no interface name ever lives in the root one.
            _ip("link", "add", "eth0", "netns", ns, "type", "veth",
                "peer", "name", self.port(host), "netns", self.switch)
            _ip("-n", self.switch, "link", "set", self.port(host), "master", "br0", "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "addr", "add", f"{self.address(host)}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            etc = NETNS_ETC / ns
            etc.mkdir(parents=True, exist_ok=True)
            self._etc_dirs.append(etc)
            (etc / "hosts").write_text(hosts_file)

    def destroy(self) -> None:
        """Delete every namespace made (their veths go with them); safe to call twice."""
        for ns in reversed(self._created):
            with contextlib.suppress(RuntimeError, subprocess.TimeoutExpired):  # already gone
                _ip("netns", "del", ns)
        self._created.clear()
        for etc in self._etc_dirs:
            shutil.rmtree(etc, ignore_errors=True)
        if self._etc_dirs:
            with contextlib.suppress(OSError):
                NETNS_ETC.rmdir()  # only when empty: no other namespace's files there
        self._etc_dirs.clear()

    def exec_argv(self, host: str, argv: list[str]) -> list[str]:
        """argv run inside the host. `ip netns exec` execs in place (no fork), so the pid of
        the Popen is the program's own: signals reach it directly."""
        return ["ip", "netns", "exec", self.namespace(host), *argv]

    def cable(self, host: str, plugged: bool) -> None:
        _ip("-n", self.switch, "link", "set", self.port(host), "up" if plugged else "down")
