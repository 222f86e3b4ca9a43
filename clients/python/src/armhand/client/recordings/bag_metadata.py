"""The metadata.yaml of a rosbag2 directory (format version 5, what Humble writes and every
later distribution reads): the storage file, its time span, and per topic its type,
serialization and the QoS `ros2 bag play` offers it with.

A bare .mcap needs none of this (`ros2 bag info run.mcap` and Foxglove read the file's
own summary); a bag directory (`ros2 bag play DIR`, rosbags' reader) does."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

FORMAT_VERSION = 5
_FOREVER = {"sec": 9223372036, "nsec": 854775807}  # rmw's "infinite" duration


@dataclass(frozen=True)
class TopicInfo:
    name: str
    type: str
    count: int
    latched: bool = False  # transient local, as /tf_static is published


def qos_profiles(latched: bool) -> str:
    """offered_qos_profiles, a YAML text inside the YAML in this version (rmw's enums:
    history 1 keep last, reliability 1 reliable, durability 1 transient local / 2 volatile,
    liveliness 1 automatic)."""
    profile = {"history": 1, "depth": 1 if latched else 10, "reliability": 1, "durability": 1 if latched else 2,
               "deadline": _FOREVER, "lifespan": _FOREVER, "liveliness": 1,
               "liveliness_lease_duration": _FOREVER, "avoid_ros_namespace_conventions": False}  # fmt: skip
    return to_yaml([profile]).rstrip("\n")


def metadata_yaml(file_name: str, start_ns: int, end_ns: int, topics: list[TopicInfo]) -> str:
    duration = max(0, end_ns - start_ns)
    count = sum(t.count for t in topics)
    info = {
        "version": FORMAT_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                "offered_qos_profiles": qos_profiles(t.latched)},
             "message_count": t.count}
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start_ns},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
    }
    return to_yaml({"rosbag2_bagfile_information": info})


def to_yaml(value: Any, indent: int = 0) -> str:
    """Block-style YAML of dicts, lists and scalars; scalars as JSON, which YAML reads."""
    pad = " " * indent
    if isinstance(value, dict):
        if not value:
            return pad + "{}\n"
        lines = []
        for key, item in value.items():
            if isinstance(item, (dict, list)) and item:
                lines.append(f"{pad}{key}:\n{to_yaml(item, indent + 2)}")
            else:
                lines.append(f"{pad}{key}: {_scalar(item)}\n")
        return "".join(lines)
    if isinstance(value, list):
        if not value:
            return pad + "[]\n"
        lines = []
        for item in value:
            if isinstance(item, (dict, list)) and item:
                body = to_yaml(item, indent + 2)
                lines.append(f"{pad}- {body[indent + 2:]}")
            else:
                lines.append(f"{pad}- {_scalar(item)}\n")
        return "".join(lines)
    return pad + _scalar(value) + "\n"


def _scalar(value: Any) -> str:
    if isinstance(value, dict):
        return "{}"
    if isinstance(value, list):
        return "[]"
    return json.dumps(value)
