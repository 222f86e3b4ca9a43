"""The monitor against publishers of real Zenoh traffic: what it logs, read back from the
recording with RrdReader."""

from __future__ import annotations

import asyncio
import time

import numpy as np
import pytest

from armhand.client.monitor import entity_paths as paths
from armhand.kinematics import ArmHand, matrix_to_xyzabc, transform_error, xyzabc_to_matrix
from tests.monitor.monitor_harness import monitored, wait_until
from tests.monitor.recording import Recording, compose, latest_at
from tests.monitor.trajectories import arm_trajectory, hand_trajectory

pytestmark = pytest.mark.timeout(60)

CELL = ArmHand()
ARM_STATES = 40
HAND_STATES = 120


async def test_states_events_and_vision_land_in_the_recording(tmp_path, zenoh_endpoint):
    base = [100.0, -50.0, 20.0, 0.0, 0.0, 30.0]
    camera = [350.0, 0.0, 800.0, 180.0, 0.0, 0.0]

    target_T, _ = CELL.arm.fk(arm_trajectory(ARM_STATES)[-1], tool=CELL.tool, base=base)

    async with monitored(
        tmp_path, zenoh_endpoint, "--camera", "cam0=" + ",".join(map(str, camera)), "--joint-hz", "0"
    ) as m:
        cell = m.publisher
        cell.base = base
        vision = cell.node.publisher(cell.node.keys.vision_objects("cam0"))
        cell._vision["cam0"] = vision
        await wait_until(lambda: vision._publisher.matching_status.matching)
        arm_q, hand_q = arm_trajectory(ARM_STATES), hand_trajectory(HAND_STATES)
        cell.publish_event(
            "arm", "accepted", "mov to P1", op="mov", data={"target_pose": matrix_to_xyzabc(target_T).tolist()}
        )
        cell.publish_coord("running", 1, 3, elapsed_s=0.1)
        for i in range(HAND_STATES):
            if i % 3 == 0 and i // 3 < ARM_STATES:
                cell.publish_arm(arm_q[i // 3])
            cell.publish_hand(hand_q[i])
            await asyncio.sleep(0.002)
        cell.publish_event("arm", "refused", "J3 = 300 deg is outside 50..170 deg", level="warning", op="mvj",
                           data={"code": "out_of_range"})  # fmt: skip
        cell.publish_event("arm", "alarm", "alarm 1300: servo off", level="error")
        cell.publish_event("hand", "done", "hand move finished", op="move")
        cell.publish_coord("done", 3, 3, elapsed_s=2.0)
        cell.publish_vision("cam0", [("o1", "cube", [10.0, 20.0, 700.0, 0.0, 0.0, 90.0])], image_t=time.time())
        await wait_until(lambda: m.pipeline.inbox.received >= ARM_STATES + HAND_STATES + 7)
    stats = {row["key"]: row for row in m.pipeline.stats.as_rows()}
    assert stats["armhand-monitor-test/arm/state"]["messages"] == ARM_STATES
    assert stats["armhand-monitor-test/hand/state"]["messages"] == HAND_STATES
    assert m.pipeline.stats.total_missing == 0

    rec = Recording(m.path)
    expected = {paths.ARM_JOINTS, paths.HAND_JOINTS, paths.ARM_SPEED, paths.ARM_OVERRIDE, paths.TF_ARM, paths.TF_HAND,
                paths.TOOL, paths.TOOL_PATH, paths.TARGET, "/tf_static", "/log/arm", "/log/hand", "/log/coord",
                f"{paths.VISION_3D}/cam0", f"{paths.CAMERAS_3D}/cam0", paths.WORLD_AXES, paths.PALM_AXES}  # fmt: skip
    assert expected <= rec.entities
    assert any(e.startswith("/cell/rv2a_talos/visual_geometries/") for e in rec.entities)

    # One plot row per published state, numbered 1..N by the publisher's seq: no gaps.
    arm_rows = rec.by_seq(paths.ARM_JOINTS, paths.ARM_SEQ, "Scalars:scalars")
    hand_rows = rec.by_seq(paths.HAND_JOINTS, paths.HAND_SEQ, "Scalars:scalars")
    assert sorted(arm_rows) == list(range(1, ARM_STATES + 1))
    assert sorted(hand_rows) == list(range(1, HAND_STATES + 1))
    np.testing.assert_allclose(np.array([arm_rows[s] for s in sorted(arm_rows)]), arm_trajectory(ARM_STATES))

    # The tool frame logged at a seq is FK of the joints logged at that seq (with TOOL, BASE) ...
    arm_tf = rec.transforms(paths.TF_ARM, paths.ARM_SEQ)
    tool = {time: T for time, parent, child, T in arm_tf if (parent, child) == ("world", "tool")}
    assert sorted(tool) == list(range(1, ARM_STATES + 1))
    for seq, q in arm_rows.items():
        fk, _ = CELL.arm.fk(np.array(q), tool=cell.tool, base=base)
        assert_pose_m(tool[seq], fk)
    # ... and so is the animated URDF: tf_static + the joint transforms logged up to that seq.
    static = rec.static_transforms()
    for seq in (1, ARM_STATES // 2, ARM_STATES):
        frames = {**static, **latest_at(arm_tf, seq)}
        q = np.array(arm_rows[seq])
        assert_pose_m(compose(frames, "flange", "world"), CELL.arm.fk(q, tool=np.eye(4), base=base)[0])
        assert_pose_m(compose(frames, "palm", "world"), CELL.arm.fk(q, tool=CELL.tool, base=base)[0])
    # The fingertips follow the hand joints logged at a hand seq.
    hand_tf = rec.transforms(paths.TF_HAND, paths.HAND_SEQ)
    seq = HAND_STATES // 2
    frames = {**static, **latest_at(hand_tf, seq)}
    J = hand_trajectory(HAND_STATES)[seq - 1]
    tips = CELL.hand.fk(J)
    for k, finger in enumerate(("index", "middle", "ring", "little", "thumb")):
        assert_pose_m(compose(frames, f"{finger}_tip", "palm"), tips[k])

    # Events are in the text logs with their levels.
    arm_log = rec.text_log("/log/arm")
    assert ("accepted mov: mov to P1", "INFO") in arm_log
    assert ("refused mvj: J3 = 300 deg is outside 50..170 deg (out_of_range)", "WARN") in arm_log
    assert ("alarm: alarm 1300: servo off", "ERROR") in arm_log
    assert ("done move: hand move finished", "INFO") in rec.text_log("/log/hand")
    coord_log = [text for text, _ in rec.text_log("/log/coord")]
    assert any(text.startswith("running 'pick' step 1/3") for text in coord_log)
    assert any(text.startswith("done 'pick' step 3/3") for text in coord_log)

    # The target of the accepted move, and the vision object in the world.
    (_, parent, child, target), = rec.transforms(paths.TARGET, paths.TIME)
    assert (parent, child) == ("world", "target")
    assert_pose_m(target, target_T)
    boxes = rec.column(f"{paths.VISION_3D}/cam0", "Boxes3D:centers")
    expected_centre = (xyzabc_to_matrix(camera) @ xyzabc_to_matrix([10.0, 20.0, 700.0, 0.0, 0.0, 90.0]))[:3, 3] / 1000.0
    np.testing.assert_allclose(boxes[-1][0], expected_centre, atol=1e-6)


def assert_pose_m(T_metres: np.ndarray, T_mm: np.ndarray) -> None:
    """A logged pose (metres, float32 in the recording) against a kinematics pose (mm)."""
    T = np.array(T_metres)
    T[:3, 3] *= 1000.0
    dp, dr = transform_error(T, T_mm)
    assert dp < 0.01 and dr < 1e-5, (dp, dr)  # float32 storage: ~1e-7 relative


async def test_a_slow_logger_does_not_hold_up_the_subscriptions(tmp_path, zenoh_endpoint):
    """While every batch takes 1 s to log, samples keep arriving at 100 Hz; nothing is
    lost, the logging catches up afterwards."""
    published = 150

    def slow_down(pipeline):
        original = pipeline.cell.log_hand_states

        def slow(states):
            time.sleep(1.0)
            original(states)

        pipeline.cell.log_hand_states = slow

    async with monitored(tmp_path, zenoh_endpoint, before_start=slow_down) as m:
        start = time.monotonic()
        arrival_lag = []
        for i in range(published):
            m.publisher.publish_hand(hand_trajectory(published)[i])
            await asyncio.sleep(0.01)
            arrival_lag.append(i + 1 - m.pipeline.inbox.received)
        elapsed = time.monotonic() - start
        await wait_until(lambda: m.pipeline.inbox.received >= published)
        backlog_seen = max(arrival_lag)
    assert elapsed < 3.0  # publishing and receiving were never held up by the logging
    # Samples reached the inbox as they came (a blocked subscription would lag ~100 behind).
    assert backlog_seen <= 25
    assert m.pipeline.stats.of("armhand-monitor-test/hand/state").messages == published
    rec = Recording(m.path)
    assert sorted(rec.by_seq(paths.HAND_JOINTS, paths.HAND_SEQ, "Scalars:scalars")) == list(range(1, published + 1))


async def test_joint_transforms_are_capped_but_every_state_is_plotted(tmp_path, zenoh_endpoint):
    async with monitored(tmp_path, zenoh_endpoint, "--joint-hz", "20") as m:
        J = hand_trajectory(100)
        for i in range(100):
            m.publisher.publish_hand(J[i])
            await asyncio.sleep(0.005)
        for _ in range(20):  # the hand rests: its final pose is logged once the interval has passed
            m.publisher.publish_hand(J[-1], moving=False)
            await asyncio.sleep(0.005)
        await wait_until(lambda: m.pipeline.inbox.received >= 120)
    rec = Recording(m.path)
    assert len(rec.rows[paths.HAND_JOINTS]) == 120
    hand_tf = rec.transforms(paths.TF_HAND, paths.HAND_SEQ)
    per_joint = len(hand_tf) / 16
    assert per_joint < 60  # 0.6 s of motion at <= 20 Hz, not 100 rows per joint
    frames = {**rec.static_transforms(), **latest_at(hand_tf, 120)}
    assert_pose_m(compose(frames, "thumb_tip", "palm"), CELL.hand.fk(hand_trajectory(100)[-1])[4])


@pytest.mark.parametrize("kind", ["objects", "image"])
async def test_unknown_vision_payloads_are_counted_not_fatal(tmp_path, zenoh_endpoint, kind):
    async with monitored(tmp_path, zenoh_endpoint) as m:
        node = m.publisher.node
        publisher = node.session.declare_publisher(f"{node.keys.prefix}/vision/camX/{kind}")
        await wait_until(lambda: publisher.matching_status.matching)
        publisher.put(b"\x93not a map")
        m.publisher.publish_hand(hand_trajectory(2)[0])
        await wait_until(lambda: m.pipeline.inbox.received >= 2)
        publisher.undeclare()
    rec = Recording(m.path)
    assert any("camX" in text and level == "WARN" for text, level in rec.text_log(paths.MONITOR_LOG))
    assert len(rec.rows[paths.HAND_JOINTS]) == 1


async def test_an_alarm_standing_before_the_monitor_listened_is_logged_once(tmp_path, zenoh_endpoint):
    from armhand.schemas.arm import Alarm

    async with monitored(tmp_path, zenoh_endpoint) as m:
        cell = m.publisher
        for i in range(3):
            state = cell.arm_state(arm_trajectory(3)[i])
            state.alarm = Alarm(no=1300, message="servo off")
            cell.arm_pub.publish(state)
        await wait_until(lambda: m.pipeline.inbox.received >= 3)
    lines = Recording(m.path).text_log("/log/arm")
    assert lines == [("alarm 1300 standing: servo off", "ERROR")]


def tiny_png() -> bytes:
    """A valid 2x2 grey PNG, written out by hand (no imaging library needed)."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    rows = b"".join(b"\x00" + bytes([128, 128]) for _ in range(2))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))  # fmt: skip


async def test_camera_images_are_logged_bare_or_in_a_map(tmp_path, zenoh_endpoint):
    from armhand.schemas import encode

    image_t = time.time() - 0.5

    async with monitored(tmp_path, zenoh_endpoint) as m:
        node = m.publisher.node
        publisher = node.session.declare_publisher(f"{node.keys.prefix}/vision/cam1/image")
        await wait_until(lambda: publisher.matching_status.matching)
        publisher.put(tiny_png())
        await asyncio.sleep(0.25)  # past the batch: the next image does not replace this one
        publisher.put(encode({"camera": "cam1", "image_t": image_t, "media_type": "image/png", "data": tiny_png()}))
        await wait_until(lambda: m.pipeline.inbox.received >= 2)
        publisher.undeclare()
    rec = Recording(m.path)
    rows = rec.rows[f"{paths.IMAGES}/cam1/image"]
    assert len(rows) == 2 and all(bytes(r["EncodedImage:blob"][0]) == tiny_png() for r in rows)
    assert min(r["time"] for r in rows) == pytest.approx(image_t * 1e9, abs=1e3)
    assert m.pipeline.stats.of("armhand-monitor-test/vision/cam1/image").messages == 2


def test_an_unreachable_viewer_neither_loses_states_nor_holds_the_exit(tmp_path, zenoh_endpoint, monkeypatch):
    import rerun as rr

    from armhand.client.monitor import session
    from tests.fixtures.zenoh_helpers import free_port

    monkeypatch.setattr(session, "FLUSH_TIMEOUT_S", 0.5)
    nobody = rr.GrpcSink(f"rerun+http://127.0.0.1:{free_port()}/proxy")  # no viewer listens there

    async def body():
        async with monitored(tmp_path, zenoh_endpoint, extra_sinks=(nobody,)) as m:
            J = hand_trajectory(100)
            for i in range(100):
                m.publisher.publish_hand(J[i])
                await asyncio.sleep(0.003)
            await wait_until(lambda: m.pipeline.inbox.received >= 100)
        return m

    # Its own loop on purpose: "the exit" is asyncio.run's too (the loop's executor shuts down
    # there), which a plugin-run coroutine test would leave until after the test.
    started = time.monotonic()
    m = asyncio.run(body())
    assert time.monotonic() - started < 20  # Rerun itself gives a missing viewer 5 s at disconnect
    rec = Recording(m.path)
    assert sorted(rec.by_seq(paths.HAND_JOINTS, paths.HAND_SEQ, "Scalars:scalars")) == list(range(1, 101))
