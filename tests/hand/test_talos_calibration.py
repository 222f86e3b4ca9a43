"""TALOS calibration, wiring and usable ranges."""

import math

import numpy as np
import pytest

from armhand.hand.calibration import CalibrationError, round_half_away
from armhand.hand.calibration_file import default_calibration, load_calibration

# The lab's calibration: (finger, joint) -> (pulse at 0 deg, pulse at 90 deg); wiring: channel.
CALIBRATION = {
    (1, 2): (1300, 300), (1, 3): (2100, 1050), (1, 4): (2050, 1000),
    (2, 2): (1800, 800), (2, 3): (2000, 950), (2, 4): (2190, 1190),
    (3, 2): (2000, 1030), (3, 3): (2250, 1000), (3, 4): (1800, 750),
    (4, 2): (2800, 1630), (4, 3): (2000, 950), (4, 4): (1970, 950),
    (5, 1): (1280, 2220), (5, 2): (550, 1090), (5, 3): (2100, 1090), (5, 4): (2000, 950),
}
WIRING = {
    (1, 2): 15, (1, 3): 14, (1, 4): 13,
    (2, 2): 12, (2, 3): 11, (2, 4): 10,
    (3, 2): 9, (3, 3): 8, (3, 4): 7,
    (4, 2): 16, (4, 3): 17, (4, 4): 18,
    (5, 1): 31, (5, 2): 30, (5, 3): 29, (5, 4): 28,
}


@pytest.fixture(scope="module")
def hand():
    return default_calibration()


def matrix(values=None, fill=math.nan):
    q = np.full((4, 5), fill)
    for (finger, joint), value in (values or {}).items():
        q[joint - 1, finger - 1] = value
    return q


def test_wiring(hand):
    for (finger, joint), channel in WIRING.items():
        assert hand.channel_of(finger, joint) == channel
        assert tuple(hand.joint_of(channel)) == (finger, joint)
    assert hand.channel_of(5, 4) == 28  # not 18 as the lab's calibration table had it
    assert hand.joint_of(18) == (4, 4)
    for finger in (1, 2, 3, 4):
        assert hand.channel_of(finger, 1) is None
    assert hand.joint_of(0) is None
    assert sorted(hand.channels) == sorted(WIRING.values())
    assert {channel: tuple(joint) for channel, joint in hand.channel_map.items()} == \
        {channel: joint for joint, channel in WIRING.items()}
    assert hand.channel_matrix[3, 4] == 28 and hand.channel_matrix[0, 0] == -1


@pytest.mark.parametrize("finger_joint", sorted(CALIBRATION))
def test_every_joint_both_ways(hand, finger_joint):
    finger, joint = finger_joint
    a, b = CALIBRATION[finger_joint]
    entry = hand.joint(finger, joint)
    assert entry.angle_to_pulse(0) == a
    assert entry.angle_to_pulse(90) == b
    assert entry.angle_to_pulse(45) == round(a - (a - b) / 2)
    for angle in (-20.0, 0.0, 12.5, 30.0, 77.7):
        pulse = a - (a - b) / 90 * angle
        assert entry.angle_to_pulse(angle) == math.floor(pulse + 0.5)
        assert entry.pulse_to_angle(pulse) == pytest.approx(angle)


def test_matrix_conversions_are_batched(hand):
    q = matrix(dict.fromkeys(CALIBRATION, 0.0))
    pulses = hand.angles_to_pulses(q)
    for (finger, joint), (a, _) in CALIBRATION.items():
        assert pulses[joint - 1, finger - 1] == a
    assert np.isnan(pulses[0, :4]).all()  # fingers 1-4 have no q1
    stack = np.stack([np.full((4, 5), 0.0), np.full((4, 5), 90.0)])
    pulses = hand.angles_to_pulses(stack)
    assert pulses.shape == (2, 4, 5)
    assert pulses[1, 1, 0] == 300  # index q2 at 90: the maths says 300 even if unreachable
    angles = hand.pulses_to_angles(pulses)
    assert np.allclose(angles[1][hand.actuated], 90.0)
    assert np.isnan(angles[:, 0, :4]).all()


def test_pulse_off_and_missing_channels_give_nan(hand):
    angles = hand.pulses_by_channel_to_angles({15: 1300, 28: 0, 5: 1500})
    assert angles[1, 0] == pytest.approx(0.0)
    assert np.isnan(angles[3, 4])
    assert np.isnan(angles).sum() == 19


def test_rounding_is_half_away_from_zero(hand):
    # thumb q2: a=550, b=1090, exactly 6 us/deg, so 0.75 deg lands on 554.5 us:
    # MATLAB's round (the lab's toolbox) gives 555, numpy's half-to-even would give 554.
    assert hand.joint(5, 2).angle_to_pulse(0.75) == 555
    assert hand.angles_to_pulses(matrix({(5, 2): 0.75}))[1, 4] == 555
    assert list(round_half_away([-2.5, -0.5, 0.5, 1.5, 2.5])) == [-3, -1, 1, 2, 3]


