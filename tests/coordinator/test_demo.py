"""`armhand demo` end to end, headless: the whole cell on simulators, a recording, exit 0."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from armhand.client.monitor import entity_paths as paths
from tests.monitor.recording import Recording

pytestmark = pytest.mark.cell


def test_demo_picks_and_places_and_leaves_a_recording(tmp_path):
    save = tmp_path / "demo.rrd"
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run(
        [sys.executable, "-m", "armhand.client.cli.main", "demo", "--save", str(save), "--prefix", "armhand-t-demo"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
        env=env,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "'pick-and-place cube': done, 10 steps" in result.stdout
    assert "check 'check the place': ok, cube seen " in result.stdout
    assert f"open it with: uv run rerun {save}" in result.stdout
    recording = Recording(save)
    assert {paths.ARM_JOINTS, paths.HAND_JOINTS, paths.TOOL_PATH, paths.COORD_STEP} <= recording.entities
    assert len(recording.rows[paths.ARM_JOINTS]) > 20  # the arm moved through the whole sequence
    # The monitor drew the cube where the camera saw it: on the table, up in the hand, at its place.
    centres_mm = np.array([row[0] for row in recording.column(f"{paths.VISION_3D}/cam0", "Boxes3D:centers")]) * 1e3
    assert np.allclose(centres_mm[0], [350.0, 0.0, 30.0], atol=1e-3), centres_mm[0]
    assert centres_mm[:, 2].max() > 100.0  # lifted with the hand
    assert np.linalg.norm(centres_mm[-1] - [300.0, 150.0, 30.0]) <= 10.0, centres_mm[-1]
    logs = [
        text for entity in recording.entities if entity.startswith(paths.LOG) for text, _ in recording.text_log(entity)
    ]
    assert any("done" in text for text in logs)
