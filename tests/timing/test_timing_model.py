"""The arm's motion timing in the model: nominal by default, a calibration when the arm
carries one (joint speeds, ramp times at ACCEL 100, settling), and the overlay file."""

from __future__ import annotations

import numpy as np
import pytest

from armhand.kinematics import MotionParams, default_rv2a, plan_arc, plan_mov, plan_mvs
from armhand.kinematics.motion import MotionTiming, TimedRV2A, load_timing, timed_arm, timing_of

Q0 = np.array([0.0, 30.0, 100.0, 0.0, 45.0, 0.0])
CUSTOM = {"joint_speed": [100.0, 120.0, 140.0, 160.0, 180.0, 200.0], "accel_s": 0.3, "decel_s": 0.1, "settle_s": 0.05}


def test_a_plain_arm_has_the_manuals_timing():
    timing = timing_of(default_rv2a())
    assert timing.joint_speed == (150.0, 150.0, 180.0, 240.0, 180.0, 330.0)
    assert (timing.accel_s, timing.decel_s, timing.settle_s) == (0.2, 0.2, 0.0)
    assert timing_of(None) is timing  # one nominal timing per description
    nominal = timed_arm(MotionTiming.nominal())
    for target in ([30, 30, 100, 0, 45, 0], [0, 40, 120, 90, 10, 180]):
        assert plan_mov(Q0, target).duration == plan_mov(Q0, target, robot=nominal).duration


def test_a_calibrated_arm_moves_by_its_own_numbers():
    arm = timed_arm(MotionTiming.nominal().with_values(CUSTOM))
    params = MotionParams(jovrd=50, acc=50, dec=200)
    motion = plan_mov(Q0, Q0 + [0, 0, 0, 40, 0, 0], params, robot=arm)
    # J4: 40 deg at 160 x 50 % = 80 deg/s; ramps 0.3 * 100/50 = 0.6 s and 0.1 * 100/200 = 0.05 s.
    assert motion.profile.duration == pytest.approx(0.5 + (0.6 + 0.05) / 2)
    assert motion.duration == pytest.approx(motion.profile.duration + 0.05)
    assert np.allclose(motion.sample(motion.profile.duration), motion.sample(motion.duration))
    still = plan_mov(Q0, Q0, params, robot=arm)
    assert still.duration == 0.0  # nothing to do: no settling either


def test_cartesian_moves_settle_once_at_the_end():
    arm = timed_arm(MotionTiming.nominal().with_values(CUSTOM))
    T0, _ = arm.fk(Q0)
    T1 = T0.copy()
    T1[0, 3] += 100.0
    params = MotionParams(spd=200)
    line = plan_mvs(T0, T1, params, robot=arm)
    assert line.duration == pytest.approx(0.5 + (0.3 + 0.1) / 2 + 0.05)
    P1, P2, P3 = T1.copy(), T1.copy(), T1.copy()
    P2[1, 3] += 50.0
    P2[0, 3] += 50.0
    P3[0, 3] += 100.0
    arc = plan_arc("mvr", T0, P1, P2, P3, params, robot=arm)
    approach, circle = arc.motions
    assert approach.settle_s == 0.0 and circle.settle_s == 0.05
    assert arc.duration == pytest.approx(approach.profile.duration + circle.profile.duration + 0.05)


def test_the_overlay_file(tmp_path):
    path = tmp_path / "arm-timing.toml"
    timing = MotionTiming.nominal().with_values(CUSTOM)
    path.write_text(timing.to_toml("a test arm", {"moves": 3, "note": "x"}))
    loaded = load_timing(path)
    assert loaded.values() == timing.values() and loaded.source == str(path)
    arm = timed_arm(path)
    assert isinstance(arm, TimedRV2A) and timing_of(arm).values() == timing.values()
    partial = tmp_path / "partial.toml"
    partial.write_text("[timing]\nsettle_s = 0.07\n")
    assert load_timing(partial).values() == {**MotionTiming.nominal().values(), "settle_s": 0.07}


@pytest.mark.parametrize(("text", "says"), [
    ("[timing]\nsettle = 0.1\n", "unknown timing key(s) ['settle']"),
    ("[timing]\njoint_speed = [1, 2]\n", "joint_speed must be 6 positive"),
    ("[timing]\naccel_s = -1\n", "accel_s must be in (0, 10]"),
    ("[timing]\nsettle_s = 'slow'\n", "settle_s must be a number"),
    ("accel_s = 0.2\n", "no [timing] table"),
    ("[timing\n", "not TOML"),
])
def test_a_bad_overlay_is_refused_naming_the_file(tmp_path, text, says):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError) as error:
        load_timing(path)
    assert str(path) in str(error.value) and says in str(error.value)