def test_known_unreachable_cases(hand):
    index_q2 = hand.joint(1, 2)
    assert index_q2.angle_to_pulse(90) == 300
    lo, hi = hand.usable_range(1, 2)
    assert (lo, hi) == pytest.approx((-20.0, 72.0))  # 500 us at 72 deg
    little_q2 = hand.joint(4, 2)
    assert little_q2.angle_to_pulse(0) == 2800
    lo, hi = hand.usable_range(4, 2)
    assert lo == pytest.approx((2800 - 2400) * 90 / 1170)  # the SG90 tops out at 2400 us
    assert hi == 120.0


def test_usable_ranges_table(hand):
    expected = {
        (1, 2): (-20, 72), (1, 3): (-20, 120), (1, 4): (-20, 120),
        (2, 2): (-20, 117), (2, 3): (-20, 120), (2, 4): (-18.9, 120),
        (3, 2): (-20, 120), (3, 3): (-10.8, 120), (3, 4): (-20, 111.4286),
        (4, 2): (30.7692, 120), (4, 3): (-20, 120), (4, 4): (-20, 120),
        # thumb q1: HS-225BB 900..2100 us, rising pulse; q2 rising pulse, mech. -90..30
        (5, 1): (-36.383, 78.5106), (5, 2): (-8.3333, 30), (5, 3): (-20, 120), (5, 4): (-20, 120),
    }
    for (finger, joint), (lo, hi) in expected.items():
        assert hand.usable_range(finger, joint) == pytest.approx((lo, hi), abs=1e-3)
        assert hand.usable_lo[joint - 1, finger - 1] == pytest.approx(lo, abs=1e-3)
        assert hand.usable_hi[joint - 1, finger - 1] == pytest.approx(hi, abs=1e-3)
    for finger in (1, 2, 3, 4):
        assert hand.usable_range(finger, 1) == (0.0, 0.0)
    assert hand.pulse_range(5, 1) == (900, 2100)
    assert hand.pulse_range(1, 2) == (500, 2400)
    assert hand.mechanical_range(5, 2) == (-90.0, 30.0)


def test_usable_range_ends_map_inside_every_pulse_range(hand):
    for entry in hand.joints:
        lo_pw, hi_pw = entry.pulse_range_us
        for angle in entry.usable_deg:
            assert lo_pw <= entry.angle_to_pulse(angle) <= hi_pw


def test_tables_are_read_only(hand):
    with pytest.raises(ValueError):
        hand.usable_lo[0, 0] = 5
    with pytest.raises((AttributeError, TypeError)):
        hand.joints[0].channel = 3


def test_check_joints_gives_pulses_by_channel(hand):
    q = matrix({(1, 2): 0.0, (5, 4): 90.0, (1, 1): 0.0})
    result = hand.check_joints(q)
    assert result.ok and result.violations == () and result.clamped == ()
    assert dict(result.pulses) == {15: 1300, 28: 950}  # NaN joints and finger q1 send nothing


def test_check_joints_accepts_nested_lists_with_none(hand):
    q = [[None] * 5 for _ in range(4)]
    q[1][0] = 10
    assert dict(hand.check_joints(q).pulses) == {15: round(1300 - 1000 / 90 * 10)}


def test_check_joints_refuses_out_of_range_naming_the_joint(hand):
    q = matrix({(1, 2): 90.0, (4, 2): 0.0, (2, 2): 10.0})
    result = hand.check_joints(q)
    assert not result.ok
    assert dict(result.pulses) == {}
    by_joint = {(v.finger, v.joint): v for v in result.violations}
    assert set(by_joint) == {(1, 2), (4, 2)}
    index = by_joint[1, 2]
    assert index.angle_deg == 90.0 and index.reason == "out_of_range"
    assert index.usable_deg == pytest.approx((-20.0, 72.0))
    assert "finger 1 (index) q2" in index.describe() and "90" in index.describe()
    assert index.as_dict()["usable_deg"] == pytest.approx([-20.0, 72.0])


def test_check_joints_clamps_when_asked(hand):
    q = matrix({(1, 2): 90.0, (4, 2): 0.0, (2, 2): 10.0})
    result = hand.check_joints(q, clamp=True)
    assert result.ok
    assert result.pulses[15] == 500 and result.pulses[16] == 2400
    assert result.pulses[12] == round(1800 - 1000 / 90 * 10)
    clamped = {(v.finger, v.joint): v for v in result.clamped}
    assert clamped[1, 2].angle_deg == 90.0 and clamped[1, 2].clamped_deg == pytest.approx(72.0)
    assert clamped[4, 2].clamped_deg == pytest.approx(30.769, abs=1e-3)
    assert "clamped to 72" in clamped[1, 2].describe()


