"""`armhand urdf`: the URDF of the arm with the hand on its flange, from the descriptions."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from armhand.client.cli.exit_codes import OK, USAGE

HELP = "export the URDF of the arm with the hand"
DESCRIPTION = """Write the URDF of the RV-2A with the TALOS hand on its flange (through the HANDHUB),
generated from the robot descriptions, so it follows any recalibration.

Frames: base_link, link1..link6 (modified-DH frames), flange, tool0, palm, and per finger
<finger>_base, <finger>_link1..4, <finger>_tip (fingers: index, middle, ring, little, thumb).
Joints joint1..joint6 take the controller's angles (J1..J6); the hand's 16 actuated joints
are <finger>_joint1..4 (fingers 1-4 have no joint1). Units: metres, radians, kilograms.

Every link that is a body (base_link, link1..link6, palm, the moving finger links) has
<visual>, <collision> and <inertial>; the others are frames only, as in ROS-Industrial.
Collisions are the safety envelope's capsules (radii from envelope.toml), each written as a
cylinder with a sphere on either end. Masses and inertias are ESTIMATES, marked so in the
file: the arm's catalogue mass (17 kg) and the hand's (0.5 kg) spread over the capsules by
volume, each link's inertia that of its solid capsules. Joint efforts are not known: 0.

  armhand urdf -o cell.urdf                 # then: rerun cell.urdf
  armhand urdf --arm-only --arm-description my_rv2a.toml
  armhand urdf --envelope my_cell.toml -o cell.urdf"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", type=Path, metavar="FILE",
                        help="write here (default, or '-': standard output)")
    only = parser.add_mutually_exclusive_group()
    only.add_argument("--arm-only", action="store_true", help="the arm alone (ends at tool0)")
    only.add_argument("--hand-only", action="store_true", help="the hand alone (root: palm)")
    parser.add_argument(
        "--arm-description", type=Path, metavar="FILE", help="arm description TOML (default: packaged rv2a.toml)"
    )
    parser.add_argument(
        "--hand-description", type=Path, metavar="FILE", help="hand description TOML (default: packaged talos.toml)"
    )
    parser.add_argument(
        "--envelope", type=Path, metavar="FILE",
        help="safety envelope TOML whose capsule radii give the collision bodies (default: packaged envelope.toml)",
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from armhand.client.monitor.urdf import cell_urdf
    from armhand.kinematics import ArmDescription, HandDescription
    from armhand.kinematics.envelope import read_envelope

    try:
        arm = ArmDescription.from_file(args.arm_description) if args.arm_description else None
        hand = HandDescription.from_file(args.hand_description) if args.hand_description else None
        radii = read_envelope(args.envelope, arm=arm, hand=hand).bodies.radii if args.envelope else None
        text = cell_urdf(arm, hand, with_arm=not args.hand_only, with_hand=not args.arm_only, radii=radii)
    except OSError as error:
        print(f"armhand urdf: cannot read {error.filename}: {error.strerror or error}", file=sys.stderr)
        return USAGE
    except ValueError as error:
        print(f"armhand urdf: {error}", file=sys.stderr)
        return USAGE
    if args.output is None or str(args.output) == "-":
        sys.stdout.write(text)
        return OK
    try:
        args.output.write_text(text)
    except OSError as error:
        print(f"armhand urdf: cannot write {args.output}: {error.strerror or error}", file=sys.stderr)
        return USAGE
    print(f"wrote {args.output} ({text.count('<joint ')} joints, {text.count('<link ')} links)", file=sys.stderr)
    return OK
