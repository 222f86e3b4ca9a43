"""The URDF as a third-party loader reads it (yourdfpy, the parser trimesh-based tools use):
it validates, its forward kinematics equals armhand's, every body link has visual, collision
and inertial elements, the joint limits are the descriptions', and the collision capsules
sit where the safety envelope's do."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
import yourdfpy

from armhand.client.monitor.urdf import cell_urdf
from armhand.kinematics import ArmDescription, HandDescription, Talos, default_rv2a, transform_error
from armhand.kinematics.envelope import read_envelope

RNG = np.random.default_rng(20261217)
FINGERS = ("index", "middle", "ring", "little", "thumb")
ARM_BODY_LINKS = ("base_link", *(f"link{i}" for i in range(1, 7)))
# Frames only (no geometry, no mass), as ROS-Industrial descriptions have them.
FRAME_LINKS = {"flange", "tool0", *(f"{f}_{part}" for f in FINGERS for part in ("base", "tip")),
               *(f"{f}_link1" for f in FINGERS[:4])}  # fingers 1-4: the abduction joint is fixed
# The envelope's capsules in its own order (BodyModel.capsules): the arm's links, the palm, the
# knuckles, then three phalanges a finger; the URDF names each capsule's cylinder by its part.
ENVELOPE_ORDER = ("shoulder", "upper_arm", "elbow", "forearm", "wrist", "palm", "knuckles",
                  *(f"{f}_phalanx{p}" for f in FINGERS for p in (1, 2, 3)))


def load(text: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.BytesIO(text.encode()), load_meshes=False)


@pytest.fixture(scope="module")
def cell() -> yourdfpy.URDF:
    return load(cell_urdf())


def random_joints(n: int) -> tuple[np.ndarray, np.ndarray]:
    arm, hand = ArmDescription.from_file(), HandDescription.from_file()
    return (RNG.uniform(arm.lower, arm.upper, size=(n, 6)),
            RNG.uniform(hand.lower, hand.upper, size=(n, 4, 5)))  # fmt: skip


def configuration(q: np.ndarray, J: np.ndarray) -> dict[str, float]:
    """yourdfpy's configuration by joint name, radians (fingers 1-4 have no joint1)."""
    angles = {f"joint{i + 1}": math.radians(q[i]) for i in range(6)}
    angles |= {f"{f}_joint{j + 1}": math.radians(J[j, k]) for k, f in enumerate(FINGERS) for j in range(4)
               if not (j == 0 and k < 4)}
    return angles


def in_mm(T: np.ndarray) -> np.ndarray:
    T = np.array(T, dtype=np.float64)
    T[:3, 3] *= 1000.0
    return T


def assert_same_pose(ours: np.ndarray, theirs: np.ndarray) -> None:
    dp, dr = transform_error(ours, theirs)
    assert dp < 1e-6 and dr < 1e-9, (dp, dr)


def test_yourdfpy_finds_the_urdf_valid(cell: yourdfpy.URDF):
    assert cell.validate(), cell.errors
    assert cell.base_link == "base_link"
    assert cell.num_actuated_joints == 6 + 16


def test_forward_kinematics_equals_ours_at_random_joint_vectors(cell: yourdfpy.URDF):
    arm, hand = default_rv2a(), Talos()
    handhub = HandDescription.from_file().handhub
    for q, J in zip(*random_joints(50), strict=True):
        cell.update_cfg(configuration(q, J))
        flange, _ = arm.fk(q, tool=np.eye(4))
        assert_same_pose(in_mm(cell.get_transform("tool0", "base_link")), flange)
        palm, _ = arm.fk(q, tool=handhub)
        assert_same_pose(in_mm(cell.get_transform("palm", "base_link")), palm)
        tips = hand.fk(J)
        for k, finger in enumerate(FINGERS):
            assert_same_pose(in_mm(cell.get_transform(f"{finger}_tip", "palm")), tips[k])
            assert_same_pose(in_mm(cell.get_transform(f"{finger}_tip", "base_link")), palm @ tips[k])