def test_range_ends_themselves_are_accepted(hand):
    lo, _ = hand.usable_range(4, 2)
    result = hand.check_joints(matrix({(4, 2): lo, (1, 2): 72.0}))
    assert result.ok and dict(result.pulses) == {16: 2400, 15: 500}


def test_finger_q1_must_be_zero_or_nan_even_with_clamp(hand):
    for clamp in (False, True):
        result = hand.check_joints(matrix({(2, 1): 5.0, (1, 2): 0.0}), clamp=clamp)
        assert not result.ok and dict(result.pulses) == {}
        (violation,) = result.violations
        assert (violation.finger, violation.joint, violation.reason) == (2, 1, "not_actuated")
    # All zeros: finger q1 = 0 is fine; only the little finger's q2 cannot reach 0 deg.
    result = hand.check_joints(matrix(fill=0.0))
    assert [(v.finger, v.joint) for v in result.violations] == [(4, 2)]


def test_infinite_angle_is_refused(hand):
    result = hand.check_joints(matrix({(3, 3): math.inf}), clamp=True)
    assert [v.reason for v in result.violations] == ["not_finite"]


def test_wrong_shape_raises(hand):
    with pytest.raises(ValueError):
        hand.check_joints(np.zeros((5, 4)))
    with pytest.raises(ValueError):
        hand.angles_to_pulses(np.zeros(20))


def test_servo_speeds(hand):
    speeds = hand.own_speed_us_per_s()
    assert speeds[31] == pytest.approx(60 / 0.12 * 2000 / 180)  # HS-225BB thumb q1
    assert speeds[15] == pytest.approx(60 / 0.14 * 2000 / 180)  # SG90
    assert hand.joint(5, 1).servo.name == "Hitec HS-225BB"


def test_a_user_file_can_replace_the_default(tmp_path):
    from importlib import resources

    text = resources.files("armhand.hand").joinpath("data/talos_hand.toml").read_text()
    path = tmp_path / "my_hand.toml"
    path.write_text(text.replace("channel = 28 ", "channel = 27 "))
    custom = load_calibration(path)
    assert custom.channel_of(5, 4) == 27
    assert custom.source == str(path)


def test_bad_files_fail_at_load_naming_the_entry(tmp_path):
    from importlib import resources

    text = resources.files("armhand.hand").joinpath("data/talos_hand.toml").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("channel = 28 ", "channel = 18 "))
    with pytest.raises(CalibrationError, match="channel 18"):
        load_calibration(path)
    path.write_text(text.replace('servo = "hs225bb"', 'servo = "mg995"'))
    with pytest.raises(CalibrationError, match="unknown servo"):
        load_calibration(path)
    path.write_text("not = [toml")
    with pytest.raises(CalibrationError, match="TOML"):
        load_calibration(path)


def _packaged_text() -> str:
    from importlib import resources

    return resources.files("armhand.hand").joinpath("data/talos_hand.toml").read_text()


def test_home_is_the_open_hand_of_the_packaged_file(hand):
    expected = matrix(fill=0.0)
    expected[1, 3] = 35.0  # the little finger's q2 cannot reach 0
    np.testing.assert_array_equal(hand.home_deg, expected)
    assert hand.check_joints(hand.home_deg).ok and len(hand.check_joints(hand.home_deg).pulses) == 16
    assert not hand.home_deg.flags.writeable


def test_without_home_it_is_the_open_hand_within_the_usable_ranges(tmp_path):
    text = _packaged_text()
    start = text.index("\n[home]\n") + 1
    path = tmp_path / "no_home.toml"
    path.write_text(text[:start] + text[text.index("# One entry per actuated joint"):])
    custom = load_calibration(path)
    lo, _ = custom.usable_range(4, 2)
    expected = matrix(fill=0.0)
    expected[1, 3] = lo
    np.testing.assert_allclose(custom.home_deg, expected)
    assert custom.check_joints(custom.home_deg).ok


@pytest.mark.parametrize(
    ("home", "match"),
    [
        ("q = [[0, 0, 0, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]]", r"finger 4 \(little\) q2: 0 deg"),
        ("q = [[0, 0, 0, 0, 0], [0, 0, 0, 35, nan], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0]]", r"give finger 5 \(thumb\) q2"),
        ("q = [[0, 0, 0, 0, 0]]", r"\[home\] q: .*shape"),
        ("where = 1", r"\[home\] needs q"),
    ],
)
def test_a_bad_home_fails_at_load(tmp_path, home, match):
    text = _packaged_text()
    start = text.index("\n[home]\n") + 1
    end = text.index("# One entry per actuated joint")
    path = tmp_path / "bad_home.toml"
    path.write_text(text[:start] + "[home]\n" + home + "\n\n" + text[end:])
    with pytest.raises(CalibrationError, match=match):
        load_calibration(path)
