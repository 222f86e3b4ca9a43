"""`armhand record` as a real process: SIGTERM (or SIGINT) mid-recording still leaves a
complete file, and it prints what it recorded."""

from __future__ import annotations

import asyncio
import signal
import subprocess
import sys

import numpy as np
import pytest

from armhand.client.monitor import entity_paths as paths
from armhand.runtime import Node
from armhand.schemas import KeySpace
from armhand.tools.synthetic_cell import SyntheticCell
from tests.fixtures.zenoh_helpers import connect_config
from tests.monitor.monitor_harness import PREFIX
from tests.monitor.recording import Recording

CLI = [sys.executable, "-m", "armhand.client.cli.main"]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_recording_survives_a_signal_and_reports_per_key(tmp_path, zenoh_endpoint, signum):
    path = tmp_path / "run.rrd"
    recorder = subprocess.Popen([*CLI, "record", str(path), "--prefix", PREFIX, "--listen", zenoh_endpoint,
                                 "--no-multicast-scouting", "--batch-ms", "5000"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    arm_count, hand_count = 12, 60

    async def publish():
        node = await Node.open(connect_config(zenoh_endpoint), KeySpace(PREFIX), "synthetic-cell")
        try:
            cell = SyntheticCell(node)
            await cell.wait_for_subscribers(30.0)
            for i in range(hand_count):
                if i % 5 == 0:
                    cell.publish_arm(cell.arm_joints_at(i * 0.01))
                cell.publish_hand(cell.hand_joints_at(i * 0.01))
                await asyncio.sleep(0.003)
            cell.publish_event("arm", "alarm", "alarm 1300: servo off", level="error")
            await asyncio.sleep(0.3)  # in the recorder's inbox, not logged yet: batches are 5 s here
        finally:
            node.close()

    try:
        asyncio.run(publish())
        recorder.send_signal(signum)
        out, err = recorder.communicate(timeout=30)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
    assert recorder.returncode == 0, err
    assert f"recorded {arm_count + hand_count + 1} messages" in out
    lines = {line.split()[0]: line.split() for line in out.splitlines() if line.startswith(PREFIX)}
    assert lines[f"{PREFIX}/arm/state"][1:4] == [str(arm_count), "1", "0"]  # messages, runs, gaps
    assert lines[f"{PREFIX}/hand/state"][1:4] == [str(hand_count), "1", "0"]
    rec = Recording(path)
    assert len(rec.rows[paths.ARM_JOINTS]) == arm_count
    assert sorted(rec.by_seq(paths.HAND_JOINTS, paths.HAND_SEQ, "Scalars:scalars")) == list(range(1, hand_count + 1))
    assert ("alarm: alarm 1300: servo off", "ERROR") in rec.text_log("/log/arm")
    assert np.isfinite(np.array(rec.column(paths.ARM_JOINTS, "Scalars:scalars"))).all()


def test_record_without_traffic_writes_a_valid_empty_recording(tmp_path):
    path = tmp_path / "empty.rrd"
    result = subprocess.run([*CLI, "record", str(path), "--duration", "0.2", "--no-multicast-scouting",
                             "--prefix", "armhand-nobody"],
                            capture_output=True, text=True, timeout=60)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "recorded 0 messages" in result.stdout and "no messages" in result.stdout
    rec = Recording(path)
    assert "/tf_static" in rec.entities and paths.WORLD_AXES in rec.entities
