"""Robot descriptions are data: loaded from TOML into immutable objects, replaceable by file."""

import dataclasses
from importlib import resources

import numpy as np
import pytest

from armhand.kinematics import RV2A, ArmDescription, HandDescription, Talos, xyzabc_to_matrix
from tests.kinematics.kin_reference import ARM_A, ARM_D, ARM_OFFSET, HANDHUB, LOWER, UPPER, finger_base


def _default_text(name):
    return resources.files("armhand.kinematics").joinpath("data", name).read_text()


def test_arm_defaults_match_the_spec():
    d = ArmDescription.from_file()
    assert np.array_equal(d.dh_a, ARM_A) and np.array_equal(d.dh_d, ARM_D)
    assert np.array_equal(d.theta_offset, ARM_OFFSET)
    assert np.array_equal(d.lower, LOWER) and np.array_equal(d.upper, UPPER)
    assert np.array_equal(d.max_speed, [150, 150, 180, 240, 180, 330])
    assert d.max_spd == 3500.0
    assert np.allclose(d.flange, xyzabc_to_matrix([0, 0, 85, 0, 0, 0]))
    assert np.array_equal(d.tool, np.eye(4)) and np.array_equal(d.base, np.eye(4))


def test_hand_defaults_match_the_spec():
    d = HandDescription.from_file()
    assert d.finger_names == ("index", "middle", "ring", "little", "thumb")
    assert np.allclose(d.links[0], [46, 35, 25.7]) and np.allclose(d.links[4], [46, 44.6, 30])
    for k in range(5):
        assert np.array_equal(d.bases[k], finger_base(k))
    assert np.array_equal(d.handhub, HANDHUB)
    assert np.array_equal(d.lower[:, 4], [-60, -90, -20, -20]) and np.array_equal(d.upper[:, 0], [0, 120, 120, 120])


def test_descriptions_are_immutable():
    d = ArmDescription.from_file()
    with pytest.raises(ValueError):
        d.lower[0] = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.max_spd = 1.0
    h = HandDescription.from_file()
    with pytest.raises(ValueError):
        h.bases[0, 0, 0] = 2.0
    with pytest.raises(ValueError):
        RV2A().lower[0] = 0.0


def test_another_file_changes_tool_and_limits(tmp_path):
    text = _default_text("rv2a.toml")
    text = text.replace("tool = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "tool = [0.0, 0.0, 100.0, 0.0, 0.0, 0.0]")
    text = text.replace("upper = [160.0,", "upper = [90.0,")
    path = tmp_path / "rv2a_gripper.toml"
    path.write_text(text)
    arm = RV2A.from_file(path)
    T, _ = arm.fk([0, 0, 90, 0, 0, 0])
    assert np.allclose(T[:3, 3], [535.0, 0.0, 730.0])  # tool 100 mm beyond the flange
    assert arm.upper[0] == 90.0
    assert np.isnan(arm.ik(arm.fk([120, 0, 90, 0, 30, 0])[0])).all()  # J1 120 is now out of range
    # Explicit tool= overrides the file's default.
    T0, _ = arm.fk([0, 0, 90, 0, 0, 0], tool=np.eye(4))
    assert np.allclose(T0[:3, 3], [435.0, 0.0, 730.0])


def test_another_hand_file(tmp_path):
    text = _default_text("talos.toml").replace("links = [46.0, 35.0, 25.7]", "links = [50.0, 35.0, 25.7]", 1)
    path = tmp_path / "talos2.toml"
    path.write_text(text)
    tips = Talos.from_file(path).fk(np.zeros((4, 5)))
    assert np.isclose(tips[0, 0, 3], 45.8 + 50 + 35 + 25.7)


@pytest.mark.parametrize(
    "old, new",
    [
        ("alpha = [0.0, -90.0, 0.0, -90.0, 90.0, -90.0]", "alpha = [0.0, 90.0, 0.0, -90.0, 90.0, -90.0]"),
        ("d = [350.0, 0.0, 0.0, 250.0, 0.0, 0.0]", "d = [350.0, 0.0, 0.0, 250.0, 10.0, 0.0]"),
        ("max_spd = 3500.0", ""),
        ("flange = [0.0, 0.0, 85.0, 0.0, 0.0, 0.0]", "flange = [0.0, 0.0, 85.0]"),
    ],
)
def test_unusable_arm_files_are_refused(tmp_path, old, new):
    text = _default_text("rv2a.toml")
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises(ValueError):
        RV2A.from_file(path)
