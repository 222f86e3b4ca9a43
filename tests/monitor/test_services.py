"""The monitor watching the real services: the arm server on the CR1 simulator and the hand
server on the SSC-32 simulator, each over a real pty, commanded through the client API."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from armhand.client import Refused
from armhand.client.monitor import entity_paths as paths
from armhand.kinematics import Talos, transform_error
from tests.fixtures import arm_cell as arm_cell_module
from tests.fixtures import hand_cell as hand_cell_module
from tests.monitor.monitor_harness import monitor_running
from tests.monitor.recording import Recording, compose, latest_at

pytestmark = pytest.mark.timeout(90)


TARGET_Q = [20.0, 40.0, 110.0, 10.0, 50.0, 30.0]


def contiguous(seqs) -> bool:
    seqs = sorted(seqs)
    return seqs == list(range(seqs[0], seqs[-1] + 1))


async def test_monitor_follows_the_arm_server(tmp_path, zenoh_endpoint):
    async with arm_cell_module.arm_cell(tmp_path, zenoh_endpoint) as arm:
        await arm.ready()
        async with monitor_running(tmp_path, "--prefix", arm_cell_module.PREFIX, "--connect", zenoh_endpoint,
                                   "--joint-hz", "0") as m:  # fmt: skip
            await asyncio.sleep(0.5)  # a few states at rest
            await arm.arm.mvj(TARGET_Q)
            await arm.arm.wait_stop(timeout_s=15)
            with pytest.raises(Refused):
                await arm.arm.mvj([0.0, 0.0, 300.0, 0.0, 0.0, 0.0])
            await asyncio.sleep(0.5)
        robot = arm.server.robot
    rec = Recording(m.path)
    arm_rows = rec.by_seq(paths.ARM_JOINTS, paths.ARM_SEQ, "Scalars:scalars")
    assert len(arm_rows) >= 8 and contiguous(arm_rows)  # every state the server published meanwhile
    assert m.pipeline.stats.total_missing == 0
    np.testing.assert_allclose(arm_rows[max(arm_rows)], TARGET_Q, atol=0.01)
    # The tool frame at every state is FK of that state's joints (default TOOL and BASE) ...
    arm_tf = rec.transforms(paths.TF_ARM, paths.ARM_SEQ)
    tool = {seq: T for seq, _, child, T in arm_tf if child == "tool"}
    assert set(tool) == set(arm_rows)
    for seq, q in arm_rows.items():
        assert_pose_m(tool[seq], robot.fk(np.array(q))[0])
    # ... and the animated URDF ends where the move went.
    frames = {**rec.static_transforms(), **latest_at(arm_tf, max(arm_rows))}
    assert_pose_m(compose(frames, "flange", "world"), robot.fk(np.array(TARGET_Q), tool=np.eye(4))[0])
    log = rec.text_log("/log/arm")
    assert any(text.startswith("accepted mvj") and level == "INFO" for text, level in log)
    assert any(text.startswith("done mvj") for text, _ in log)
    assert any(text.startswith("refused mvj") and "J3" in text and level == "WARN" for text, level in log)


async def test_monitor_follows_the_hand_server(tmp_path, zenoh_endpoint):
    async with hand_cell_module.hand_cell(tmp_path, zenoh_endpoint) as hand:
        lo, hi = hand.server.cal.usable_lo, hand.server.cal.usable_hi
        q = lo + 0.4 * (hi - lo)
        q[0, :4] = 0.0
        async with monitor_running(tmp_path, "--prefix", hand_cell_module.PREFIX, "--connect", zenoh_endpoint,
                                   "--joint-hz", "0") as m:  # fmt: skip
            await asyncio.sleep(0.3)
            await hand.client.hand.move(q, ms=300)
            await hand.client.hand.wait_stop(timeout_s=5)
            await asyncio.sleep(0.3)
    rec = Recording(m.path)
    rows = rec.by_seq(paths.HAND_JOINTS, paths.HAND_SEQ, "Scalars:scalars")
    assert len(rows) >= 30 and contiguous(rows)  # ~100 Hz from the server, none lost
    assert m.pipeline.stats.total_missing == 0
    cells = [j.drive.index for j in m.pipeline.cell.hand_joints.joints]
    np.testing.assert_allclose(rows[max(rows)], [q[r, c] for r, c in cells], atol=0.6)  # whole microseconds
    assert ("done move: hand move finished", "INFO") in rec.text_log("/log/hand")
    frames = {**rec.static_transforms(), **latest_at(rec.transforms(paths.TF_HAND, paths.HAND_SEQ), max(rows))}
    J = np.zeros((4, 5))  # the joints as logged (fingers 1-4 have no q1: 0)
    for k, (r, c) in enumerate(cells):
        J[r, c] = rows[max(rows)][k]
    tips = Talos().fk(J)
    for k, finger in enumerate(("index", "middle", "ring", "little", "thumb")):
        assert_pose_m(compose(frames, f"{finger}_tip", "palm"), tips[k])


def assert_pose_m(T_metres, T_mm) -> None:
    T = np.array(T_metres)
    T[:3, 3] *= 1000.0
    dp, dr = transform_error(T, T_mm)
    assert dp < 0.01 and dr < 1e-5, (dp, dr)
