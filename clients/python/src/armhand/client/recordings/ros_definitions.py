"""The ROS 2 message definitions an exported bag carries, in `ros2msg` encoding: the type's
own .msg text first, then each type it uses after a line of 80 '=' and `MSG: pkg/msg/Name`,
as `ros2 bag record` stores them in MCAP. Readers without a ROS installation (Foxglove,
mcap-ros2-support, rosbags) decode the messages from these texts alone.

The texts are the standard definitions (Humble and later) without their comments."""

from __future__ import annotations

DELIMITER = "=" * 80

# type -> (.msg text, the types its fields use)
DEFINITIONS: dict[str, tuple[str, tuple[str, ...]]] = {
    "builtin_interfaces/msg/Time": ("int32 sec\nuint32 nanosec\n", ()),
    "std_msgs/msg/Header": ("builtin_interfaces/Time stamp\nstring frame_id\n", ("builtin_interfaces/msg/Time",)),
    "geometry_msgs/msg/Vector3": ("float64 x\nfloat64 y\nfloat64 z\n", ()),
    "geometry_msgs/msg/Point": ("float64 x\nfloat64 y\nfloat64 z\n", ()),
    "geometry_msgs/msg/Quaternion": ("float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n", ()),
    "geometry_msgs/msg/Pose": (
        "Point position\nQuaternion orientation\n",
        ("geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion"),
    ),
    "geometry_msgs/msg/PoseStamped": (
        "std_msgs/Header header\nPose pose\n",
        ("std_msgs/msg/Header", "geometry_msgs/msg/Pose"),
    ),
    "geometry_msgs/msg/Transform": (
        "Vector3 translation\nQuaternion rotation\n",
        ("geometry_msgs/msg/Vector3", "geometry_msgs/msg/Quaternion"),
    ),
    "geometry_msgs/msg/TransformStamped": (
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
        ("std_msgs/msg/Header", "geometry_msgs/msg/Transform"),
    ),
    "tf2_msgs/msg/TFMessage": (
        "geometry_msgs/TransformStamped[] transforms\n",
        ("geometry_msgs/msg/TransformStamped",),
    ),
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        ("std_msgs/msg/Header",),
    ),
    "rcl_interfaces/msg/Log": (
        ("byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\n"
        "builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\nstring function\n"
        "uint32 line\n"),
        ("builtin_interfaces/msg/Time",),
    ),
}


def dependencies(datatype: str) -> list[str]:
    """Every type `datatype` uses, directly or not, each once, in first-use order."""
    seen: list[str] = []

    def visit(name: str) -> None:
        for used in DEFINITIONS[name][1]:
            if used not in seen:
                seen.append(used)
                visit(used)

    visit(datatype)
    return seen


def full_text(datatype: str) -> str:
    """The complete `ros2msg` definition of `datatype`, with its dependencies."""
    parts = [DEFINITIONS[datatype][0]]
    for used in dependencies(datatype):
        parts.append(f"{DELIMITER}\nMSG: {used}\n{DEFINITIONS[used][0]}")
    return "".join(parts)
