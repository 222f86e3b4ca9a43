"""The walkthrough's machines as network-namespace hosts that run deploy/README.md's lines.

Each machine is a namespace with its own view of the paths the README names: its role's venv
(built from the wheels, tests/install/roles.py) at /opt/armhand, and its own /etc/armhand,
/etc/systemd/system, /var/lib/armhand and /var/cache/armhand, bind-mounted inside the
`ip netns exec` mount namespace of every command. The README's lines then run as written.

What a test machine cannot do for real is stood in for, and only that:
  - `python3 -m venv` / `pip install` / `uv build`: the role venvs and wheels already built
    (the test checks the lines name exactly the role's distributions);
  - `systemctl enable --now UNIT`: the unit's ExecStart, as its User, with its Environment,
    NoNewPrivileges and state/cache directories, the way systemd starts it;
  - `sudoedit services.toml`: the admin's edit, pointing the port at a simulator;
  - the serial devices: `armhand sim cr1|ssc32` on ptys owned by group dialout."""

from __future__ import annotations

import contextlib
import os
import pwd
import re
import shlex
import shutil
import subprocess
from pathlib import Path

from tests.deploy_netns.netns_hosts import Topology
from tests.deploy_netns.netns_process import HostProcess, run_once
from tests.units import kernel_cache, unit_files, unit_process
from tests.walkthrough.walkthrough_script import Step

# The paths a lab host has of its own, as the README uses them.
HOST_PATHS = ("/opt/armhand", "/etc/armhand", "/etc/systemd/system", "/var/lib/armhand", "/var/cache/armhand")
ROOTS = {"C": "/var/cache", "S": "/var/lib", "E": "/etc"}


def ensure_mount_points() -> list[Path]:
    """Create the README's paths in the root namespace where missing (bind targets must
    exist); returns the ones made, for remove_mount_points."""
    made = []
    for path in map(Path, HOST_PATHS):
        if not path.exists():
            path.mkdir(parents=True)
            made.append(path)
    return made


def remove_mount_points(made: list[Path]) -> None:
    for path in reversed(made):
        with contextlib.suppress(OSError):
            path.rmdir()  # empty: nothing was written through to the real machine


class Machine:
    """One lab machine: a namespace host, its role's venv and its own directories."""

    def __init__(self, topology: Topology | None, name: str, venv: Path | None, root: Path) -> None:
        self.topology, self.name, self.venv = topology, name, venv
        self.root = root / name
        self.home = self.root / "home"
        self.home.mkdir(parents=True, exist_ok=True)
        self.own = {path: self.root / path.strip("/").replace("/", "-") for path in HOST_PATHS}
        for path, source in self.own.items():
            if path != "/opt/armhand":
                source.mkdir(parents=True, exist_ok=True)
        self.cwd = "~"
        self.processes: list[HostProcess] = []
        self.env = {"PATH": "/opt/armhand/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin",
                    "HOME": str(self.home), "USER": "root", "LOGNAME": "root", "PYTHONUNBUFFERED": "1",
                    "LANG": "C.UTF-8"}

    def path(self, inside: str) -> Path:
        """Where a path the machine sees (/etc/armhand/...) lives on the real disk."""
        for mount, source in self.own.items():
            if inside == mount or inside.startswith(mount + "/"):
                return source / inside[len(mount):].lstrip("/")
        return Path(inside.replace("~", str(self.home), 1) if inside.startswith("~") else inside)

    def _argv(self, script: str) -> list[str]:
        binds = "".join(f"mount --bind {shlex.quote(str(source))} {path}\n"
                        for path, source in self.own.items() if path != "/opt/armhand")
        if self.venv is not None:
            binds += f"mount --bind {shlex.quote(str(self.venv))} /opt/armhand\n"
        body = f"set -e\n{binds}cd {self.cwd}\n{script}"
        argv = ["bash", "-c", body]
        return self.topology.exec_argv(self.name, argv) if self.topology else ["unshare", "--mount", *argv]

    def run(self, script: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        return run_once(self._argv(script), timeout=timeout, env=self.env)

    def start(self, label: str, script: str) -> HostProcess:
        process = HostProcess(f"{self.name}: {label}", self._argv(f"exec {script}"), self.env)
        self.processes.append(process)
        return process

    def stop_all(self) -> None:
        for process in reversed(self.processes):
            process.stop()
        self.processes.clear()

    # -- what systemd would do ------------------------------------------------------------

    def start_unit(self, name: str) -> HostProcess:
        """`systemctl start NAME` for a unit installed in this machine's /etc/systemd/system:
        its service started as systemd would (tests/units/unit_process.py), the paths it names
        being this machine's own through the mounts."""
        unit = unit_files.load(f"{name}.service", self.path("/etc/systemd/system"))
        user = pwd.getpwnam(unit.value("Service", "User", "root"))
        python = self.venv / "bin" / "python"
        argv, env = unit_process.service_command(unit, ROOTS, user, python, real=self.path,
                                                 private_tmp=self.root / "tmp" / name)
        if "NUMBA_CACHE_DIR" in env:
            # What the first start leaves there, made in seconds (tests/units/kernel_cache.py).
            kernel_cache.seed(python, self.path(env["NUMBA_CACHE_DIR"]), user)
        environment = " ".join(shlex.quote(f"{k}={v}") for k, v in env.items())
        return self.start(name, f"env -i {environment} {shlex.join(argv)}")


def serial_device(machine: Machine, simulator: str, link: Path) -> HostProcess:
    """A simulated controller on a pty reachable as LINK, owned root:dialout 0660 like a
    USB serial adapter, so the service user (in dialout) may open it."""
    process = machine.start(
        f"sim {simulator}", f"/opt/armhand/bin/armhand sim {simulator} --link {shlex.quote(str(link))}"
    )
    process.wait_for(lambda line: "simulator on" in line, timeout=120)
    device = os.path.realpath(link)
    shutil.chown(device, group="dialout")
    os.chmod(device, 0o660)
    return process


def translate(machine: Machine, step: Step) -> str | None:
    """The line to run for STEP on MACHINE, as the README wrote it (bash reads it: quotes,
    globs, ~ and $VARIABLES as a user's shell would), or None when nothing is to run."""
    line = step.line.strip()
    if step.background:
        line = re.sub(r"&\s*(#.*)?$", "", line).rstrip()
    words = step.words
    if words[:1] == ["sudo"]:
        words = words[1:]
        if words[:1] == ["-u"]:
            line = re.sub(r"^sudo\s+-u\s+(\S+)\s+", r"runuser -u \1 -- ", line)
        else:
            line = re.sub(r"^sudo\s+", "", line)
    if not words:
        return None
    if words[0] == "cd":
        machine.cwd = words[1] if len(words) > 1 else "~"
        return None
    if words[0] == "useradd" and _user_exists(words[-1]):
        return None  # the namespaces share one user database: made by an earlier machine
    return line


def _user_exists(name: str) -> bool:
    try:
        pwd.getpwnam(name)
    except KeyError:
        return False
    return True
