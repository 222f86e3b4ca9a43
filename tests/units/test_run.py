"""Every service started the way its unit in deploy/systemd starts it (unit_process: the unit's
ExecStart= and Environment=, User= a home-less system user, its directories, a clean
environment, the code read-only to that user, from the role's own install), on the lab's own
config files pointed at loopback (unit_lab). Each must become alive (P/alive/<service> at a
test session that reaches nothing but the router), serve a request, and exit 0 on SIGTERM.

The devices are the simulators on pseudo-terminals, owned root:dialout 0660 like a serial
port, so the arm and hand servers open them only through their units' SupplementaryGroups."""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

import pytest
import zenoh

from armhand.kinematics import default_rv2a, matrix_to_xyzabc
from tests.units.kernel_cache import seed, warm_workspace
from tests.units.service_user import install_bin, needs_root, package_dirs, writable_as
from tests.units.unit_files import load
from tests.units.unit_lab import AliveWatch, Lab, P, ask, dump, request
from tests.units.unit_process import wait_until

pytestmark = [needs_root, pytest.mark.install]

# token name -> (unit, host); the router runs on the arm PC, as in deploy/README.md.
SERVICES = {
    "arm": ("armhand-serve@arm.service", "arm-pc"),
    "kin": ("armhand-serve@kin.service", "arm-pc"),
    "coord": ("armhand-serve@coord.service", "arm-pc"),
    "hand": ("armhand-serve@hand.service", "hand-pc"),
    "recorder": ("armhand-record.service", "logger-pc"),
}
START_TIMEOUT = 120.0  # a cold numba cache (the seed missed) compiles for a minute on 2 cores


@pytest.fixture
def lab(world_dir):
    lab = Lab(world_dir)
    yield lab
    lab.close()


def _read_only_installs(lab: Lab, roles: list[str]) -> dict[str, Path]:
    """Each role's python, after checking the service user may write none of its code."""
    pythons = {role: install_bin(role) / "python" for role in roles}
    for role, python in pythons.items():
        code = [python.parent, *package_dirs(python, "armhand")]
        assert writable_as(lab.user, python, code) == [], f"{role}: the service user may write its code"
    return pythons


def _seed_kernels(lab: Lab, pythons: dict[str, Path], hosts: dict[str, str]) -> dict[str, int]:
    """host -> role: that host's numba cache as after a first start (kernel_cache)."""
    warming = warm_workspace()
    assert warming.wait(180) == 0, warming.stderr.read()
    return {host: seed(pythons[role], Path(lab.hosts[host].roots["C"]) / "armhand" / "numba", lab.user)
            for host, role in hosts.items()}


def _wait_alive(lab: Lab, watch: AliveWatch, names, processes) -> None:
    def all_alive():
        dead = [p for p in processes if not p.running()]
        assert not dead, f"exited:\n{dump(dead)}"
        return set(names) <= watch.alive

    try:
        wait_until(all_alive, START_TIMEOUT, "every service alive")
    except TimeoutError as error:
        raise AssertionError(f"{error}; alive: {sorted(watch.alive)}\n{dump(lab.started)}") from None


def _connected(lab: Lab, session: zenoh.Session, device: str) -> None:
    """get_state answered: a device server refuses `not_ready` until it has opened its port."""
    def state():
        answer = ask(session, f"{P}/{device}/cmd", {"op": "get_state"})
        if answer is None:
            return False
        assert answer[0] or answer[1].get("code") == "not_ready", f"{device}: {answer[1]}"
        return answer[0]

    try:
        wait_until(state, 30, f"{device} connected", interval=0.2)
    except (AssertionError, TimeoutError) as error:
        raise AssertionError(f"{error}\n{dump(lab.started)}") from None


def _stop_all(processes) -> dict[str, int | None]:
    """systemctl stop: SIGTERM to each at once; exit codes within each unit's TimeoutStopSec."""
    for process in processes:
        process.terminate()
    return {process.name: process.wait(process.stop_timeout()) for process in processes}


