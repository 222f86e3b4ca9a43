"""The cell's kinematic tree — the RV-2A with the TALOS hand on its flange — built from the
robot-description TOML files, so a recalibration changes the model without touching code.

Frames are named the way a ROS / MoveIt user expects: ``base_link``, ``link1`` .. ``link6``
(the modified-DH frames 1..6), ``flange`` ({F}), ``tool0`` (the tool mounting frame, equal
to the flange as in ROS-Industrial), then the hand: ``palm`` ({p}, on tool0 through the
HANDHUB), and per finger ``<finger>_base`` (p_0j), ``<finger>_link1`` .. ``_link4`` and
``<finger>_tip``. Joints ``joint1`` .. ``joint6`` take the controller's angles q (the DH
offsets are folded into the joint origins), the hand joints ``<finger>_joint1`` .. ``_joint4``
the hand's angles. The abduction joint of fingers 1-4 does not exist (its range is 0..0), so
it is a fixed joint: the model has exactly the 6 + 16 actuated joints.

The root, the palm and every link a joint moves carry a body: visuals (a sketch sized by the DH
lengths), collision capsules (the safety envelope's, see urdf_bodies) and an estimated mass
and inertia (urdf_inertia). The other links (flange, tool0, the finger bases and tips, the
fixed abduction links) are frames only, as in ROS-Industrial descriptions.

Everything here is in the descriptions' units (mm, degrees); `urdf` converts to metres and
radians. A modified-DH link transform Rot_x(alpha) · Trans_x(a) · Rot_z(theta) · Trans_z(d)
equals [Rot_x(alpha) · Trans_x(a) · Trans_z(d) · Rot_z(offset)] · Rot_z(q) because rotations
and translations along the same z commute: the bracket is the joint origin, z the axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from armhand.client.monitor.spatial import rot_x, rot_z, rotation_aligning_z, trans, transform
from armhand.client.monitor.urdf_bodies import Capsule, arm_capsules, hand_capsules
from armhand.client.monitor.urdf_inertia import ARM_MASS_KG, HAND_MASS_KG, Inertial, estimate_inertials
from armhand.kinematics import ArmDescription, HandDescription

FloatArray = NDArray[np.float64]

# The descriptions carry no speed for the hand's servos (that data belongs to the hand
# service's calibration): 60 deg in 0.14 s is the SG90's datasheet speed.
HAND_JOINT_SPEED_DEG_S = 60.0 / 0.14
# The finger's modified-DH twist angles alpha_0..alpha_3; HandDescription
# refuses a talos.toml whose finger table differs, so these are the file's values.
_FINGER_ALPHA = (0.0, 90.0, 0.0, 0.0)

# Geometry proportions: sizes follow the DH lengths, so another arm gets a fitting sketch.
_ARM_RADIUS_PER_LENGTH = 0.12
_FINGER_RADIUS_PER_L1 = 0.17

ARM_MATERIAL = "rv2a_ivory"
JOINT_MATERIAL = "rv2a_joint"
HAND_MATERIAL = "talos_grey"
MATERIALS = {
    ARM_MATERIAL: (0.92, 0.91, 0.86, 1.0),
    JOINT_MATERIAL: (0.95, 0.55, 0.15, 1.0),
    HAND_MATERIAL: (0.35, 0.36, 0.40, 1.0),
}


@dataclass(frozen=True)
class Drive:
    """Which state value moves a joint: the arm's q[index], or the hand's q[row][column]."""

    device: str  # "arm" | "hand"
    index: tuple[int, ...]


@dataclass(frozen=True)
class Joint:
    name: str
    parent: str
    child: str
    origin: FloatArray  # 4x4, mm
    drive: Drive | None = None  # None: a fixed joint
    lower_deg: float = 0.0
    upper_deg: float = 0.0
    speed_deg_s: float = 0.0

    @property
    def kind(self) -> str:
        return "fixed" if self.drive is None else "revolute"


@dataclass(frozen=True)
class Visual:
    link: str
    shape: str  # "cylinder" | "sphere" | "box"
    origin: FloatArray  # 4x4 in the link frame, mm
    size: tuple[float, ...]  # cylinder (radius, length), sphere (radius,), box (x, y, z); mm
    material: str


@dataclass(frozen=True)
class CellModel:
    name: str
    root: str
    links: tuple[str, ...]
    joints: tuple[Joint, ...]
    visuals: tuple[Visual, ...] = field(default=())
    collisions: tuple[Capsule, ...] = field(default=())
    inertials: tuple[Inertial, ...] = field(default=())

    def actuated(self, device: str) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if j.drive is not None and j.drive.device == device)

    def joint(self, name: str) -> Joint:
        return next(j for j in self.joints if j.name == name)

    def chain(self, tip: str) -> list[Joint]:
        """The joints from the root down to link `tip`, in order."""
        by_child = {j.child: j for j in self.joints}
        path = []
        link = tip
        while link != self.root:
            joint = by_child[link]
            path.append(joint)
            link = joint.parent
        return path[::-1]


def build_cell_model(arm: ArmDescription | None = None, hand: HandDescription | None = None,
                     *, with_arm: bool = True, with_hand: bool = True,
                     radii: Mapping[str, float] | None = None) -> CellModel:
    """The arm with the hand on its flange; `with_arm=False` gives the hand alone (root
    ``palm``), `with_hand=False` the arm alone (ending at ``tool0``). `radii`: the capsule
    radii of the bodies by envelope name (default: those of the packaged envelope.toml)."""
    if not (with_arm or with_hand):
        raise ValueError("a model needs the arm, the hand, or both")
    radii = radii if radii is not None else _packaged_radii()
    links: list[str] = []
    joints: list[Joint] = []
    visuals: list[Visual] = []
    collisions: list[Capsule] = []
    inertials: list[Inertial] = []
    if with_arm:
        arm = arm or ArmDescription.from_file()
        _add_arm(arm, links, joints, visuals)
        arm_bodies = arm_capsules(arm, radii)
        collisions += arm_bodies
        inertials += estimate_inertials(arm_bodies, ARM_MASS_KG)
    if with_hand:
        hand = hand or HandDescription.from_file()
        if with_arm:
            joints.append(Joint("tool0_palm", "tool0", "palm", np.array(hand.handhub)))
        _add_hand(hand, links, joints, visuals, on_arm=with_arm)
        hand_bodies = hand_capsules(hand, radii)
        collisions += hand_bodies
        inertials += estimate_inertials(hand_bodies, HAND_MASS_KG)
    name = "rv2a_talos" if with_arm and with_hand else ("rv2a" if with_arm else "talos")
    return CellModel(name, links[0], tuple(links), tuple(joints), tuple(visuals), tuple(collisions), tuple(inertials))


def _packaged_radii() -> dict[str, float]:
    from armhand.kinematics.envelope import read_envelope

    return dict(read_envelope().bodies.radii)


def _add_arm(desc: ArmDescription, links: list[str], joints: list[Joint], visuals: list[Visual]) -> None:
    lengths = np.abs(np.concatenate([desc.dh_a, desc.dh_d]))
    radius = _ARM_RADIUS_PER_LENGTH * float(lengths.max())
    links.append("base_link")
    parent = "base_link"
    # The base column, from the floor {0} up to frame 1 (the shoulder height d_1).
    visuals.extend(_segment("base_link", np.zeros(3), np.array([0.0, 0.0, desc.dh_d[0]]), 1.5 * radius, ARM_MATERIAL))
    for i in range(6):
        origin = rot_x(desc.dh_alpha[i]) @ trans(x=desc.dh_a[i]) @ trans(z=desc.dh_d[i]) @ rot_z(desc.theta_offset[i])
        link = f"link{i + 1}"
        links.append(link)
        joints.append(Joint(f"joint{i + 1}", parent, link, origin, Drive("arm", (i,)),
                            float(desc.lower[i]), float(desc.upper[i]), float(desc.max_speed[i])))
        parent = link
    # Each link i reaches to the next joint: along its x by a_i, then along the next z by d_{i+1}.
    for i in range(1, 6):
        link = f"link{i}"
        elbow = np.array([desc.dh_a[i], 0.0, 0.0])
        next_origin = (rot_x(desc.dh_alpha[i]) @ trans(x=desc.dh_a[i]) @ trans(z=desc.dh_d[i]))[:3, 3]
        visuals.extend(_segment(link, np.zeros(3), elbow, radius, ARM_MATERIAL))
        visuals.extend(_segment(link, elbow, next_origin, radius, ARM_MATERIAL))
        visuals.append(Visual(link, "sphere", np.eye(4), (1.15 * radius,), JOINT_MATERIAL))
    visuals.append(Visual("link6", "sphere", np.eye(4), (0.9 * radius,), JOINT_MATERIAL))
    flange = np.array(desc.flange)
    visuals.extend(_segment("link6", np.zeros(3), flange[:3, 3], 0.6 * radius, ARM_MATERIAL))
    links.extend(["flange", "tool0"])
    joints.append(Joint("link6_flange", "link6", "flange", flange))
    joints.append(Joint("flange_tool0", "flange", "tool0", np.eye(4)))


def _add_hand(
    desc: HandDescription, links: list[str], joints: list[Joint], visuals: list[Visual], *, on_arm: bool
) -> None:
    links.append("palm")
    L1 = float(desc.links[:, 0].max())
    radius = _FINGER_RADIUS_PER_L1 * L1
    # The palm: a plate through the finger bases, in the plane of {p}'s x and z axes.
    corners = desc.bases[:, :3, 3]
    low, high = corners.min(axis=0) - radius * 1.5, corners.max(axis=0) + radius * 1.5
    size = high - low
    size[1] = 0.5 * L1
    centre = 0.5 * (low + high)
    centre[1] = 0.0
    visuals.append(Visual("palm", "box", transform(translation=centre), tuple(float(s) for s in size), HAND_MATERIAL))
    if on_arm:
        # The HANDHUB bracket, from the palm back to the flange.
        flange_in_palm = np.linalg.inv(desc.handhub)[:3, 3]
        visuals.extend(_segment("palm", np.zeros(3), flange_in_palm, 1.5 * radius, HAND_MATERIAL))
    for k, name in enumerate(desc.finger_names):
        L = desc.links[k]
        base = f"{name}_base"
        links.append(base)
        joints.append(Joint(f"palm_{name}_base", "palm", base, np.array(desc.bases[k])))
        a = (0.0, 0.0, float(L[0]), float(L[1]))
        parent = base
        for j in range(4):
            child = f"{name}_link{j + 1}"
            links.append(child)
            origin = rot_x(_FINGER_ALPHA[j]) @ trans(x=a[j])
            lower, upper = float(desc.lower[j, k]), float(desc.upper[j, k])
            drive = None if lower == upper == 0.0 else Drive("hand", (j, k))
            joints.append(Joint(f"{name}_joint{j + 1}", parent, child, origin, drive, lower, upper,
                                HAND_JOINT_SPEED_DEG_S if drive else 0.0))
            if j == 0 and drive is not None:  # an abduction joint that moves (the thumb's)
                visuals.append(Visual(child, "sphere", np.eye(4), (1.1 * radius,), HAND_MATERIAL))
            parent = child
        tip = f"{name}_tip"
        links.append(tip)
        joints.append(Joint(f"{name}_joint_tip", parent, tip, trans(x=float(L[2]))))
        for j, length in ((2, L[0]), (3, L[1]), (4, L[2])):
            link = f"{name}_link{j}"
            visuals.extend(_segment(link, np.zeros(3), np.array([float(length), 0.0, 0.0]), radius, HAND_MATERIAL))
            visuals.append(Visual(link, "sphere", np.eye(4), (1.1 * radius,), HAND_MATERIAL))


def _segment(link: str, start: FloatArray, end: FloatArray, radius: float, material: str) -> list[Visual]:
    """A cylinder from `start` to `end` in the link frame (none when they coincide)."""
    direction = np.asarray(end, dtype=np.float64) - np.asarray(start, dtype=np.float64)
    length = float(np.linalg.norm(direction))
    if length < 1e-9:
        return []
    origin = transform(rotation_aligning_z(direction), 0.5 * (np.asarray(start) + np.asarray(end)))
    return [Visual(link, "cylinder", origin, (radius, length), material)]
