"""deploy/README.md "A lab, step by step", run as written across network namespaces: five
machines on one switch (arm PC with the router, hand PC, vision PC, logger PC, operator),
each with only its role's wheels, the secured router (mTLS + ACL), the services started the
way their systemd units start them. It ends with the operator's `coord run pick` done, the
logger's recording holding the run and the operator's `state` live."""

from __future__ import annotations

import json
import os
import pwd
import shutil
import tempfile
import time
from pathlib import Path

import pytest

from tests.deploy_netns.netns_hosts import NetnsUnavailable, Topology
from tests.install import roles
from tests.monitor.recording import Recording
from tests.walkthrough.walkthrough_machines import (
    Machine,
    ensure_mount_points,
    remove_mount_points,
    serial_device,
    translate,
)
from tests.walkthrough.walkthrough_script import REPO, pip_installs, walkthrough_steps

pytestmark = [pytest.mark.cell, pytest.mark.timeout(1800)]  # builds every role venv, then five hosts
LETTERS = {"arm-pc": "a", "hand-pc": "b", "vision-pc": "c", "logger-pc": "d", "operator": "e"}
SERIAL = {"arm-pc": ("cr1", "arm"), "hand-pc": ("ssc32", "hand")}
BUILD_LINE = "uv build --all-packages -o dist"