def test_services_start_and_serve_as_their_units_run_them(lab):
    begun = time.monotonic()
    lab.router_config(lab.host("arm-pc", zenoh_from="arm-pc", services_from="arm-pc"))
    lab.host("hand-pc", zenoh_from="hand-pc", services_from="hand-pc")
    lab.host("logger-pc", zenoh_from="logger-pc")
    pythons = _read_only_installs(lab, ["arm-pc", "hand-pc", "logger-pc"])
    router = lab.service("router", "armhand-router.service", "arm-pc")
    seeded = _seed_kernels(lab, pythons, {h: h for h in pythons})
    simulators = [lab.simulator("cr1"), lab.simulator("ssc32")]
    wait_until(lambda: "ready" in router.log() or not router.running(), 30, "the router")
    assert router.running(), dump([router])

    with zenoh.open(lab.client_config()) as session:
        assert list(session.info.routers_zid()), "the test session did not reach the router"
        watch = AliveWatch(session)
        started = time.monotonic()
        processes = {name: lab.service(name, unit, host) for name, (unit, host) in SERVICES.items()}
        for simulator in simulators:
            simulator.ready()
        _wait_alive(lab, watch, SERVICES, [router, *processes.values()])

        for device in ("arm", "hand"):
            _connected(lab, session, device)
        q = [0.0, 0.0, 90.0, 0.0, 30.0, 0.0]
        fk = request(session, f"{P}/kin/arm/fk", {"q": q})
        assert fk["pose"] == pytest.approx(list(matrix_to_xyzabc(default_rv2a().fk(q)[0])), abs=1e-6), fk
        assert request(session, f"{P}/coord/cmd", {"op": "status"})["state"]["state"] == "idle"

        # The recorder writes a recording in its StateDirectory, and keeps writing.
        state_dir = Path(lab.hosts["logger-pc"].roots["S"]) / "armhand"
        recording = wait_until(lambda: next(iter(state_dir.glob("cell-*.rrd")), None), 20, "a recording")
        assert recording.stat().st_uid == lab.user.pw_uid
        size = recording.stat().st_size
        wait_until(lambda: recording.stat().st_size > size, 20, "the recording growing", interval=0.2)

    codes = _stop_all(processes.values())
    codes |= _stop_all([router])
    assert codes == dict.fromkeys(codes, 0), f"{codes}\n{dump(lab.started)}"
    assert re.search(r"recorded \d+ messages", processes["recorder"].log()), processes["recorder"].log()
    seen = ", ".join(f"{n} {t - started:.1f} s" for n, t in sorted(watch.first_seen.items(), key=lambda i: i[1]))
    print(f"\nkernel files seeded {seeded}; alive after the start: {seen}; whole test {time.monotonic() - begun:.1f} s")


def _listening(port: int) -> set[str]:
    """Local addresses (hex, as /proc/net/tcp* write them) listening on `port`."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.rsplit(":", 1)
            if state == "0A" and int(hex_port, 16) == port:
                found.add(address)
    return found


def test_the_one_machine_unit_serves_on_loopback_only(lab):
    """armhand-up.service: its own router on 127.0.0.1 only, the services of [up] behind it."""
    unit = load("armhand-up.service")
    assert "--endpoint tcp/127.0.0.1:7447" in unit.value("Service", "ExecStart")
    host = lab.host("one-machine", services_from="arm-pc")
    pythons = _read_only_installs(lab, ["one-machine"])
    _seed_kernels(lab, pythons, {"one-machine": "one-machine"})
    simulator = lab.simulator("cr1")
    up = lab.service("up", "armhand-up.service", "one-machine", replace={":7447": f":{lab.port}"})
    simulator.ready()
    names = ("arm", "kin", "coord")  # [up] services of deploy/hosts/arm-pc/services.toml
    assert f'services = {list(names)}'.replace("'", '"') in (host.etc / "services.toml").read_text()
    wait_until(lambda: _listening(lab.port) or not up.running(), 60, "the cell's router listening")
    with zenoh.open(lab.client_config()) as session:
        watch = AliveWatch(session)
        _wait_alive(lab, watch, names, [up])
        _connected(lab, session, "arm")
        assert _listening(lab.port) == {"0100007F"}, _listening(lab.port)  # 127.0.0.1, nothing else
    assert _stop_all([up]) == {"up": 0}, dump([up])
    try:  # its services went with it: `armhand up` stops them itself (KillMode=mixed kills the rest)
        os.killpg(up.process.pid, 0)
        raise AssertionError(f"processes of armhand up outlived it\n{dump([up])}")
    except ProcessLookupError:
        pass
