"""`armhand export`: a recorded run as a ROS 2 bag, read back with a second library
(rosbags, with the standard Humble message types) and compared with what was published."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from armhand.client.monitor.event_logging import event_text
from armhand.client.monitor.urdf_model import build_cell_model
from armhand.kinematics import xyzabc_to_matrix
from tests.fixtures.cli_in_process import run_cli_blocking
from tests.monitor.recording import compose, matrix
from tests.recordings.sample_run import ARM_STATES, BASE, CAMERA, CELL, HAND_STATES, SampleRun

pytestmark = pytest.mark.timeout(60)

MODEL = build_cell_model()
ARM_JOINTS = [j.name for j in MODEL.actuated("arm")]
HAND_JOINTS = list(MODEL.actuated("hand"))
LEVELS = {"info": 20, "warning": 30, "error": 40}


def read_bag(path: Path, *, standard_types: bool = True) -> dict[str, list[tuple[int, object]]]:
    """topic -> [(bag time ns, message)]; with `standard_types`, decoded by rosbags' own
    Humble definitions (not the bag's), so the layouts must be the standard ones."""
    typestore = get_typestore(Stores.ROS2_HUMBLE) if standard_types else None
    out: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([path], default_typestore=typestore) as reader:
        for connection, timestamp, raw in reader.messages():
            out.setdefault(connection.topic, []).append((timestamp, reader.deserialize(raw, connection.msgtype)))
    return out


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def pose_matrix(pose) -> np.ndarray:
    p, q = pose.position, pose.orientation
    return matrix([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])


def mm_to_m(T_mm: np.ndarray) -> np.ndarray:
    T = np.array(T_mm, dtype=float).reshape(4, 4)
    T[:3, 3] /= 1000.0
    return T


@pytest.fixture(scope="module")
def bag_directory(sample_run: SampleRun, tmp_path_factory) -> Path:
    to = tmp_path_factory.mktemp("export") / "run1"
    result = run_cli_blocking("export", str(sample_run.path), "--to", str(to))
    assert result.returncode == 0, result.stderr
    assert f"wrote {to} (run1_0.mcap + metadata.yaml)" in result.stdout
    assert "sensor_msgs/msg/JointState" in result.stdout
    return to


@pytest.fixture(scope="module")
def bag(bag_directory: Path) -> dict[str, list[tuple[int, object]]]:
    return read_bag(bag_directory)


def test_joint_states_and_tool_poses_read_back_as_published(bag, sample_run: SampleRun):
    joints = [m for _, m in bag["/joint_states"]]
    arm = [m for m in joints if list(m.name) == ARM_JOINTS]
    hand = [m for m in joints if len(m.name) == 16]
    assert len(arm) == ARM_STATES and len(hand) == HAND_STATES and len(joints) == ARM_STATES + HAND_STATES
    for message, state in zip(arm, sample_run.arm, strict=True):
        assert ns(message.header.stamp) == round(state.t * 1e9)
        np.testing.assert_allclose(message.position, np.radians(state.q), rtol=0, atol=1e-12)
    for message, state in zip(hand, sample_run.hand, strict=True):
        assert list(message.name) == [j.name for j in HAND_JOINTS]
        expected = [state.q[j.drive.index[0]][j.drive.index[1]] for j in HAND_JOINTS]
        np.testing.assert_allclose(message.position, np.radians(expected), rtol=0, atol=1e-12)
    # The bag's own times are the stamps, so `ros2 bag play` keeps the recorded pace.
    assert all(t == ns(m.header.stamp) for t, m in bag["/joint_states"])

    tool = [m for _, m in bag["/armhand/tool_pose"]]
    assert len(tool) == ARM_STATES
    for message, state in zip(tool, sample_run.arm, strict=True):
        assert message.header.frame_id == "world"
        np.testing.assert_allclose(pose_matrix(message.pose), mm_to_m(xyzabc_to_matrix(state.pose)), atol=1e-9)


def tf_matrix(tf) -> np.ndarray:
    t, r = tf.translation, tf.rotation
    return matrix([t.x, t.y, t.z], [r.x, r.y, r.z, r.w])


def test_tf_moves_every_frame_at_every_state_as_our_kinematics_does(bag, sample_run: SampleRun):
    (_, static_message), = bag["/tf_static"]
    static = {tf.child_frame_id: (tf.header.frame_id, tf_matrix(tf.transform)) for tf in static_message.transforms}
    assert {("link6", "flange"), ("flange", "tool0"), ("tool0", "palm"), ("world", f"camera/{CAMERA}")} <= {
        (parent, child) for child, (parent, _) in static.items()}  # fmt: skip
    by_stamp: dict[int, dict[str, tuple[str, np.ndarray]]] = {}
    for _, message in bag["/tf"]:
        for tf in message.transforms:
            frames = by_stamp.setdefault(ns(tf.header.stamp), {})
            frames[tf.child_frame_id] = (tf.header.frame_id, tf_matrix(tf.transform))
    moving = {child for frames in by_stamp.values() for child in frames}
    assert not moving & set(static)  # one publisher per frame, as tf wants
    for state in sample_run.arm:
        frames = by_stamp[round(state.t * 1e9)]
        assert set(frames) == {"base_link", "tool", *(f"link{i}" for i in range(1, 7))}
        np.testing.assert_allclose(frames["tool"][1], mm_to_m(xyzabc_to_matrix(state.pose)), atol=1e-12)
        # The chain world -> base_link -> link1..6 -> flange -> palm is the arm's FK with BASE and TOOL.
        chain = {**static, **frames}
        q = np.array(state.q)
        np.testing.assert_allclose(compose(chain, "flange", "world"),
                                   mm_to_m(CELL.arm.fk(q, tool=np.eye(4), base=BASE)[0]), atol=1e-9)
        # Through the URDF's fixed joints, which the recording holds as float32: within a micrometre.
        np.testing.assert_allclose(compose(chain, "palm", "world"),
                                   mm_to_m(CELL.arm.fk(q, tool=CELL.tool, base=BASE)[0]), atol=1e-6)  # fmt: skip
    for state in sample_run.hand[:: HAND_STATES // 4]:
        frames = by_stamp[round(state.t * 1e9)]
        assert len(frames) == 16
        chain = {**static, **frames}
        tips = CELL.hand.fk(np.array(state.q))
        for k, finger in enumerate(("index", "middle", "ring", "little", "thumb")):
            np.testing.assert_allclose(compose(chain, f"{finger}_tip", "palm"), mm_to_m(tips[k]), atol=1e-6)


def test_events_and_targets_read_back(bag, sample_run: SampleRun):
    logs = [m for _, m in bag["/rosout"]]
    assert [(m.name, m.msg, m.level) for m in logs] == [
        (f"armhand.{source}", event_text(event), LEVELS[event.level]) for source, event in sample_run.events
    ]
    assert [ns(m.stamp) for m in logs] == [round(event.t * 1e9) for _, event in sample_run.events]
    (_, target), = bag["/armhand/target"]
    accepted = sample_run.events[0][1]
    assert target.header.frame_id == "world" and ns(target.header.stamp) == round(accepted.t * 1e9)
    np.testing.assert_allclose(pose_matrix(target.pose), mm_to_m(xyzabc_to_matrix(accepted.data["target_pose"])),
                               atol=2e-6)  # fmt: skip


def test_one_mcap_file_is_a_ros2_bag_on_its_own(sample_run: SampleRun, tmp_path):
    path = tmp_path / "run1.mcap"
    result = run_cli_blocking("export", str(sample_run.path), "--to", str(path))
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run1.mcap"]
    with path.open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    qos = {c.topic: c.metadata["offered_qos_profiles"] for c in summary.channels.values()}
    assert "durability: 1" in qos["/tf_static"] and "durability: 2" in qos["/tf"]  # transient local / volatile
    # Decoded from the definitions the bag carries (as Foxglove does), not from a ROS install.
    own = read_bag(path, standard_types=False)
    standard = read_bag(path)
    assert own.keys() == standard.keys() == {"/joint_states", "/tf", "/tf_static", "/armhand/tool_pose",
                                             "/armhand/target", "/rosout"}  # fmt: skip
    for topic in own:
        assert [(t, repr(m).split("(", 1)[1]) for t, m in own[topic]] == \
               [(t, repr(m).split("(", 1)[1]) for t, m in standard[topic]], topic  # fmt: skip


def test_unusable_input_or_an_existing_output_is_refused(sample_run: SampleRun, tmp_path):
    no_wire = tmp_path / "old.rrd"
    rec = rr.RecordingStream("armhand")
    rec.set_sinks(rr.FileSink(no_wire))
    rec.log("/plots/arm/joints", rr.Scalars([1.0]))
    rec.disconnect()
    existing = tmp_path / "kept.mcap"
    existing.write_bytes(b"mine")
    cases = [
        ((str(tmp_path / "missing.rrd"), "--to", str(tmp_path / "a.mcap")), "no such file"),
        ((str(no_wire), "--to", str(tmp_path / "b.mcap")), "holds no raw messages"),
        ((str(sample_run.path), "--to", str(existing)), "exists; give --force"),
        ((str(sample_run.path),), "--to"),
    ]
    for argv, reason in cases:
        result = run_cli_blocking("export", *argv)
        assert result.returncode == 2, (argv, result.stderr)
        assert reason in result.stderr, (argv, result.stderr)
    assert existing.read_bytes() == b"mine"
    assert not (tmp_path / "a.mcap").exists() and not (tmp_path / "b.mcap").exists()


def test_a_recording_piped_in_as_minus_exports_the_same_bag(sample_run: SampleRun, tmp_path):
    """`armhand export - --to X` reads the recording from standard input (a real pipe into a
    real process), and the bag holds what the file gives."""
    from_file, from_pipe = tmp_path / "file.mcap", tmp_path / "pipe.mcap"
    assert run_cli_blocking("export", str(sample_run.path), "--to", str(from_file)).returncode == 0
    with sample_run.path.open("rb") as recording:
        piped = subprocess.run([sys.executable, "-m", "armhand.client.cli.main", "export", "-", "--to", str(from_pipe)],
                               stdin=recording, capture_output=True, text=True, timeout=120)
    assert piped.returncode == 0, piped.stderr
    assert read_bag(from_pipe).keys() == read_bag(from_file).keys()
    assert [(t, repr(m)) for t, m in read_bag(from_pipe)["/joint_states"]] == \
           [(t, repr(m)) for t, m in read_bag(from_file)["/joint_states"]]  # fmt: skip