def _preconditions() -> None:
    if os.geteuid() != 0:
        pytest.skip("network namespaces, bind mounts and a system user need root")
    for tool in ("openssl", "ip", "setpriv", "runuser", "useradd"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed")


class Walkthrough:
    def __init__(self, work: Path) -> None:
        self.work = work
        self.steps = walkthrough_steps()
        self.installs = pip_installs(self.steps)
        self.machines: dict[str, Machine] = {}
        self.topology: Topology | None = None
        self.results: list[tuple[str, str, object]] = []  # (machine, line, CompletedProcess)
        self.mount_points = ensure_mount_points()
        self.certificates_given = False

    def build(self) -> None:
        venvs = roles.build_all(tuple(self.installs))
        hosts = [LETTERS[m] for m in self.installs]
        self.topology = Topology(hosts, tag=f"aw{os.getpid()}")
        self.topology.create(etc_hosts={"router.lab": LETTERS["arm-pc"], "arm-pc": LETTERS["arm-pc"]})
        for machine in self.installs:
            host = Machine(self.topology, LETTERS[machine], venvs[machine], self.work)
            host.label = machine
            self.machines[machine] = host
        self.ca = Machine(None, "ca", None, self.work)
        self.ca.label = "ca"
        for machine in [self.ca, *self.machines.values()]:
            folder = machine.home / "armhand"
            folder.mkdir(exist_ok=True)
            (folder / "deploy").symlink_to(REPO / "deploy")
            (folder / "dist").symlink_to(roles.wheels_dir())
        self.ca.cwd = "~/armhand"

    def close(self) -> None:
        for machine in [*self.machines.values(), getattr(self, "ca", None)]:
            if machine is not None:
                machine.stop_all()
        if self.topology is not None:
            self.topology.destroy()
        remove_mount_points(self.mount_points)

    def dump(self) -> str:
        out = []
        for machine in self.machines.values():
            for process in machine.processes:
                out.append(f"--- {machine.label}: {process.name} (rc {process.process.poll()})\n{process.tail(25)}")
        for machine, line, result in self.results[-6:]:
            out.append(
                f"--- {machine}$ {line} -> {result.returncode}\n{result.stdout[-1500:]}\n{result.stderr[-1500:]}"
            )
        return "\n".join(out)

    # -- the steps ------------------------------------------------------------------------------

    def give_certificates(self) -> None:
        """The README's 'copy ca.crt and the host's own files to its ~/armhand/pki/': the
        files its own install lines name."""
        made = self.ca.home / "armhand-pki"
        for name, machine in self.machines.items():
            pki = machine.home / "armhand" / "pki"
            pki.mkdir(exist_ok=True)
            for step in (s for s in self.steps if s.machine == name):
                for word in step.words:
                    if word.startswith("pki/"):
                        shutil.copy2(made / word.removeprefix("pki/"), pki / word.removeprefix("pki/"))
        self.certificates_given = True

    def run_step(self, name: str, step) -> None:
        if name == "build":
            assert step.command == BUILD_LINE, "the wheels are built as tests/install/roles.py builds them"
            return
        machine = self.ca if name == "ca" else self.machines[name]
        words = [w for w in step.words if w != "sudo"]
        if words[:3] == ["python3", "-m", "venv"] or (words and words[0].endswith("/bin/pip")):
            return  # the role's venv (pip_installs checked the distributions)
        if words and words[0] == "sudoedit":
            self._serial_port(name, machine, words[1])
            return
        if words[:1] == ["systemctl"]:
            if words[1:3] == ["enable", "--now"]:
                for unit in words[3:]:
                    process = machine.start_unit(unit)
                    if unit == "armhand-router":
                        process.wait_for(lambda line: line.startswith("ready"), timeout=60)
            return
        line = translate(machine, step)
        if line is None:
            return
        if step.background:
            machine.start(step.line, line)
            return
        result = self._run(machine, line, name, step)
        self.results.append((name, step.line, result))
        assert result.returncode == 0, f"{name}$ {step.line} -> {result.returncode}\n{result.stdout}\n{result.stderr}"

    def _run(self, machine: Machine, line: str, name: str, step):
        first_look = name == "operator" and " state " in f" {line} " and not any(
            m == "operator" and " state " in f" {ran} " for m, ran, _ in self.results)
        if not first_look:
            return machine.run(line, timeout=240)
        # The operator's first look waits for the cell to come up, as a person would: on a
        # fresh host every service compiles its kernels first (tens of seconds on 2 cores).
        deadline = time.monotonic() + 300
        while True:
            result = machine.run(line, timeout=60)
            alive = next((row for row in result.stdout.splitlines() if row.startswith("alive:")), "")
            if (
                result.returncode == 0 and all(s in alive for s in ("arm", "hand", "kin", "coord"))
            ) or time.monotonic() > deadline:
                return result
            time.sleep(1.0)

    def _serial_port(self, name: str, machine: Machine, file: str) -> None:
        simulator, _ = SERIAL[name]
        link = machine.root / simulator
        serial_device(machine, simulator, link)
        settings = machine.path(file)
        text = settings.read_text()
        assert '"/dev/ttyUSB0"' in text, f"{file} names no /dev/ttyUSB0 port to edit"
        settings.write_text(text.replace('"/dev/ttyUSB0"', json.dumps(str(link))))


@pytest.fixture
def walkthrough():
    _preconditions()
    work = Path(tempfile.mkdtemp(prefix="armhand-walk-"))
    os.chmod(work, 0o755)  # the service user reaches the simulators' pty links here
    lab = Walkthrough(work)
    try:
        try:
            lab.build()
        except NetnsUnavailable as error:
            pytest.skip(str(error))
        yield lab
    finally:
        lab.close()
        shutil.rmtree(work, ignore_errors=True)


def test_install_lines_are_the_roles():
    installs = pip_installs(walkthrough_steps())
    assert set(installs) == set(LETTERS)
    for machine, distributions in installs.items():
        assert tuple(distributions) == roles.ROLES[machine], machine


def test_the_walkthrough_runs_as_written(walkthrough):
    lab = walkthrough
    for step in lab.steps:
        if step.machine not in ("build", "ca") and not lab.certificates_given:
            lab.give_certificates()
        began = time.monotonic()
        try:
            lab.run_step(step.machine, step)
        except AssertionError as error:
            raise AssertionError(f"{error}\n{lab.dump()}") from None
        print(f"{time.monotonic() - began:6.1f} s  {step.machine}$ {step.line}")
    operator = [(line, result) for machine, line, result in lab.results if machine == "operator"]
    pick = next(result for line, result in operator if "coord run pick" in line)
    assert "done" in pick.stdout, pick.stdout
    last = operator[-1][1].stdout
    assert "arm seq=" in last and "[connected control servo]" in last and "hand seq=" in last, last
    # Keys the walkthrough installed: readable by their owner only (the service user on the
    # lab hosts, the person on the operator's laptop).
    for name, machine in lab.machines.items():
        keys = sorted(machine.path("/etc/armhand/pki").glob("*.key"))
        assert keys, f"{name}: no key installed"
        for key in keys:
            mode, owner = key.stat().st_mode & 0o777, pwd.getpwuid(key.stat().st_uid).pw_name
            assert (mode, owner) == (0o600, "root" if name == "operator" else "armhand"), (key, oct(mode), owner)
    # The recorder completes its file on SIGTERM (as systemctl stop sends): the run is in it.
    logger = lab.machines["logger-pc"]
    logger.stop_all()
    recordings = sorted(logger.path("/var/lib/armhand").glob("cell-*.rrd"))
    assert recordings, f"no recording in the logger's /var/lib/armhand\n{lab.dump()}"
    coord_log = [text for text, _ in Recording(recordings[-1]).text_log("/log/coord")]
    assert any(text.startswith("done 'pick") for text in coord_log), coord_log[-5:]
    assert any(text.startswith("running 'pick") for text in coord_log), coord_log[-5:]
