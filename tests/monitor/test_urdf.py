"""The URDF from the descriptions: its joint origins, composed like any URDF consumer would,
give the same poses as armhand.kinematics; Rerun's URDF loader reads it."""

from __future__ import annotations

import math
import shutil
import subprocess
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from armhand.client.cli.main import main as armhand
from armhand.client.monitor.urdf import cell_urdf
from armhand.kinematics import RV2A, ArmHand, Talos, transform_error

RNG = np.random.default_rng(20260612)
FINGERS = ("index", "middle", "ring", "little", "thumb")


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis convention, written out independently of the code under test."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis / np.linalg.norm(axis)
    c, s = math.cos(angle), math.sin(angle)
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + s * K + (1 - c) * K @ K
    return T


class ParsedUrdf:
    """A URDF read with ElementTree: forward kinematics by composing joint origins."""

    def __init__(self, text: str) -> None:
        self.root = ET.fromstring(text)
        self.joints = {j.get("name"): j for j in self.root.findall("joint")}
        self.by_child = {j.find("child").get("link"): j for j in self.joints.values()}
        children = set(self.by_child)
        self.base = next(link.get("name") for link in self.root.findall("link") if link.get("name") not in children)

    def pose(self, link: str, angles: dict[str, float]) -> np.ndarray:
        """Pose of `link` in the root link, in mm (angles: radians by joint name)."""
        chain = []
        while link != self.base:
            joint = self.by_child[link]
            chain.append(joint)
            link = joint.find("parent").get("link")
        T = np.eye(4)
        for joint in reversed(chain):
            origin = joint.find("origin")
            step = np.eye(4)
            step[:3, :3] = rpy_matrix(*map(float, origin.get("rpy").split()))
            step[:3, 3] = np.array(list(map(float, origin.get("xyz").split()))) * 1000.0
            T = T @ step
            if joint.get("type") == "revolute":
                axis = np.array(list(map(float, joint.find("axis").get("xyz").split())))
                T = T @ axis_rotation(axis, angles[joint.get("name")])
        return T


def random_arm_q(arm: RV2A, n: int) -> np.ndarray:
    return RNG.uniform(arm.lower, arm.upper, size=(n, 6))


def random_hand_q(hand: Talos, n: int) -> np.ndarray:
    return RNG.uniform(hand.lower, hand.upper, size=(n, 4, 5))


def hand_angles(J: np.ndarray) -> dict[str, float]:
    return {f"{name}_joint{j + 1}": math.radians(J[j, k]) for k, name in enumerate(FINGERS) for j in range(4)}


def arm_angles(q: np.ndarray) -> dict[str, float]:
    return {f"joint{i + 1}": math.radians(q[i]) for i in range(6)}


def assert_same_pose(A: np.ndarray, B: np.ndarray) -> None:
    dp, dr = transform_error(A, B)
    assert dp < 1e-6 and dr < 1e-9, (dp, dr)


def test_arm_chain_equals_the_kinematics_for_random_joints():
    urdf = ParsedUrdf(cell_urdf(with_hand=False))
    arm = RV2A()
    assert urdf.base == "base_link"
    for q in random_arm_q(arm, 200):
        flange, _ = arm.fk(q, tool=np.eye(4))
        assert_same_pose(urdf.pose("flange", arm_angles(q)), flange)
        assert_same_pose(urdf.pose("tool0", arm_angles(q)), flange)


def test_arm_with_hand_gives_palm_and_fingertips_of_the_kinematics():
    urdf = ParsedUrdf(cell_urdf())
    cell = ArmHand()
    for q, J in zip(random_arm_q(cell.arm, 60), random_hand_q(cell.hand, 60), strict=True):
        angles = arm_angles(q) | hand_angles(J)
        assert_same_pose(urdf.pose("palm", angles), cell.palm(q))
        tips = cell.tips(q, J)
        for k, name in enumerate(FINGERS):
            assert_same_pose(urdf.pose(f"{name}_tip", angles), tips[k])


def test_hand_alone_gives_the_fingertips_in_the_palm_frame():
    urdf = ParsedUrdf(cell_urdf(with_arm=False))
    hand = Talos()
    assert urdf.base == "palm"
    for J in random_hand_q(hand, 100):
        tips = hand.fk(J)
        for k, name in enumerate(FINGERS):
            assert_same_pose(urdf.pose(f"{name}_tip", hand_angles(J)), tips[k])


