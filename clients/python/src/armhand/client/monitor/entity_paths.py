"""Where the monitor puts things in a recording: entity paths, frame names, timelines.

Recordings are read back by people and scripts (`rerun.chunk.RrdReader`), so these names
are part of what the monitor promises; change them only with care.

3D scene (metres; named transform frames, as in ROS tf):
    /cell/<robot>/...           the URDF (geometry in the link frames)
    /tf_static                  the URDF's fixed joint origins (Rerun's URDF loader puts them here)
    /tf/arm                     per ArmState: world -> tool (ArmState.pose, every state),
                                world -> base_link (BASE) and joint1..joint6 (when they moved)
    /tf/hand                    per HandState: the 16 actuated hand joints
    /world/frames/{world,palm}  axes of the world and palm frames
    /world/tool                 axes of the TOOL frame
    /world/tool_path            the trail of the tool
    /world/target               the commanded target pose (from the arm's events)
    /world/cameras/<camera>     camera frames (their extrinsics)
    /world/vision/<camera>      detected objects, in the world
    /world/envelope/keep_out/<name>, /world/envelope/workspace
                                the cell's keep-out volumes and its workspace (static)
Plots (the devices' units, degrees, %, mm/s):
    /plots/arm/joints, /plots/arm/speed, /plots/arm/override, /plots/arm/status
    /plots/hand/joints, /plots/hand/status, /plots/coord/step
Text logs: /log/arm, /log/hand, /log/coord, /log/vision, /log/monitor
Images: /cameras/<camera>/image
Raw messages: /wire/<key below the prefix>, a row per message (payload: the msgpack bytes,
    received: UNIX s) and its key (static); /wire itself: the prefix (static). No images.
"""

from __future__ import annotations

TIME = "time"  # the publisher's own timestamp `t` (image_t for vision), UNIX seconds
ARM_SEQ = "arm_seq"  # ArmState.seq
HAND_SEQ = "hand_seq"  # HandState.seq

CELL = "/cell"
TF_ARM = "/tf/arm"
TF_HAND = "/tf/hand"
TF_DEFAULTS = "/tf/defaults"
WORLD_AXES = "/world/frames/world"
PALM_AXES = "/world/frames/palm"
TOOL = "/world/tool"
TOOL_PATH = "/world/tool_path"
TARGET = "/world/target"
CAMERAS_3D = "/world/cameras"
VISION_3D = "/world/vision"
ENVELOPE_KEEP_OUT = "/world/envelope/keep_out"
ENVELOPE_WORKSPACE = "/world/envelope/workspace"

ARM_JOINTS = "/plots/arm/joints"
ARM_SPEED = "/plots/arm/speed"
ARM_OVERRIDE = "/plots/arm/override"
ARM_STATUS = "/plots/arm/status"
HAND_JOINTS = "/plots/hand/joints"
HAND_STATUS = "/plots/hand/status"
COORD_STEP = "/plots/coord/step"

LOG = "/log"
MONITOR_LOG = "/log/monitor"
IMAGES = "/cameras"
WIRE = "/wire"

WORLD_FRAME = "world"
BASE_FRAME = "base_link"
TOOL_FRAME = "tool"
TARGET_FRAME = "target"
PALM_FRAME = "palm"


def log_path(source: str) -> str:
    """The text log of a publisher: 'arm' -> /log/arm, 'vision/cam0' -> /log/vision."""
    return f"{LOG}/{source.split('/')[0]}"


def camera_frame(camera: str) -> str:
    return f"camera/{camera}"
