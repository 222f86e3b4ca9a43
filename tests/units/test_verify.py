"""`systemd-analyze verify` and `systemd-analyze security` on every unit of deploy/systemd.

verify checks that each ExecStart binary exists, so the units (and their drop-in folders) are
copied into a temporary unit directory with /opt/armhand/bin/ pointed at a real install of
armhand; everything else is the shipped text. systemd-analyze works offline (no running
systemd needed). Skipped where systemd-analyze is not installed."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.units.unit_files import SYSTEMD, all_units

SYSTEMD_ANALYZE = shutil.which("systemd-analyze")
pytestmark = pytest.mark.skipif(SYSTEMD_ANALYZE is None, reason="systemd-analyze is not installed (Debian: systemd)")
# systemd-analyze security's exposure score, 0 (locked down) to 10; the units score 1.4-1.8
# with systemd 252. Above this, a hardening setting has gone missing.
MOST_EXPOSURE = 2.0


@pytest.fixture(scope="module")
def unit_dir(tmp_path_factory):
    """deploy/systemd copied, ExecStart's /opt/armhand/bin/ pointed at this test's armhand."""
    target = tmp_path_factory.mktemp("systemd")
    shutil.copytree(SYSTEMD, target, dirs_exist_ok=True)
    armhand = Path(sys.executable).with_name("armhand")  # the workspace venv's
    assert armhand.is_file(), f"no {armhand}"
    for path in [*target.glob("*.service"), *target.glob("*.d/*.conf")]:
        path.write_text(path.read_text().replace("/opt/armhand/bin/armhand", str(armhand)))
    return target


def _analyze(unit_dir, *args: str) -> subprocess.CompletedProcess:
    # The copy first, then systemd's own unit directories (for network-online.target & co).
    env = dict(os.environ, SYSTEMD_UNIT_PATH=f"{unit_dir}:", SYSTEMD_LOG_COLOR="0", SYSTEMD_PAGER="")
    return subprocess.run([SYSTEMD_ANALYZE, *args], env=env, capture_output=True, text=True, timeout=120)


UNITS = [u.name for u in all_units()] + [p.name for p in sorted(SYSTEMD.glob("*.target"))]


def test_verify_finds_nothing_to_say(unit_dir):
    result = _analyze(unit_dir, "verify", "--man=no", *UNITS)
    said = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    # Only lines about our units count: a host's own units may have warnings of their own.
    ours = [line for line in said if str(unit_dir) in line or "armhand" in line]
    assert result.returncode == 0 and not ours, "\n".join(said)


def test_verify_would_catch_a_unit_systemd_does_not_understand(unit_dir, tmp_path):
    """The check itself: a key systemd 252 does not know (RestartSteps= came in 254) is reported."""
    broken = tmp_path / "armhand-broken.service"
    broken.write_text(
        (unit_dir / "armhand-router.service").read_text().replace("[Service]", "[Service]\nRestartSteps=5")
    )
    result = _analyze(tmp_path, "verify", "--man=no", broken.name)
    output = result.stdout + result.stderr
    if "RestartSteps" not in output:
        pytest.skip("this systemd knows RestartSteps= (254 or later): nothing to catch with it")
    assert re.search(r"Unknown key .RestartSteps.", output), output


@pytest.mark.parametrize("unit", [u for u in UNITS if u.endswith(".service")])
def test_security_exposure_is_low(unit_dir, unit):
    result = _analyze(unit_dir, "security", "--offline=yes", "--no-pager", unit)
    if "--offline" in result.stderr and result.returncode != 0:
        pytest.skip(f"systemd-analyze security has no --offline here: {result.stderr.strip()}")
    found = re.search(r"Overall exposure level for \S+: (\d+\.\d)", result.stdout)
    assert found, result.stdout + result.stderr
    assert float(found.group(1)) <= MOST_EXPOSURE, result.stdout
