"""The hand on the arm: palm and fingertips in the world, arm IK for a palm target."""

import numpy as np
import pytest

from armhand.kinematics import ArmHand, xyzabc_to_matrix
from tests.kinematics.kin_reference import HANDHUB, LOWER, UPPER, arm_fk, finger_tip, pose_errors

BASE = [100.0, 50.0, 0.0, 0.0, 0.0, 30.0]


@pytest.fixture(scope="module")
def system():
    return ArmHand()


def test_palm_is_the_arm_tool_frame_with_handhub(system):
    rng = np.random.default_rng(50)
    q = rng.uniform(LOWER, UPPER, (200, 6))
    palm = system.palm(q, base=BASE)
    assert np.abs(palm - arm_fk(q, HANDHUB, xyzabc_to_matrix(BASE))).max() < 1e-10
    assert system.palm(q[0]).shape == (4, 4)


def test_tips_in_world(system):
    q = np.array([10.0, 20.0, 100.0, 5.0, 40.0, 0.0])
    J = np.zeros((4, 5))
    J[1:, :] = 25.0
    tips = system.tips(q, J, base=BASE)
    assert tips.shape == (5, 4, 4)
    W_p = arm_fk(q, HANDHUB, xyzabc_to_matrix(BASE))
    for k in range(5):
        assert np.allclose(tips[k], W_p @ finger_tip(k, J[:, k]), atol=1e-10)
    # Batches of arm and hand poses broadcast together.
    assert system.tips(np.stack([q, q]), np.stack([J, J])).shape == (2, 5, 4, 4)


def test_arm_ik_for_palm_round_trip(system):
    rng = np.random.default_rng(51)
    q = rng.uniform(LOWER, UPPER, (500, 6))
    palm = system.palm(q)
    sols = system.arm_ik_for_palm(palm)
    assert sols.shape == (500, 8, 6)
    rows = ~np.isnan(sols[..., 0])
    assert rows.any(axis=1).all()
    dp, dr = pose_errors(arm_fk(sols[rows], HANDHUB), np.repeat(palm[:, None], 8, axis=1)[rows])
    assert dp.max() < 1e-6 and dr.max() < 1e-9
    best = system.arm_ik_best_for_palm(palm[3], q[3])
    assert best is not None and np.allclose(system.palm(best[0]), palm[3], atol=1e-9)
