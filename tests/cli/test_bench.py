"""`armhand bench`: the parts it lists and its refusals (the load part's JSON document is
checked by tests/load, from its 60 s run)."""

from __future__ import annotations

import subprocess
import sys

CLI = [sys.executable, "-m", "armhand.client.cli.main", "bench"]


def test_help_lists_every_part_with_the_load_options():
    result = subprocess.run([*CLI, "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for word in ("kin", "arm", "hand", "coord", "monitor", "load",
                 "--duration", "--subscribers", "--commanders", "--json"):
        assert word in result.stdout


def test_an_unknown_part_is_refused():
    result = subprocess.run([*CLI, "teleport"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "unknown part teleport" in result.stderr