def test_joints_limits_and_frame_names():
    urdf = ParsedUrdf(cell_urdf())
    revolute = [j for j in urdf.joints.values() if j.get("type") == "revolute"]
    assert len(revolute) == 6 + 16
    links = {link.get("name") for link in urdf.root.findall("link")}
    assert {"base_link", "flange", "tool0", "palm", *(f"link{i}" for i in range(1, 7))} <= links
    assert {f"{f}_{part}" for f in FINGERS for part in ("base", "link1", "link2", "link3", "link4", "tip")} <= links
    assert urdf.joints["index_joint1"].get("type") == "fixed"  # fingers 1-4 have no abduction
    limit = urdf.joints["joint3"].find("limit")
    assert (float(limit.get("lower")) == pytest.approx(math.radians(50))
            and float(limit.get("upper")) == pytest.approx(math.radians(170)))
    assert float(limit.get("velocity")) == pytest.approx(math.radians(180))
    thumb = urdf.joints["thumb_joint1"].find("limit")
    assert (float(thumb.get("lower")) == pytest.approx(math.radians(-60))
            and float(thumb.get("upper")) == pytest.approx(math.radians(90)))
    assert all(
        link.find("visual") is not None
        for link in urdf.root.findall("link")
        if link.get("name") in ("base_link", "link2", "palm", "thumb_link3")
    )


def test_a_recalibrated_description_changes_the_urdf(tmp_path: Path):
    original = resources.files("armhand.kinematics").joinpath("data", "rv2a.toml").read_text()
    edited = original.replace("d = [350.0, 0.0, 0.0, 250.0, 0.0, 0.0]", "d = [362.5, 0.0, 0.0, 251.0, 0.0, 0.0]")
    assert edited != original
    path = tmp_path / "rv2a.toml"
    path.write_text(edited)
    arm = RV2A.from_file(path)
    urdf_file = tmp_path / "cell.urdf"
    assert armhand(["urdf", "--arm-only", "--arm-description", str(path), "-o", str(urdf_file)]) == 0
    urdf = ParsedUrdf(urdf_file.read_text())
    for q in random_arm_q(arm, 20):
        assert_same_pose(urdf.pose("tool0", arm_angles(q)), arm.fk(q, tool=np.eye(4))[0])


def test_rerun_loads_the_urdf(tmp_path: Path):
    import rerun.urdf

    path = tmp_path / "cell.urdf"
    path.write_text(cell_urdf())
    tree = rerun.urdf.UrdfTree.from_file_path(path)
    assert tree.name == "rv2a_talos" and tree.root_link().name == "base_link"
    revolute = {j.name: j for j in tree.joints() if j.joint_type == "revolute"}
    assert len(revolute) == 22
    assert revolute["joint2"].limit_lower == pytest.approx(math.radians(-45))
    assert tree.get_visual_geometry_paths("link2")
    # The upper arm's capsule: its cylinder and the two end spheres.
    assert len(tree.get_collision_geometry_paths("link2")) == 3


def test_the_monitor_draws_the_visuals_not_the_collision_capsules(tmp_path: Path):
    import rerun as rr

    from armhand.client.monitor.logging_sink import CellLogger
    from armhand.client.monitor.urdf_model import build_cell_model
    from tests.monitor.recording import Recording

    path = tmp_path / "static.rrd"
    rec = rr.RecordingStream("armhand-test-urdf")
    rec.save(path)
    CellLogger(rec, build_cell_model()).log_static()
    rec.flush()
    rec.disconnect()
    entities = Recording(path).entities
    assert any("/visual_geometries/link2/" in e for e in entities), sorted(entities)[:20]
    assert not any("collision_geometries" in e for e in entities)


@pytest.mark.skipif(shutil.which("check_urdf") is None,
                    reason="urdfdom's check_urdf is not installed (Debian: apt-get install liburdfdom-tools)")
def test_urdfdom_the_parser_of_ros_and_moveit_reads_it(tmp_path: Path):
    path = tmp_path / "cell.urdf"
    path.write_text(cell_urdf())
    result = subprocess.run(["check_urdf", str(path)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Successfully Parsed XML" in result.stdout and "root Link: base_link" in result.stdout
