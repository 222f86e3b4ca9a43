"""What every unit of deploy/systemd promises a lab's administrator, read from the units as
systemd reads them (drop-ins included): a home-less system user, read-only code, the common
hardening, only the device a service needs, numba's cache in the unit's CacheDirectory,
restart with a start limit; and why the units that load numba kernels go without
MemoryDenyWriteExecute= (the kernel's version of it stops numba, tried here)."""

from __future__ import annotations

import ctypes
import re
import subprocess
import sys

import pytest

from tests.units.unit_files import Unit, all_units, load

SERVICES = all_units()
ids = [u.name for u in SERVICES]

COMMON = {
    "NoNewPrivileges": "yes", "ProtectSystem": "strict", "ProtectHome": "yes", "PrivateTmp": "yes",
    "PrivateMounts": "yes", "ProtectKernelTunables": "yes", "ProtectKernelModules": "yes", "ProtectKernelLogs": "yes",
    "ProtectControlGroups": "yes", "ProtectClock": "yes", "ProtectHostname": "yes", "RestrictNamespaces": "yes",
    "RestrictRealtime": "yes", "RestrictSUIDSGID": "yes", "LockPersonality": "yes", "RemoveIPC": "yes",
    "CapabilityBoundingSet": "", "SystemCallArchitectures": "native", "User": "armhand", "Group": "armhand",
    "RestrictAddressFamilies": "AF_INET AF_INET6 AF_UNIX AF_NETLINK", "Restart": "on-failure",
}  # fmt: skip
DEVICE_SERVERS = {"armhand-serve@arm.service", "armhand-serve@hand.service", "armhand-up.service"}
# Units whose program imports armhand.kinematics (numba kernels): the services, the recorder
# (it draws the arm through the kinematics) and the one-machine cell.
NUMBA = {u.name for u in SERVICES} - {"armhand-router.service"}


@pytest.mark.parametrize("unit", SERVICES, ids=ids)
def test_common_hardening(unit: Unit):
    found = {key: unit.value("Service", key) for key in COMMON}
    assert found == COMMON
    assert "@system-service" in unit.values("Service", "SystemCallFilter")


@pytest.mark.parametrize("unit", SERVICES, ids=ids)
def test_code_and_configuration_stay_read_only(unit: Unit):
    """Writes go only to the unit's own cache/state directories (ProtectSystem=strict makes
    everything else read-only; nothing re-opens a path for writing)."""
    assert not unit.has("Service", "ReadWritePaths")
    assert unit.value("Service", "ExecStart").count("/opt/armhand/bin/armhand ") == 1
    assert unit.value("Service", "ConfigurationDirectory") == "armhand"
    writes = unit.value("Service", "StateDirectory")
    assert writes == ("armhand" if unit.name == "armhand-record.service" else None)  # the recorder's .rrd files


@pytest.mark.parametrize("unit", SERVICES, ids=ids)
def test_devices(unit: Unit):
    allowed = unit.values("Service", "DeviceAllow")
    if unit.name in DEVICE_SERVERS:
        assert not unit.flag("Service", "PrivateDevices") and unit.value("Service", "DevicePolicy") == "closed"
        assert allowed and all(re.fullmatch(r"(char-tty(USB|ACM|S)|/dev/\S+) rw", a) for a in allowed), allowed
        assert "dialout" in unit.value("Service", "SupplementaryGroups", "").split()
    else:  # kin, coord, router, recorder: no physical device at all, and no dialout group
        assert unit.flag("Service", "PrivateDevices") and not allowed
        assert not unit.has("Service", "SupplementaryGroups")


@pytest.mark.parametrize("unit", SERVICES, ids=ids)
def test_numba_cache_lives_in_the_units_cache_directory(unit: Unit):
    env = " ".join(unit.values("Service", "Environment"))
    if unit.name in NUMBA:
        cache = unit.value("Service", "CacheDirectory")
        assert cache == "armhand" and f"NUMBA_CACHE_DIR=%C/{cache}/numba" in env
        assert not unit.flag("Service", "MemoryDenyWriteExecute")
    else:  # the router compiles nothing: it gets no cache, and no writable-executable memory
        assert not unit.has("Service", "CacheDirectory") and "NUMBA" not in env
        assert unit.flag("Service", "MemoryDenyWriteExecute")


@pytest.mark.parametrize("unit", SERVICES, ids=ids)
def test_restart_with_a_start_limit(unit: Unit):
    assert float(unit.value("Service", "RestartSec").rstrip("s")) >= 1
    interval = float(unit.value("Unit", "StartLimitIntervalSec").rstrip("s"))
    burst = int(unit.value("Unit", "StartLimitBurst"))
    # The limit must be reachable, or it never stops a crash loop: `burst` restarts need at
    # least burst * RestartSec of the interval.
    assert burst * float(unit.value("Service", "RestartSec").rstrip("s")) < interval
    assert unit.value("Service", "Type") == "exec"  # a missing binary fails the start, not later


def test_the_one_machine_unit_listens_on_loopback_only():
    assert re.search(r"--endpoint tcp/127\.0\.0\.1:\d+", load("armhand-up.service").value("Service", "ExecStart"))


def _kernel_refuses_write_execute() -> bool:
    """Whether PR_SET_MDWE exists here (Linux 6.3+), tried in a child."""
    code = "import ctypes, sys; sys.exit(ctypes.CDLL(None).prctl(65, 1, 0, 0, 0) != 0)"
    return subprocess.run([sys.executable, "-c", code]).returncode == 0


@pytest.mark.skipif(not hasattr(ctypes, "CDLL") or not _kernel_refuses_write_execute(),
                    reason="the kernel has no PR_SET_MDWE (Linux 6.3+) to stand for MemoryDenyWriteExecute=")
def test_numba_cannot_run_without_writable_executable_memory():
    """Why the numba units lack MemoryDenyWriteExecute=yes: under the kernel's equivalent
    (PR_SET_MDWE, which newer systemd uses for it too) numba fails as soon as it loads a kernel
    (the kinematics load theirs on first use or at warm-up, not at import); the router is fine."""
    code = ("import ctypes; assert ctypes.CDLL(None).prctl(65, 1, 0, 0, 0) == 0\n"
            "import {module}\n")
    kernels = code.format(module="armhand.kinematics") + "armhand.kinematics.warmup()\n"
    numba = subprocess.run([sys.executable, "-c", kernels],
                           capture_output=True, text=True, timeout=120)
    assert numba.returncode != 0 and "executable memory" in numba.stderr, numba.stderr
    router = subprocess.run([sys.executable, "-c", code.format(module="armhand.client.cli.router_command")],
                            capture_output=True, text=True, timeout=120)
    assert router.returncode == 0, router.stderr
