"""`armhand export RUN.rrd --to run.mcap`: a recording as a ROS 2 bag."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "convert a recording to a ROS 2 bag (MCAP)"
DESCRIPTION = """Convert RUN.rrd (written by `armhand record` or `armhand monitor --save`) to a ROS 2 bag:
MCAP with the ros2 profile, CDR messages and their ros2msg schemas, readable by `ros2 bag
info/play`, Foxglove, and Python's mcap-ros2-support or rosbags, without armhand.

  /joint_states       sensor_msgs/msg/JointState     the arm's 6 and the hand's 16 joints (rad)
  /tf                 tf2_msgs/msg/TFMessage         every moving frame at every state: world ->
                                                     base_link -> joints, world -> tool
  /tf_static          tf2_msgs/msg/TFMessage         the URDF's fixed joints, the cameras
  /armhand/tool_pose  geometry_msgs/msg/PoseStamped  the tool in the world frame
  /armhand/target     geometry_msgs/msg/PoseStamped  commanded targets
  /rosout             rcl_interfaces/msg/Log         events (debug/info/warning/error -> 10/20/30/40)

Joint names are those of `armhand urdf` (give the same --arm-description / --hand-description),
so the joint states drive that URDF (robot_state_publisher, MoveIt); /tf already holds every
frame, so play either /tf or /joint_states into robot_state_publisher, not both. Times are the
publishers' stamps. Camera images are not in a recording's raw messages, so not in the bag.

--to FILE.mcap writes one file (`ros2 bag info FILE.mcap`, `ros2 bag play FILE.mcap`; Humble
needs `-s mcap`). Any other --to is a bag directory with DIR_0.mcap and the metadata.yaml
`ros2 bag record` writes (`ros2 bag play DIR`).

  armhand export run1.rrd --to run1.mcap
  armhand export run1.rrd --to run1_bag            # run1_bag/run1_bag_0.mcap + metadata.yaml"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, metavar="RUN.rrd",
                        help="the recording to convert (- : read it from standard input)")
    parser.add_argument("--to", type=Path, required=True, metavar="OUT",
                        help="OUT.mcap (one file) or a bag directory (any other name)")
    parser.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    parser.add_argument(
        "--arm-description", type=Path, metavar="FILE", help="arm description TOML (default: packaged rv2a.toml)"
    )
    parser.add_argument(
        "--hand-description", type=Path, metavar="FILE", help="hand description TOML (default: packaged talos.toml)"
    )


def run(args: argparse.Namespace) -> int:
    from armhand.client.cli import exit_codes
    from armhand.client.monitor.urdf_model import build_cell_model
    from armhand.client.recordings.export import TOPIC_TYPES, export
    from armhand.client.recordings.rrd_rows import RecordingError
    from armhand.kinematics import ArmDescription, HandDescription

    try:
        arm = ArmDescription.from_file(args.arm_description) if args.arm_description else None
        hand = HandDescription.from_file(args.hand_description) if args.hand_description else None
        model = build_cell_model(arm, hand)
        summary = export(args.file, args.to, model, force=args.force)
    except (RecordingError, FileExistsError, OSError, ValueError) as error:
        print(f"armhand export: {error}", file=sys.stderr)
        return exit_codes.USAGE
    seconds = (summary.end_ns - summary.start_ns) / 1e9
    where = f"{summary.bag_directory} ({summary.mcap.name} + metadata.yaml)" if summary.bag_directory else summary.mcap
    print(f"wrote {where}: {sum(summary.counts.values())} messages over {seconds:.1f} s")
    width = max(len(topic) for topic in summary.counts)
    for topic, count in sorted(summary.counts.items()):
        print(f"  {topic:<{width}}  {TOPIC_TYPES[topic]:<30}  {count:>7}")
    if summary.unreadable:
        print(f"armhand export: {summary.unreadable} raw message(s) did not decode and were left out", file=sys.stderr)
    return exit_codes.OK