def test_every_body_link_has_visual_collision_and_inertial(cell: yourdfpy.URDF):
    links = cell.link_map
    assert FRAME_LINKS <= set(links)
    bodies = set(links) - FRAME_LINKS
    assert {*ARM_BODY_LINKS, "palm", "thumb_link1", *(f"{f}_link{j}" for f in FINGERS for j in (2, 3, 4))} == bodies
    for name in bodies:
        link = links[name]
        assert link.visuals and link.collisions and link.inertial is not None, name
        assert link.inertial.mass > 0.0, name
    for name in FRAME_LINKS:
        link = links[name]
        assert not (link.visuals or link.collisions or link.inertial), name
    # A simulator drops a moving link without mass: every actuated joint moves a body.
    assert all(links[j.child].inertial is not None for j in cell.actuated_joints)


def test_joint_limits_are_the_descriptions(cell: yourdfpy.URDF):
    arm, hand = ArmDescription.from_file(), HandDescription.from_file()
    expected = {f"joint{i + 1}": (arm.lower[i], arm.upper[i], arm.max_speed[i]) for i in range(6)}
    for k, finger in enumerate(FINGERS):
        for j in range(4):
            if hand.lower[j, k] != 0.0 or hand.upper[j, k] != 0.0:
                expected[f"{finger}_joint{j + 1}"] = (hand.lower[j, k], hand.upper[j, k], 60.0 / 0.14)
    assert set(cell.actuated_joint_names) == set(expected)
    for name, (lower, upper, speed) in expected.items():
        joint = cell.joint_map[name]
        assert joint.type == "revolute"
        assert joint.limit.lower == pytest.approx(math.radians(lower), abs=1e-12), name
        assert joint.limit.upper == pytest.approx(math.radians(upper), abs=1e-12), name
        assert joint.limit.velocity == pytest.approx(math.radians(speed), rel=1e-12), name
    assert cell.joint_map["index_joint1"].type == "fixed"


def urdf_capsules(urdf: yourdfpy.URDF) -> dict[str, tuple[str, np.ndarray, np.ndarray, float]]:
    """Each capsule's (link, start, end, radius), mm in its link, read back from its three
    collision elements, checking on the way that they do make a capsule."""
    capsules = {}
    for link in urdf.robot.links:
        by_name = {c.name: c for c in link.collisions}
        for name, collision in by_name.items():
            if collision.geometry.cylinder is None:
                continue
            cylinder = collision.geometry.cylinder
            T = collision.origin
            half = 0.5 * cylinder.length * T[:3, 2]
            start, end = T[:3, 3] - half, T[:3, 3] + half
            for sphere, centre in ((by_name[f"{name}_start"], start), (by_name[f"{name}_end"], end)):
                assert sphere.geometry.sphere.radius == pytest.approx(cylinder.radius, rel=1e-12), name
                assert np.allclose(sphere.origin[:3, 3], centre, atol=1e-12), name
            capsules[name] = (link.name, start * 1000.0, end * 1000.0, cylinder.radius * 1000.0)
    return capsules


def test_the_collision_capsules_are_the_envelopes(cell: yourdfpy.URDF):
    bodies = read_envelope().bodies
    capsules = urdf_capsules(cell)
    assert set(ENVELOPE_ORDER) <= set(capsules)
    qs, Js = random_joints(5)
    for q, J in zip(qs, Js, strict=True):
        cell.update_cfg(configuration(q, J))
        envelope = bodies.capsules(q[None], J[None], np.eye(4))
        assert len(envelope.body) == len(ENVELOPE_ORDER)
        for i, name in enumerate(ENVELOPE_ORDER):
            link, start, end, radius = capsules[name]
            T = in_mm(cell.get_transform(link, "base_link"))
            world = [T[:3, :3] @ p + T[:3, 3] for p in (start, end)]
            assert np.allclose(world, [envelope.a[0, i], envelope.b[0, i]], atol=1e-6), (name, envelope.body[i])
            assert radius == pytest.approx(envelope.radius[i], rel=1e-12), name


def test_arm_alone_and_hand_alone_load_too():
    arm = load(cell_urdf(with_hand=False))
    assert arm.validate(), arm.errors
    assert arm.num_actuated_joints == 6 and "palm" not in arm.link_map
    hand = load(cell_urdf(with_arm=False))
    assert hand.validate(), hand.errors
    assert hand.base_link == "palm" and hand.num_actuated_joints == 16
    J = random_joints(1)[1][0]
    hand.update_cfg({name: value for name, value in configuration(np.zeros(6), J).items() if "_" in name})
    assert_same_pose(in_mm(hand.get_transform("thumb_tip", "palm")), Talos().fk(J)[4])
