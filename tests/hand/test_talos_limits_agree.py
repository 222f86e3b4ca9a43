"""The TALOS fingers' mechanical joint limits are one fact kept in two files: the TALOS
description (armhand/kinematics/data/talos.toml, the source) and the hand calibration's copy
(armhand/hand/data/talos_hand.toml, [limits]; the hand distribution cannot read the
kinematics' file, since a hand PC installs no kinematics). They must agree: every finger,
every joint, both bounds.

Both are compared as their own loaders read them, so what is compared is what each side
uses: a 4x5 matrix (rows q1..q4, columns fingers 1..5) per bound, in degrees on both sides,
compared exactly (a copy in other units or another finger order disagrees)."""

from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np
import pytest

from armhand.hand.calibration import HandCalibration
from armhand.hand.calibration_file import DEFAULT_CALIBRATION_RESOURCE, calibration_from_mapping, default_calibration
from armhand.kinematics.hand_description import HandDescription


def disagreements(description: HandDescription, calibration: HandCalibration) -> list[str]:
    """Every (finger, joint, bound) where the two differ, named; [] when they agree."""
    found = []
    names = [calibration.finger_names[finger] for finger in range(1, 6)]
    if list(description.finger_names) != names:
        found.append(f"finger order: description {list(description.finger_names)}, calibration {names}")
    bounds = (("lower", description.lower, calibration.mechanical_lo),
              ("upper", description.upper, calibration.mechanical_hi))
    for bound, kinematics, hand in bounds:
        assert kinematics.shape == hand.shape == (4, 5), (bound, kinematics.shape, hand.shape)
        for joint, finger in zip(*np.nonzero(kinematics != hand), strict=True):
            found.append(f"{description.finger_names[finger]} q{joint + 1} {bound}: description "
                         f"{kinematics[joint, finger]:g} deg, calibration {hand[joint, finger]:g} deg")
    return found


def _calibration_data() -> dict:
    text = resources.files("armhand.hand").joinpath(DEFAULT_CALIBRATION_RESOURCE).read_text(encoding="utf-8")
    return tomllib.loads(text)


def test_the_calibration_copy_of_the_limits_agrees_with_the_talos_description():
    problems = disagreements(HandDescription.from_file(), default_calibration())
    assert not problems, "talos_hand.toml [limits] disagrees with talos.toml:\n" + "\n".join(problems)


def test_every_bound_is_compared():
    """The comparison covers all 40 numbers: the thumb's abduction, the fixed q1 of the others."""
    description, calibration = HandDescription.from_file(), default_calibration()
    assert description.lower.shape == calibration.mechanical_lo.shape == (4, 5)
    assert description.lower[0, 4] == -60.0 and description.upper[0, 4] == 90.0  # thumb q1
    assert (description.lower[0, :4] == 0.0).all() and (description.upper[0, :4] == 0.0).all()


@pytest.mark.parametrize(("kind", "joint", "bound", "finger", "name"), [
    ("thumb", "q1", 1, 4, "thumb q1 upper"),
    ("finger", "q3", 0, 0, "index q3 lower"),
    ("finger", "q4", 1, 3, "little q4 upper"),
])
def test_a_changed_bound_in_the_calibration_is_caught(kind, joint, bound, finger, name):
    data = _calibration_data()
    data["limits"][kind][joint][bound] += 5
    changed = calibration_from_mapping(data, source="changed copy")
    problems = disagreements(HandDescription.from_file(), changed)
    assert any(p.startswith(name) for p in problems), problems
    assert len(problems) == (4 if kind == "finger" else 1), problems  # [limits.finger] holds fingers 1-4


def test_a_changed_bound_in_the_description_is_caught(tmp_path):
    source = resources.files("armhand.kinematics").joinpath("data/talos.toml").read_text(encoding="utf-8")
    changed = source.replace("lower = [-60.0, -90.0, -20.0, -20.0]", "lower = [-60.0, -85.0, -20.0, -20.0]")
    assert changed != source
    (tmp_path / "talos.toml").write_text(changed)
    problems = disagreements(HandDescription.from_file(tmp_path / "talos.toml"), default_calibration())
    assert problems == ["thumb q2 lower: description -85 deg, calibration -90 deg"]

