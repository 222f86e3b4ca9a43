"""`armhand serve kin` and `armhand kin ...` as real processes over loopback Zenoh."""

from __future__ import annotations

import re
import subprocess
import sys
import time

import pytest

from tests.fixtures.cli_in_process import run_cli_blocking
from tests.fixtures.process_groups import OWN_GROUP, end_group

CLI = [sys.executable, "-m", "armhand.client.cli.main"]


def armhand(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


def test_help_lists_every_subcommand_and_marks_the_unbuilt_ones():
    result = armhand("--help")
    assert result.returncode == 0
    for name in ("demo", "up", "sim cr1", "sim ssc32", "sim vision", "serve arm", "serve hand", "serve kin",
                 "serve coord", "arm", "hand", "kin", "state", "monitor", "record", "router", "bench"):
        assert f"  {name} " in result.stdout
    assert "[needs " not in result.stdout  # the workspace installs every distribution
    unknown = armhand("teleport")
    assert unknown.returncode == 2 and "unknown command" in unknown.stderr


def test_a_command_whose_distribution_is_missing_is_marked_and_names_it(monkeypatch, capsys):
    from armhand.client.cli import main, registry

    missing = registry.Command(("warp",), "armhand.nowhere.warp_command", "not a real command", "armhand-nowhere")
    monkeypatch.setattr(registry, "COMMANDS", (*registry.COMMANDS, missing))
    monkeypatch.setattr(main, "COMMANDS", registry.COMMANDS)
    assert re.search(r"warp +not a real command +\[needs armhand-nowhere\]", main._usage())
    assert main.main(["warp"]) == 2
    assert "armhand warp needs armhand-nowhere: pip install armhand-nowhere" in capsys.readouterr().err


@pytest.fixture
def kin_service(zenoh_endpoint):
    process = subprocess.Popen(
        [*CLI, "serve", "kin", "--prefix", "armhand-cli", "--listen", zenoh_endpoint, "--no-multicast-scouting"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, **OWN_GROUP,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # ready once it answers (asked in this process: a CLI process per probe
        # would take the cores the service needs to start)
        probe = run_cli_blocking("kin", "fk", "0", "30", "100", "0", "45", "0", *flags(zenoh_endpoint))
        if probe.returncode == 0:
            break
        time.sleep(0.3)
    yield zenoh_endpoint
    assert end_group(process, timeout=10) == 0


def flags(endpoint: str) -> list[str]:
    return ["--prefix", "armhand-cli", "--connect", endpoint, "--no-multicast-scouting"]


def test_kin_fk_ik_and_refusal_through_the_service(kin_service):
    fk = armhand("kin", "fk", "0", "30", "100", "0", "45", "0", *flags(kin_service))
    assert fk.returncode == 0, fk.stderr
    assert "FL1 = 7 (RAN)" in fk.stdout and "507.482" in fk.stdout
    ik = armhand("kin", "ik", "300", "0", "400", "180", "0", "180", *flags(kin_service))
    assert ik.returncode == 0 and "7 RAN" in ik.stdout
    refused = armhand("kin", "fk", "0", "0", "300", "0", "0", "0", *flags(kin_service))
    assert refused.returncode == 1 and "refused (out_of_range): J3 = 300" in refused.stderr


def test_kin_without_a_service_says_so():
    result = armhand(
        "kin", "fk", "0", "30", "100", "0", "45", "0", "--prefix", "nobody-here", "--no-multicast-scouting"
    )
    assert result.returncode == 3 and "no kin service" in result.stderr
