"""A recording as a ROS 2 bag: MCAP, profile `ros2`, CDR messages with `ros2msg` schemas.

Topics (stamps and bag times are the publisher's `t`, as on the monitor's `time` timeline):
    /joint_states        sensor_msgs/msg/JointState     every ArmState (6 joints) and HandState
                                                         (16 joints), radians, URDF joint names
    /tf                  tf2_msgs/msg/TFMessage         per state, the frames the monitor moves
                                                         (ros_frames): world -> base_link, the joints, world -> tool
    /tf_static           tf2_msgs/msg/TFMessage         the URDF's fixed joints, the camera frames (once,
                                                         as the monitor logged them)
    /armhand/tool_pose   geometry_msgs/msg/PoseStamped  ArmState.pose in the world frame, every state
    /armhand/target      geometry_msgs/msg/PoseStamped  the commanded targets the monitor drew
    /rosout              rcl_interfaces/msg/Log         the arm's, hand's and coordinator's events

`to` ending in .mcap writes that one file; any other `to` is a bag directory holding
`<name>_0.mcap` and metadata.yaml, as `ros2 bag record` leaves it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec

from armhand.client.monitor import entity_paths as paths
from armhand.client.monitor.event_logging import event_text
from armhand.client.monitor.urdf_model import CellModel
from armhand.client.recordings import ros_messages as ros
from armhand.client.recordings.bag_metadata import TopicInfo, metadata_yaml, qos_profiles
from armhand.client.recordings.ros_definitions import full_text
from armhand.client.recordings.ros_frames import StateFrames
from armhand.client.recordings.rrd_rows import RecordingError, RrdRows, read_rrd
from armhand.client.recordings.wire_recording import wire_from_rows
from armhand.schemas.arm import ArmState
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState

JOINT_STATES = "/joint_states"
TF = "/tf"
TF_STATIC = "/tf_static"
TOOL_POSE = "/armhand/tool_pose"
TARGET = "/armhand/target"
ROSOUT = "/rosout"
TOPIC_TYPES = {JOINT_STATES: ros.JOINT_STATE, TF: ros.TF_MESSAGE, TF_STATIC: ros.TF_MESSAGE,
               TOOL_POSE: ros.POSE_STAMPED, TARGET: ros.POSE_STAMPED, ROSOUT: ros.LOG}  # fmt: skip
LATCHED = frozenset({TF_STATIC})
_ENTITIES = (paths.WIRE, "/tf_static", paths.TF_DEFAULTS, paths.CAMERAS_3D, paths.TARGET)
_DECODERS = {"arm/state": msgspec.msgpack.Decoder(ArmState), "hand/state": msgspec.msgpack.Decoder(HandState)}
_EVENT = msgspec.msgpack.Decoder(Event)


@dataclass
class ExportSummary:
    mcap: Path
    bag_directory: Path | None
    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    unreadable: int = 0  # raw messages that did not decode (left out)


@dataclass(order=True)
class _Out:
    log_time: int
    order: int
    topic: str = field(compare=False)
    message: dict[str, Any] = field(compare=False)


def destination_files(to: Path) -> tuple[Path, Path | None]:
    """(the .mcap to write, the bag directory or None)."""
    if to.suffix == ".mcap":
        return to, None
    return to / f"{to.name}_0.mcap", to


def export(recording: Path, to: Path, model: CellModel, *, force: bool = False) -> ExportSummary:
    """RecordingError for an unusable recording; FileExistsError when `to` exists (and not
    `force`)."""
    mcap_path, bag_dir = destination_files(to)
    if not force and (mcap_path.exists() or (bag_dir is not None and bag_dir.exists() and any(bag_dir.iterdir()))):
        raise FileExistsError(f"{to} exists; give --force to overwrite it, or another --to")
    rows = read_rrd(recording, entities=_ENTITIES)
    out, unreadable = _messages(rows, model)
    if not out:
        raise RecordingError(f"{recording} holds no states, events or transforms to export")
    out.sort()
    summary = ExportSummary(mcap_path, bag_dir, start_ns=out[0].log_time, end_ns=out[-1].log_time,
                            unreadable=unreadable)  # fmt: skip
    for item in out:
        summary.counts[item.topic] = summary.counts.get(item.topic, 0) + 1
    mcap_path.parent.mkdir(parents=True, exist_ok=True)
    _write_mcap(mcap_path, out)
    if bag_dir is not None:
        topics = [TopicInfo(t, TOPIC_TYPES[t], n, latched=t in LATCHED) for t, n in summary.counts.items()]
        (bag_dir / "metadata.yaml").write_text(metadata_yaml(mcap_path.name, summary.start_ns, summary.end_ns, topics))
    return summary


def _messages(rows: RrdRows, model: CellModel) -> tuple[list[_Out], int]:
    out: list[_Out] = []

    def add(t_ns: int, topic: str, message: dict[str, Any]) -> None:
        out.append(_Out(t_ns, len(out), topic, message))

    names, frames = ros.JointNames(model), StateFrames(model)
    unreadable = 0
    for wire in wire_from_rows(rows).messages:
        try:
            if wire.key in _DECODERS:
                state = _DECODERS[wire.key].decode(wire.payload)
                t_ns = ros.nanoseconds(state.t)
                if wire.key == "arm/state":
                    joints, moved = names.arm_state(state), frames.arm_state(state)
                    pose = ros.pose_from_xyzabc(state.t, paths.WORLD_FRAME, list(state.pose))
                    if pose is not None:
                        add(t_ns, TOOL_POSE, pose)
                else:
                    joints, moved = names.hand_state(state), frames.hand_state(state)
                if joints["name"]:  # a hand with no servo positioned yet has no joint to say
                    add(t_ns, JOINT_STATES, joints)
                if moved:
                    add(t_ns, TF, {"transforms": moved})
            elif wire.key.endswith("/event"):
                event = _EVENT.decode(wire.payload)
                source = wire.key.split("/")[0]
                add(ros.nanoseconds(event.t), ROSOUT, ros.log_message(source, event, event_text(event)))
        except (msgspec.DecodeError, msgspec.ValidationError, ValueError, IndexError, TypeError):
            unreadable += 1
    for t, translation, quaternion in _target_poses(rows):
        add(ros.nanoseconds(t), TARGET, ros.pose_from_matrix(t, paths.WORLD_FRAME, translation, quaternion))
    if out:
        first_ns = min(item.log_time for item in out)
        static = _static_transforms(rows, first_ns / 1e9, exclude=frames.children)
        if static:
            add(first_ns, TF_STATIC, {"transforms": static})
    return out, unreadable


def _static_transforms(rows: RrdRows, t: float, *, exclude: set[str]) -> list[dict[str, Any]]:
    """The fixed frames: the URDF's fixed joints, where the robot stands until a state says,
    and the cameras. A frame the recording also moves (/tf) is left to /tf: one parent and
    one publisher per frame, as tf wants."""
    cameras = sorted(e for e in rows.static if e.startswith(paths.CAMERAS_3D + "/"))
    entities = ["/tf_static", paths.TF_DEFAULTS, *cameras]
    found: dict[str, dict[str, Any]] = {}
    for entity in entities:
        for row in rows.static.get(entity, []):
            if row.get("Transform3D:child_frame") is None:
                continue
            for parent, child, translation, quaternion in _transform_fields(row):
                if child not in exclude:
                    found[child] = ros.transform(t, parent, child, translation, quaternion)
    return list(found.values())


def _target_poses(rows: RrdRows):
    for row in rows.rows.get(paths.TARGET, []):
        if row.get("Transform3D:child_frame") is None or row.get(paths.TIME) is None:
            continue
        for _, _, translation, quaternion in _transform_fields(row):
            yield row[paths.TIME] / 1e9, translation, quaternion


def _transform_fields(row: dict[str, Any]):
    """(parent, child, translation m, quaternion xyzw) of each transform in a row; a missing
    translation or rotation is the identity (Rerun's default)."""
    children = row["Transform3D:child_frame"]
    parents = row.get("Transform3D:parent_frame") or [paths.WORLD_FRAME] * len(children)
    translations = row.get("Transform3D:translation") or [[0.0, 0.0, 0.0]] * len(children)
    quaternions = row.get("Transform3D:quaternion") or [[0.0, 0.0, 0.0, 1.0]] * len(children)
    yield from zip(parents, children, translations, quaternions, strict=False)


def _write_mcap(path: Path, out: list[_Out]) -> None:
    from mcap_ros2.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream)
        schemas = {}
        for topic in dict.fromkeys(item.topic for item in out):
            datatype = TOPIC_TYPES[topic]
            if datatype not in schemas:
                schemas[datatype] = writer.register_msgdef(datatype, full_text(datatype))
            _declare_channel(writer, topic, schemas[datatype])
        for sequence, item in enumerate(out, start=1):
            writer.write_message(item.topic, schemas[TOPIC_TYPES[item.topic]], item.message, log_time=item.log_time,
                                 publish_time=item.log_time, sequence=sequence)  # fmt: skip
        writer.finish()


def _declare_channel(writer, topic: str, schema) -> None:
    """The channel with the QoS `ros2 bag play` offers it with (a bare .mcap has no
    metadata.yaml): /tf_static transient local, so late subscribers such as RViz still get
    it. mcap-ros2-support's Writer declares channels without metadata, so its underlying
    MCAP writer is asked directly; where that is not there, the plain channel will do."""
    inner, channels = getattr(writer, "_writer", None), getattr(writer, "_channel_ids", None)
    if inner is None or channels is None:
        return
    channels[topic] = inner.register_channel(topic=topic, message_encoding="cdr", schema_id=schema.id,
                                             metadata={"offered_qos_profiles": qos_profiles(topic in LATCHED)})
