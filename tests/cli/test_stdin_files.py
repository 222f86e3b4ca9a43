"""`-` as a file argument reads standard input: through a real pipe into a real process for a
joint-matrix file (`kin hand-fk -`, `hand move -`) and the service settings (`up --config -`)."""

from __future__ import annotations

import json
import subprocess
import sys

from armhand.client.cli import exit_codes
from tests.fixtures.cli_in_process import run_cli_blocking

CLI = [sys.executable, "-m", "armhand.client.cli.main"]
NOBODY = ["--prefix", "armhand-nobody-here", "--no-multicast-scouting"]
GRASP = "q = [[0, 0, 0, 0, 0], [30, 30, 30, 30, -20], [40, 40, 40, 40, 20], [30, 30, 30, 30, 20]]\n"


def _piped(text: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], input=text, capture_output=True, text=True, timeout=60)


def test_a_matrix_file_on_standard_input_is_the_file(tmp_path):
    grasp = tmp_path / "grasp.toml"
    grasp.write_text(GRASP)
    from_file = run_cli_blocking("kin", "--local", "--json", "hand-fk", str(grasp))
    assert from_file.returncode == exit_codes.OK, from_file.stderr
    piped = _piped(GRASP, "kin", "hand-fk", "-", "--local", "--json")
    assert piped.returncode == exit_codes.OK, piped.stderr
    assert json.loads(piped.stdout) == json.loads(from_file.stdout)


def test_a_move_read_from_standard_input_is_sent():
    # Parsed and checked, then sent: nobody serves this prefix, so the exit is 3, not 2.
    piped = _piped(GRASP, "hand", "move", "-", "--ms", "500", *NOBODY)
    assert piped.returncode == exit_codes.UNAVAILABLE, piped.stderr
    assert "no hand service answers" in piped.stderr


def test_empty_standard_input_is_refused_naming_what_is_missing():
    result = run_cli_blocking("hand", "move", "-", *NOBODY)  # the in-process stdin is empty
    assert result.returncode == exit_codes.USAGE
    assert "standard input: no 'q' matrix in the file" in result.stderr


def test_service_settings_on_standard_input():
    piped = _piped('[up]\nservices = ["arm", "teleport"]\n', "up", "--config", "-", *NOBODY)
    assert piped.returncode == exit_codes.USAGE, piped.stderr
    assert "unknown service teleport in [up] services" in piped.stderr
