"""Each host role's wheels alone, in a fresh venv (roles.py): every armhand module there
imports, every subcommand the role uses prints its help, and a command whose distribution
the role lacks says which one to install."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from armhand.client.cli.registry import COMMANDS
from tests.install import roles

HERE = Path(__file__).resolve().parent
pytestmark = [pytest.mark.install, pytest.mark.timeout(1200)]  # the first test may build every venv (up to 900 s)

# The armhand distributions each role ends up with, its requirements' dependencies included.
_BASE = {"armhand-schemas", "armhand-runtime", "armhand-client"}
EXPECTED_DISTRIBUTIONS = {
    "arm-pc": _BASE | {"armhand-arm", "armhand-kinematics", "armhand-kinservice", "armhand-coordinator"},
    "hand-pc": _BASE | {"armhand-hand"},
    "vision-pc": _BASE | {"armhand-coordinator", "armhand-kinematics"},
    "logger-pc": _BASE | {"armhand-kinematics"},
    "operator": _BASE,
    "one-machine": _BASE | {"armhand-arm", "armhand-hand", "armhand-kinematics", "armhand-kinservice",
                            "armhand-coordinator", "armhand-cell"},
}
# Every registered command; each role venv's `armhand --help` must list exactly these.
ALL_COMMANDS = tuple(command.name for command in COMMANDS)


def _probe(venv: Path, *args: str, timeout: float = 600) -> dict:
    result = subprocess.run([str(venv / "bin" / "python"), "-I", "-B", str(HERE / "role_probe.py"), *args],
                            capture_output=True, text=True, timeout=timeout, env=roles.venv_env(venv), cwd="/")
    assert result.returncode == 0, f"role probe failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return json.loads(result.stdout.strip().splitlines()[-1])


def _armhand(venv: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(venv / "bin" / "armhand"), *args], capture_output=True, text=True, timeout=300,
                          env=roles.venv_env(venv), cwd="/")


@pytest.fixture(scope="module")
def venvs() -> dict[str, Path]:
    return roles.build_all()


@pytest.mark.parametrize("role", list(roles.ROLES))
def test_every_installed_module_imports(venvs, role):
    without_monitor = not any("[monitor]" in r for r in roles.ROLES[role]) and role != "one-machine"
    found = _probe(venvs[role], "modules",
                   *(["armhand.client.monitor", "armhand.client.recordings"] if without_monitor else []))
    assert set(found["distributions"]) == EXPECTED_DISTRIBUTIONS[role]
    assert all(Path(p).is_relative_to(venvs[role]) for p in found["path"]), found["path"]  # nothing of the workspace
    assert found["modules"], "no armhand module found"
    assert not any(m.startswith("armhand.tools") for m in found["modules"])  # developer tools stay off hosts
    assert not found["failed"], "modules that do not import:\n" + "\n".join(
        f"{m}: {e}" for m, e in found["failed"].items()
    )


@pytest.mark.parametrize("role", list(roles.ROLES))
def test_every_subcommand_the_role_uses_prints_help(venvs, role):
    top = _armhand(venvs[role], "--help")  # the console script itself
    assert top.returncode == 0, top.stderr
    results = _probe(venvs[role], "help", *roles.ROLE_COMMANDS[role])
    broken = {c: r for c, r in results.items() if r["code"] != 0 or f"usage: armhand {c}" not in r["stdout"]}
    assert not broken, json.dumps(broken, indent=1)
    listing = _listing(top.stdout)
    assert all(listing[c] is None for c in roles.ROLE_COMMANDS[role]), listing


def _listing(usage: str) -> dict[str, str | None]:
    """`armhand --help`'s commands, each with the distribution it is marked as needing (or None)."""
    found = {}
    for line in usage.splitlines():
        names = [c for c in ALL_COMMANDS if line.startswith(f"  {c} ")]
        if names:
            needs = line.rpartition("[needs ")[2][:-1] if line.endswith("]") and "[needs " in line else None
            found[max(names, key=len)] = needs
    assert set(found) == set(ALL_COMMANDS), usage
    return found


@pytest.mark.parametrize("role", list(roles.ROLES))
def test_a_command_the_role_lacks_names_the_distribution_to_install(venvs, role):
    missing = [c for c in ALL_COMMANDS if c not in roles.ROLE_COMMANDS[role]]
    assert "bench" in missing  # armhand-tools is on no host
    results = _probe(venvs[role], "help", *missing)
    listing = _listing(_armhand(venvs[role], "--help").stdout)
    for command, result in results.items():
        if result["code"] == 0:  # present anyway (one machine has everything but the tools)
            assert f"usage: armhand {command}" in result["stdout"]
            continue
        assert result["code"] == 2, result
        assert f"armhand {command} needs armhand-" in result["stderr"] and "pip install " in result["stderr"], result
        assert "issue" not in result["stderr"] and "Traceback" not in result["stderr"], result
        assert listing[command] and listing[command].startswith("armhand-"), listing
    bench = _armhand(venvs[role], "bench", "kin")
    assert bench.returncode == 2 and "armhand bench needs armhand-tools: pip install armhand-tools" in bench.stderr


@pytest.mark.parametrize("role", ["operator", "hand-pc", "arm-pc"])
def test_kin_local_computes_or_names_the_kinematics_distribution(venvs, role):
    result = _armhand(venvs[role], "kin", "--local", "--json", "fk", "0", "30", "100", "0", "45", "0")
    if "armhand-kinematics" in EXPECTED_DISTRIBUTIONS[role]:
        assert result.returncode == 0, result.stderr
        assert json.loads(result.stdout)["pose"][:3] == pytest.approx([507.4817, 0.0, 420.7187], abs=1e-3)
    else:
        assert result.returncode == 2
        assert "armhand kin --local needs armhand-kinematics: pip install armhand-kinematics" in result.stderr
        assert "Traceback" not in result.stderr
